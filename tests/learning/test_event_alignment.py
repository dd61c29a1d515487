"""Event alignment: impact detection, run-up timing, impact forecast, displacement-indexed specimen.

The records come from the independent explicit-Euler rig of ``tests/learning/helpers.py``
(not this project's virtual machine), whose impact happens where the piston reaches
``start + gap``. A run-up that starts late is simulated by giving the rig a longer valve
dead time while its record still shows the commanded drive — what a late controller
start looks like in a real record.
"""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import RecordContentError
from hrt_gui.learning import IterationSettings, constant_drive
from hrt_gui.learning.alignment.events import (
    detect_impact,
    event_aligned_change,
    predict_impact_time,
    runup_shift,
    shift_correction,
    specimen_map,
)
from hrt_gui.learning.alignment.grid import align_record
from hrt_gui.learning.model_based.iteration import model_based_iteration
from hrt_gui.learning.paper.linear import linear_iteration
from hrt_gui.record import DriveSignal
from tests.learning.helpers import rig_record

TARGET = 3.0
RATE = 10_000.0
START = -0.12
GAP = 0.09
STIFFNESS = 1.0e7


@pytest.fixture(scope="module")
def drive(model):
    return constant_drive(model, TARGET, 0.08, RATE)


#: The rig's own dead time for the nominal run, s (longer than the model's 1.3 ms, so that
#: a run 2 ms early still has a causal valve).
RIG_DELAY_S = 0.003


def _late_record(drive: DriveSignal, model, late_s: float):
    """The rig with its valve starting ``late_s`` later than in the nominal run."""
    rig = model.with_updates(delay=RIG_DELAY_S + late_s)
    return rig_record(drive, rig, rate_Hz=RATE, pretrigger_s=0.0, start_position_m=START)


@pytest.fixture(scope="module")
def records(model, drive):
    return {late: _late_record(drive, model, late) for late in (-0.002, 0.0, 0.002)}


def test_detect_impact_interpolates_the_threshold_crossing() -> None:
    # Closed form: a force ramp of 1 kN per sample crosses 1.5 kN half-way between
    # samples 51 and 52 (force = 1000 (i - 50) N).
    t = np.arange(200) * 1e-4
    force = np.clip(1000.0 * (np.arange(200) - 50), 0.0, 40e3)
    force[120:] = 0.0  # fracture after sample 119
    position = 0.01 + 2.0 * t
    impact = detect_impact(t, force, position, threshold_N=1500.0)
    assert impact.time_s == pytest.approx(t[51] + 0.5e-4, abs=1e-12)
    assert impact.position_m == pytest.approx(0.01 + 2.0 * impact.time_s, abs=1e-12)
    assert impact.break_index == 119
    with pytest.raises(RecordContentError):
        detect_impact(t, np.zeros(200), position)


def test_specimen_map_finds_grip_and_loading_curve(model, records) -> None:
    aligned = align_record(records[0.0], constant_drive(model, TARGET, 0.08, RATE))
    smap = specimen_map(aligned)
    # The rig grips at start + gap and loads with F = k (Y - grip) (helpers.rig_record).
    assert smap.grip_position_m == pytest.approx(START + GAP, abs=3e-4)
    probe = START + GAP + np.array([1e-3, 3e-3])
    assert smap.force(probe) == pytest.approx(STIFFNESS * (probe - START - GAP), rel=0.08)
    assert smap.force(np.array([smap.break_position_m + 1e-4]))[0] == 0.0


@pytest.mark.parametrize("late", [-0.002, 0.002])
def test_runup_shift_measures_a_late_or_early_start(model, drive, records, late) -> None:
    shifts = {}
    for key in (0.0, late):
        aligned = align_record(records[key], drive)
        shifts[key] = runup_shift(model, drive.drive_V, aligned, 0.030, TARGET)
        assert shifts[key].found
    # The rig runs late by exactly `late`; the estimate is relative to the model's run-up,
    # so the difference of two estimates must equal the difference of the starts.
    assert shifts[late].shift_s - shifts[0.0].shift_s == pytest.approx(late, abs=5e-5)


def _peak_time(time_s: np.ndarray, correction: np.ndarray) -> float:
    return float(time_s[int(np.argmax(np.abs(correction)))])


@pytest.mark.parametrize("late", [-0.002, 0.002])
def test_correction_meets_the_impact_when_the_impact_moves_by_2_ms(
    model, drive, records, late
) -> None:
    """With the run-up 2 ms early or late, the correction stays at the impact.

    On the drive's clock the impact of the shifted run happens ``late`` later, but so
    does everything the drive causes: the correction must be where it was for the
    nominal run. A correction indexed by elapsed time (the paper's linear method)
    moves with the record instead — the failure this alignment removes.
    """
    settings = IterationSettings()
    nominal = model_based_iteration(model, drive, records[0.0], TARGET, settings)
    moved = model_based_iteration(model, drive, records[late], TARGET, settings)
    t = drive.time_s
    assert nominal.safety.ok and moved.safety.ok
    assert abs(_peak_time(t, moved.correction) - _peak_time(t, nominal.correction)) <= 2.5e-4
    assert moved.details["runup_found"]
    # The time-indexed linear correction follows the record's impact by about `late`.
    lin_nominal = linear_iteration(model, drive, records[0.0], TARGET, settings)
    lin_moved = linear_iteration(model, drive, records[late], TARGET, settings)
    lin_shift = _peak_time(t, lin_moved.correction) - _peak_time(t, lin_nominal.correction)
    assert lin_shift == pytest.approx(late, abs=5e-4)


@pytest.mark.parametrize("change_V", [-0.25, 0.25])
def test_impact_forecast_from_run_up_position_and_model(model, drive, records, change_V) -> None:
    """A drive that slows or speeds up the run-up moves the impact by about ±2 ms."""
    aligned = align_record(records[0.0], drive)
    new_values = drive.drive_V.copy()
    new_values[drive.time_s >= 0.010] += change_V
    new_drive = DriveSignal(drive.time_s, new_values, dict(drive.metadata))
    truth = detect_impact(
        *(lambda r: (r.time_s, r.force_N, r.position_m))(_late_record(new_drive, model, 0.0))
    )
    old = detect_impact(aligned.time_s, aligned.force_N, aligned.position_m)
    assert abs(truth.time_s - old.time_s) > 1.5e-3  # the impact really moved by ~2 ms
    # The rig's valve answers 1.7 ms later than the model's: measured from the run-up.
    late = runup_shift(model, drive.drive_V, aligned, 0.030, TARGET).shift_s
    forecast = predict_impact_time(
        model, aligned, drive.drive_V, new_values, TARGET, runup_shift_s=late
    )
    assert forecast == pytest.approx(truth.time_s, abs=1e-4)
    # Without the run-up shift the forecast is off by the dead-time error of the model.
    naive = predict_impact_time(model, aligned, drive.drive_V, new_values, TARGET)
    assert abs(naive - truth.time_s) > abs(forecast - truth.time_s)


def test_event_aligned_change_moves_a_correction_to_the_forecast_impact(model, drive) -> None:
    record = _late_record(drive, model, 0.0)
    aligned = align_record(record, drive)
    impact = detect_impact(aligned.time_s, aligned.force_N, aligned.position_m)
    t = drive.time_s
    # A correction that is a run-up change (speeds up the piston from 20 ms on) plus a
    # bump at the impact: the bump must move with the impact that the run-up change moves.
    bump = 0.3 * np.exp(-(((t - impact.time_s) / 5e-4) ** 2))
    ramp = np.where(t >= 0.020, 0.15, 0.0) * np.clip((t - 0.020) / 0.002, 0, 1)
    ramp = ramp * (t <= impact.time_s + 0.004)
    change = bump + ramp
    late = runup_shift(model, drive.drive_V, aligned, 0.015, TARGET).shift_s
    moved, shift, predicted = event_aligned_change(
        model, aligned, drive.drive_V, change, TARGET, runup_shift_s=late
    )
    assert shift < -2e-4  # a faster run-up: earlier impact
    assert predicted == pytest.approx(impact.time_s + shift, abs=1e-6)
    assert _peak_time(t, moved - ramp) == pytest.approx(predicted, abs=2e-4)


def test_shift_correction_interpolates_fractional_shifts() -> None:
    t = np.arange(100) * 1e-4
    c = np.exp(-(((t - 5e-3) / 5e-4) ** 2))
    moved = shift_correction(t, c, 0.25e-4)
    expected = np.exp(-(((t - 5.025e-3) / 5e-4) ** 2))
    assert np.max(np.abs(moved - expected)) < 0.01
    assert moved[0] == pytest.approx(c[0], abs=1e-6)
