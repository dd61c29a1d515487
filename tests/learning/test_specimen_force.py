"""The specimen force of the coupled forecast plants at the break (closed form).

A linear map, 1000 N per mm from the grip at 0 to 2 mm, the break at 1.5 mm (1500 N).
"""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.learning.model_based.coupled_linear import specimen_force

MAP_Y = np.array([0.0, 1e-3, 2e-3])
MAP_F = np.array([0.0, 1000.0, 2000.0])
Y_BREAK = 1.5e-3
K_UNLOAD = 1e6


def _force(yp: float, y_prev: float, split: float, broken: float = 0.0):
    return specimen_force(yp, y_prev, broken, Y_BREAK, K_UNLOAD, MAP_Y, MAP_F, split)


def test_loading_follows_the_map_before_the_break() -> None:
    for split in (0.0, 1.0):
        force, y_max, broken = _force(1.2e-3, 1.0e-3, split)
        assert force == pytest.approx(1200.0) and y_max == 1.2e-3 and broken == 0.0


def test_without_the_split_the_load_drops_at_the_sample_that_passes_the_break() -> None:
    force, y_max, broken = _force(2.0e-3, 1.0e-3, 0.0)
    assert (force, y_max, broken) == (0.0, 1.0e-3, 1.0)


def test_with_the_split_that_sample_carries_the_load_for_its_share_before_the_break() -> None:
    """θ = (1.5 − 1.0)/(2.0 − 1.0) = 0.5 of the step before the break: 0.5 × 1500 N."""
    force, y_max, broken = _force(2.0e-3, 1.0e-3, 1.0)
    assert y_max == 1.0e-3  # the largest position before the break
    assert force == pytest.approx(750.0) and broken == 1.0
    # Just past the break the sample carries the whole load: continuous in the position.
    just_past, _, _ = _force(Y_BREAK * (1.0 + 1e-9), 1.0e-3, 1.0)
    assert just_past == pytest.approx(1500.0, rel=1e-6)
    # Once broken, nothing.
    assert _force(2.0e-3, 1.0e-3, 1.0, broken=1.0)[0] == 0.0
