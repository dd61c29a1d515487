"""The trust region on the correction (:mod:`hrt_gui.learning.trust`, policy "trust")."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.learning.base_run import base_run_index, trust_scale, worse_tries
from hrt_gui.learning.safety.checks import DriveLimits, SafetyReport
from hrt_gui.learning.settings import IterationResult
from hrt_gui.learning.trust import shrink_result
from hrt_gui.record import DriveSignal


def test_each_worse_shot_from_the_best_run_halves_the_next_change() -> None:
    # Run 0 (e_max 1.0) is the best; runs 1 and 2 were learnt from it and came out worse.
    errors = [1.0, 1.4, 1.2]
    parents = [None, 0, 0]
    assert base_run_index(errors, "trust", parents) == 0
    assert worse_tries(errors, parents, 0) == 2
    assert trust_scale(errors, parents, 0) == 0.25
    # A better shot becomes the base and starts with the full step.
    errors, parents = [1.0, 0.6], [None, 0]
    assert base_run_index(errors, "trust", parents) == 1
    assert trust_scale(errors, parents, 1) == 1.0


def test_shrunk_change_stays_inside_the_window_and_safe() -> None:
    time_s = 1e-4 * np.arange(400)
    previous = DriveSignal(time_s, np.full(400, 2.0))
    bump = np.where((time_s >= 0.01) & (time_s <= 0.03), np.sin(np.pi * (time_s - 0.01) / 0.02), 0)
    new = DriveSignal(time_s, previous.drive_V + 4.0 * bump**2)
    result = IterationResult(
        drive=new,
        correction=new.drive_V - previous.drive_V,
        window=(0.01, 0.03),
        safety=SafetyReport(ok=True),
        method="linear",
    )
    limits = DriveLimits(10.0, max_slew_V_s=1e5)
    half = shrink_result(result, previous, 0.5, limits)
    assert half.safety.ok and half.details["trust_scale"] == 0.5
    np.testing.assert_allclose(half.correction, 0.5 * result.correction)
    outside = (time_s < 0.01) | (time_s > 0.03)
    np.testing.assert_array_equal(half.drive.drive_V[outside], previous.drive_V[outside])
    assert shrink_result(result, previous, 1.0, limits) is result
    with pytest.raises(ValueError, match="trust scale"):
        shrink_result(result, previous, 0.0, limits)
