"""Never a bare refusal: the methods' drives are safe, and when none can be, it says why."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.learning.methods import iterate
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.learning.safety.checks import DriveLimits, check_drive
from hrt_gui.learning.settings import IterationSettings
from tests.learning.helpers import rig_record


@pytest.mark.parametrize("method", ["linear", "model-based", "nonlinear"])
def test_a_tight_limit_shapes_the_drive_instead_of_refusing_it(model, method) -> None:
    drive = constant_drive(model, 3.0, 0.08, 10e3)
    record = rig_record(drive, model)
    level = float(np.max(np.abs(drive.drive_V)))
    # The limit just above the steady drive: any useful correction reaches it.
    limits = DriveLimits(10.0, user_limit_V=level * 1.05, max_slew_V_s=2e4, max_edge_step_V=1e-3)
    result = iterate(method, model, drive, record, 3.0, IterationSettings(), limits=limits)
    assert result.safety.ok, result.safety.summary()
    assert check_drive(result.drive, drive, result.window, limits).ok
    assert "no_safe_drive" not in result.details
    assert np.max(np.abs(result.drive.drive_V)) <= limits.amplitude_V


def test_an_unsafe_drive_to_learn_from_gets_the_reason_not_a_bare_refusal(model) -> None:
    drive = constant_drive(model, 3.0, 0.08, 10e3)
    record = rig_record(drive, model)
    level = float(np.max(np.abs(drive.drive_V)))
    limits = DriveLimits(10.0, user_limit_V=0.5 * level)
    result = iterate("linear", model, drive, record, 3.0, IterationSettings(), limits=limits)
    assert not result.safety.ok
    reason = result.details["no_safe_drive"]
    assert "fails the checks itself" in reason and "user limit" in reason
    assert "best safe drive so far" in reason
