"""Drive ↔ record consistency before learning (:mod:`hrt_gui.learning.drive_record_check`).

Records come from the independent rig of :mod:`tests.learning.helpers` and from this
project's virtual machine; the mismatched pair is the 5 m/s drive with the record of the
2.5 m/s test (their constant levels differ by the calibration table's 1.3 V).
"""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.learning.drive_record_check import (
    N_LSB,
    DriveRecordMismatch,
    channel_noise_V,
    check_drive_record,
    drive_tolerance,
    lsb_V,
)
from hrt_gui.learning.methods import iterate
from hrt_gui.learning.model_based.forecast import check_before_shot
from hrt_gui.learning.model_based.warm_start import warm_start
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.learning.settings import IterationSettings
from hrt_gui.machine import procedures
from hrt_gui.machine.virtual_machine import VirtualMachine
from hrt_gui.record import Record
from tests.learning.helpers import rig_record


def _drive(model, velocity_m_s: float, name: str):
    drive = constant_drive(model, velocity_m_s, 0.08, 10_000.0)
    drive.source = name
    return drive


def _retimed(record: Record, shift_s: float, rate_Hz: float, name: str) -> Record:
    """The record as a controller with another clock and rate would log it.

    Its time axis starts at 0 at the record's first sample (``shift_s`` after the
    original start on the drive's clock) and every channel is resampled to ``rate_Hz``.
    """
    start = float(record.time_s[0]) + shift_s
    local = np.arange(0.0, float(record.time_s[-1]) - start, 1.0 / rate_Hz)
    channels = {
        k: np.interp(local + start, record.time_s, v)
        for k, v in record.channels().items()
        if k != "time_s"
    }
    return Record(local, **channels, metadata=dict(record.metadata), source=name)


def test_tolerance_is_a_few_lsb_plus_the_channels_noise() -> None:
    # 16 bits over ±10 V: one step is 20 V / 65536 = 0.305 mV.
    assert lsb_V(10.0) == pytest.approx(20.0 / 65536.0)
    assert drive_tolerance(10.0) == pytest.approx(N_LSB * 20.0 / 65536.0)
    rng = np.random.default_rng(1)
    smooth = np.linspace(0.0, 2.0, 200_000)
    sigma = 1e-3
    estimate = channel_noise_V(smooth + sigma * rng.standard_normal(smooth.size))
    assert estimate == pytest.approx(sigma, rel=0.02)
    assert drive_tolerance(10.0, estimate) == pytest.approx(N_LSB * lsb_V(10.0) + 6 * estimate)
    # The noise term is capped: a channel too noisy to tell drives apart is not waved through.
    assert drive_tolerance(10.0, 1.0) == pytest.approx(N_LSB * lsb_V(10.0) + 0.05)


def test_the_matching_pair_passes(model) -> None:
    drive = _drive(model, 3.0, "D0.csv")
    record = rig_record(drive, model)
    check = check_drive_record(drive, record)
    assert check.status == "ok" and check.reasons == ()
    assert check.max_difference_V <= check.tolerance_V
    assert abs(check.lag_s) < drive.dt_s  # the rig's record shares the drive's clock


def test_a_noisy_drive_channel_of_the_matching_pair_passes(model) -> None:
    drive = _drive(model, 3.0, "D0.csv")
    clean = rig_record(drive, model)
    sigma = 2e-3  # 2 mV of logging noise, 6.5 LSB at 10 V: beyond the quantisation budget
    noise = sigma * np.random.default_rng(3).standard_normal(clean.n_samples)
    record = Record(
        clean.time_s, clean.drive_V + noise, clean.position_m, clean.force_N, source="noisy"
    )
    check = check_drive_record(drive, record)
    assert check.status == "ok", check.message()
    assert check.tolerance_V == pytest.approx(N_LSB * lsb_V(10.0) + 6 * sigma, rel=0.1)
    # The same noise on the 2.5 m/s record does not hide its 1.3 V.
    other = rig_record(_drive(model, 2.5, "D25.csv"), model)
    noisy_other = Record(
        other.time_s, other.drive_V + noise, other.position_m, other.force_N, source="R25"
    )
    assert check_drive_record(drive, noisy_other).refused


def test_a_5_m_s_drive_with_the_record_of_a_2_5_m_s_test_is_refused(model) -> None:
    d5, d25 = _drive(model, 5.0, "D5.csv"), _drive(model, 2.5, "D25.csv")
    record = rig_record(d25, model)
    record.source = "R25.csv"
    # The calibration table's levels for the two targets: the channel differs by this.
    level_gap = float(model.calibration.drive(5.0) - model.calibration.drive(2.5))
    assert level_gap > 1.0
    check = check_drive_record(d5, record)
    assert check.refused
    assert check.max_difference_V == pytest.approx(level_gap, rel=0.05)
    message = check.message()
    assert "record R25.csv was not made with drive D5.csv" in message
    assert "drive channel differs by" in message and "tolerance" in message
    with pytest.raises(DriveRecordMismatch, match=r"R25\.csv was not made with drive D5\.csv"):
        iterate("linear", model, d5, record, 5.0)
    with pytest.raises(DriveRecordMismatch, match=r"R25\.csv was not made with drive D5\.csv"):
        warm_start(model, d5, record, 5.0, 70e3)
    # Nor is a forecast made from the pair (the probe's "forecast 0.28 m/s, shot 3.21").
    with pytest.raises(DriveRecordMismatch, match=r"R25\.csv was not made with drive D5\.csv"):
        check_before_shot(model, d5, record, d5, 5.0)


def test_a_record_of_the_previous_iteration_is_refused(model) -> None:
    # Two drives that differ only inside the profiling window: a record of the first
    # is not a record of the second.
    d0 = _drive(model, 3.0, "D0.csv")
    r0 = rig_record(d0, model)
    result = iterate("linear", model, d0, r0, 3.0, IterationSettings(c1=0.7))
    d1 = result.drive
    d1.source = "D1.csv"
    change = float(np.max(np.abs(d1.drive_V - d0.drive_V)))
    assert change > 10 * drive_tolerance(model.machine.drive_full_scale)
    check = check_drive_record(d1, r0)
    assert check.refused and check.max_difference_V == pytest.approx(change, rel=0.1)
    t0, t1 = result.window
    assert t0 <= check.at_time_s <= t1  # the difference is where the drives differ


def test_a_record_shifted_by_a_few_ms_and_resampled_still_passes(model) -> None:
    drive = _drive(model, 3.0, "D0.csv")
    original = rig_record(drive, model, pretrigger_s=0.01)
    shift = 0.0037  # the controller started logging 6.3 ms before the drive (10 − 3.7)
    record = _retimed(original, shift, 17_000.0, "R0_17kHz.csv")
    expected_lag = -(float(original.time_s[0]) + shift)  # record time of drive sample 0
    aligned = check_drive_record(drive, record, IterationSettings(align="drive"))
    assert aligned.status == "ok", aligned.message()
    # A constant drive's only feature is its start step, which falls between two record
    # samples: the lag is known to one record interval.
    assert aligned.lag_s == pytest.approx(expected_lag, abs=record.dt_s)
    # Time alignment would assume the record shares the drive's clock: the pair is
    # accepted, with a warning that names the offset to use.
    timed = check_drive_record(drive, record)
    assert timed.status == "warning"
    assert "--align drive" in timed.message() and f"{timed.lag_s:.6g}" in timed.message()
    # And the learning step runs on it.
    result = iterate("linear", model, drive, record, 3.0, IterationSettings(align="drive"))
    assert result.drive_record.status == "ok"
    assert result.details["time_offset_s"] == pytest.approx(expected_lag, abs=record.dt_s)


def test_a_record_without_drive_channel_warns(model) -> None:
    drive = _drive(model, 3.0, "D0.csv")
    full = rig_record(drive, model)
    record = Record(
        full.time_s, np.zeros(full.n_samples), full.position_m, full.force_N, source="R.csv"
    )
    check = check_drive_record(drive, record)
    assert check.status == "warning" and not check.refused
    assert "no drive channel" in check.message() and check.max_difference_V is None
    result = iterate("linear", model, drive, record, 3.0)
    assert result.drive_record.status == "warning"


def test_a_record_that_misses_the_profiling_window_is_refused(model) -> None:
    drive = _drive(model, 3.0, "D0.csv")
    full = rig_record(drive, model)
    loaded = np.flatnonzero(full.force_N > 1000.0)
    # Cut the record 1 ms after the test: the 5 ms after it are not covered.
    end = int(loaded[-1]) + round(0.001 * full.sample_rate_Hz)
    cut = Record(
        full.time_s[:end],
        full.drive_V[:end],
        full.position_m[:end],
        full.force_N[:end],
        source="short.csv",
    )
    check = check_drive_record(drive, cut)
    assert check.refused and "profiling window" in check.message()


def test_metadata_of_the_virtual_machine_run_are_compared() -> None:
    vm = VirtualMachine.default()
    record = procedures.initial_specimen_test(vm, 2.5, 50e3)
    drive = vm.constant_drive(2.5, procedures.DEFAULT_SPECIMEN_DURATION_S, 10_000.0)
    drive.source = "D25.csv"
    assert check_drive_record(drive, record).status == "ok"
    # Same samples, but the drive says it was made for another target.
    drive.metadata["target_velocity_m_s"] = "5"
    check = check_drive_record(drive, record)
    assert check.refused and "target velocity 2.5 m/s in the record, 5 m/s" in check.message()
    drive.metadata["target_velocity_m_s"] = "2.5"
    drive.metadata["sample_rate_Hz"] = "20000"
    check = check_drive_record(drive, record)
    assert check.refused and "sample_rate_Hz = 20000 Hz" in check.message()
