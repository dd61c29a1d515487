"""Where the model-based forecast reads the last test's model error (error_index.py)."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.learning.model_based.error_index import error_source_index, force_span, reindexed
from hrt_gui.learning.model_based.options import ModelBasedOptions

N = 200
#: Last test: impact at sample 50, fracture at 120, piston at 1 mm per sample throughout.
LAST_SPAN = (50, 120)
LAST_Y = 1e-3 * np.arange(N, dtype=np.float64)
#: The new drive hits 20 samples earlier at the same speed: the same elongation 20 samples
#: earlier, and it breaks at the same elongation (sample 100).
NEW_SPAN = (30, 100)
NEW_Y = LAST_Y + 20e-3


def bump(at: int) -> np.ndarray:
    """A model error of 1.5 m/s at one sample of the last test, zero elsewhere."""
    error = np.zeros(N)
    error[at] = 1.5
    return error


def moved(mode: str, error: np.ndarray) -> np.ndarray:
    source = error_source_index(mode, N, LAST_SPAN, LAST_Y, NEW_SPAN, NEW_Y)
    return reindexed(error, source)


def test_error_at_an_elongation_appears_at_the_new_time_of_that_elongation() -> None:
    # Sample 80 of the last test is 30 mm of elongation after its impact; the new
    # forecast reaches that elongation at sample 60.
    out = moved("elongation", bump(80))
    assert np.flatnonzero(out) == pytest.approx([60])
    assert out[60] == pytest.approx(1.5)


def test_time_index_keeps_the_error_at_the_same_instant() -> None:
    out = moved("time", bump(80))
    assert np.flatnonzero(out) == pytest.approx([80])


def test_run_up_error_stays_at_its_time_and_post_break_follows_the_fracture() -> None:
    run_up = moved("elongation", bump(10))
    assert np.flatnonzero(run_up) == pytest.approx([10])
    # 10 samples after the last fracture (130) is 10 samples after the new one (110).
    after = moved("elongation", bump(130))
    assert np.flatnonzero(after) == pytest.approx([110])


def test_stalled_piston_takes_the_first_sample_at_that_position() -> None:
    y = LAST_Y.copy()
    y[70:90] = y[70]  # stalled under load for 20 samples
    y[90:] -= y[90] - y[70] - 1e-3
    source = error_source_index("elongation", N, LAST_SPAN, y, NEW_SPAN, NEW_Y)
    assert np.all(np.isfinite(source))
    assert np.all(np.diff(source[NEW_SPAN[0] : NEW_SPAN[1] + 1]) >= 0.0)


def test_impact_mode_holds_the_impact_error() -> None:
    error = np.linspace(0.0, 2.0, N)
    out = moved("impact", error)
    assert out[:30] == pytest.approx(error[:30])
    assert out[30:] == pytest.approx(np.full(N - 30, error[50]))


def test_no_test_in_either_run_keeps_the_time_index() -> None:
    source = error_source_index("elongation", N, None, LAST_Y, NEW_SPAN, NEW_Y)
    assert source == pytest.approx(np.arange(N))


def test_force_span_is_first_and_last_sample_above_threshold() -> None:
    force = np.zeros(N)
    force[40:90] = 5e3
    assert force_span(force, 1e3) == (40, 89)
    assert force_span(np.zeros(N), 1e3) is None


def test_unknown_error_index_is_refused_by_name() -> None:
    with pytest.raises(InputError, match="error_index"):
        ModelBasedOptions(error_index="position")
    with pytest.raises(ValueError, match="error index"):
        error_source_index("position", N, LAST_SPAN, LAST_Y, NEW_SPAN, NEW_Y)
