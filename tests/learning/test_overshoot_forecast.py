"""The check before the shot forecasts the post-break overshoot and warns of a surge.

On the virtual machine's constant-drive test (5 m/s, 50 kN; the ``constant_drive_shot``
fixture) with the plausible identified model: the forecast of the unchanged drive is the
last test, so its overshoot is the last run's (closed form: the replay); a drive raised
by 3 V over the 2 ms before the break opens the valve as the specimen lets go, and the
forecast surge exceeds the last run's by more than ``OVERSHOOT_WARNING_M_S``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrt_gui.learning.model_based.forecast import OVERSHOOT_WARNING_M_S, check_before_shot
from hrt_gui.record import DriveSignal
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import post_break_overshoot, trial_errors
from tests.learning.helpers import SHOT_VELOCITY_M_S


def _raised_before_break(drive: DriveSignal, record, volts: float) -> DriveSignal:
    events = trial_errors(
        record.time_s, record_velocity(record), SHOT_VELOCITY_M_S, record.force_N
    ).fracture
    raised = np.asarray(drive.drive_V, dtype=np.float64).copy()
    near = (drive.time_s > events.break_s - 2e-3) & (drive.time_s < events.break_s + 1e-3)
    raised[near] += volts
    return DriveSignal(drive.time_s, raised, dict(drive.metadata))


def test_the_unchanged_drive_forecasts_the_last_runs_overshoot(constant_drive_shot, model):
    drive, record = constant_drive_shot
    check = check_before_shot(model, drive, record, drive, SHOT_VELOCITY_M_S)
    measured = trial_errors(
        record.time_s, record_velocity(record), SHOT_VELOCITY_M_S, record.force_N
    ).post_break_overshoot_m_s
    assert check.last_overshoot_m_s == pytest.approx(measured, abs=0.05)
    assert check.forecast_overshoot_m_s == pytest.approx(check.last_overshoot_m_s, abs=0.05)
    assert not any("surge" in w for w in check.warnings)
    assert any(line.startswith("post-break overshoot") for line in check.summary_lines())


def test_a_drive_opened_as_the_specimen_breaks_is_warned_about(constant_drive_shot, model):
    drive, record = constant_drive_shot
    check = check_before_shot(
        model, drive, record, _raised_before_break(drive, record, 3.0), SHOT_VELOCITY_M_S
    )
    assert check.forecast_overshoot_m_s > check.last_overshoot_m_s + OVERSHOOT_WARNING_M_S
    (warning,) = [w for w in check.warnings if "surge" in w]
    assert f"{check.forecast_overshoot_m_s:.1f} m/s above the target" in warning
    assert f"last run: {check.last_overshoot_m_s:.1f} m/s" in warning
    assert check.to_dict()["forecast_overshoot_m_s"] == check.forecast_overshoot_m_s


def test_the_overshoot_is_the_peak_after_the_break_minus_the_target() -> None:
    time_s = np.arange(200) * 1e-4
    velocity = np.full(200, 5.0)
    velocity[120] = 9.0  # 2 ms after a break at 10 ms
    velocity[90] = 20.0  # before the break: not counted
    target = np.full(200, 5.0)
    assert post_break_overshoot(time_s, velocity, target, 0.010) == pytest.approx(4.0)
    assert math.isnan(post_break_overshoot(time_s, velocity, target, None))
