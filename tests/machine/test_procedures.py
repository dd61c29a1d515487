"""Identification procedures and specimens on the virtual machine."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.machine import (
    TABLE1_CASES,
    ElasticPlasticSpecimen,
    RateSensitiveSpecimen,
    VirtualMachine,
    calibration_runs,
    make_specimen,
    shut_valve_test,
    square_wave_tests,
)
from hrt_gui.machine.procedures import slack_for_hit_time, square_wave_drive
from hrt_gui.record import DriveSignal

RATE = 10_000.0


def test_calibration_table_is_monotone_with_deadband(vm: VirtualMachine) -> None:
    table = vm.calibration_table()
    assert np.all(np.diff(table.velocity_m_s) >= 0)
    # Antisymmetric (symmetric actuator) and ~20 m/s class: 1.5-2.5 (m/s)/V in the middle.
    np.testing.assert_allclose(table.velocity(2.0), -table.velocity(-2.0), rtol=0.02)
    assert 1.5 < float(table.slope(2.0)) < 2.5
    # Overlap and hysteresis make a small drive give much less than the mid-range gain.
    assert table.velocity(0.1) < 0.1 * table.slope(2.0)


def test_calibration_runs_both_directions_stay_off_the_stops(vm: VirtualMachine) -> None:
    records = calibration_runs(vm, [1.0, -1.0, 6.0])
    assert [r.metadata["drive_level_V"] for r in records] == ["1", "-1", "6"]
    lo, hi = vm.stroke_limits_m
    for record in records:
        level = float(record.metadata["drive_level_V"])
        velocity = np.diff(record.position_m[-60:]).mean() * RATE
        assert np.sign(velocity) == np.sign(level)
        assert lo < record.position_m.min() and record.position_m.max() < hi
    with pytest.raises(InputError):
        calibration_runs(vm, [0.0])


def test_shut_valve_test_shuts_at_mid_stroke(vm: VirtualMachine) -> None:
    record = shut_valve_test(vm)
    shut = float(record.metadata["shut_time_s"])
    i = round(shut * RATE)
    assert record.drive_V[i - 1] > 0 and np.all(record.drive_V[i:] == 0)
    assert record.position_m[i] == pytest.approx(0.0, abs=2e-4)
    # After the shut the piston stops within a few mm (oil columns, no flow).
    assert np.ptp(record.position_m[i + 100 :]) < 3e-3


def test_square_wave_tests(vm: VirtualMachine) -> None:
    records = square_wave_tests(vm, [1.0, 5.0])
    assert len(records) == 2
    drive = square_wave_drive(vm, 2.5)
    level = float(vm.calibration_table().drive(2.5))
    assert set(np.round(np.unique(drive.drive_V), 9)) == set(
        np.round([level, 0.8 * level, 1.2 * level], 9)
    )
    lo, hi = vm.stroke_limits_m
    assert all(lo < r.position_m.max() < hi for r in records)


def test_slack_sets_the_hit_time(vm: VirtualMachine) -> None:
    drive = vm.constant_drive(2.5, 0.07)
    slack = slack_for_hit_time(vm, drive, 0.042)
    specimen = ElasticPlasticSpecimen(50e3, 0.01, 2e7, slack_m=slack)
    record = vm.run(drive, specimen)
    first = record.time_s[np.flatnonzero(record.force_N > 1000)[0]]
    assert first == pytest.approx(0.042, abs=5e-4)


def test_specimen_breaks_at_its_breaking_force(vm: VirtualMachine) -> None:
    # Slow pull (0.5 m/s): rate-independent specimen peaks at its breaking force and then
    # carries nothing (apart from the decaying ringing of the grip on the load cell).
    drive = vm.constant_drive(0.5, 0.09)
    specimen = ElasticPlasticSpecimen(20e3, 0.004, 2e7, yield_ratio=0.7, slack_m=0.02)
    sim = vm.simulate(drive, specimen)
    force = sim.channels["specimen_N"]
    assert force.max() == pytest.approx(20e3, rel=0.02)
    assert sim.channels["damage"][-1] == pytest.approx(1.0)
    assert np.all(force[-100:] < 1.0)


def test_rate_sensitive_specimen_is_stronger_when_fast(vm: VirtualMachine) -> None:
    drive = vm.constant_drive(5.0, 0.07)
    slack = slack_for_hit_time(vm, drive, 0.042)
    base = {"breaking_force_N": 20e3, "elongation_at_break_m": 0.006, "slack_m": slack}
    plain = vm.simulate(drive, ElasticPlasticSpecimen(**base)).channels["specimen_N"].max()
    fast = RateSensitiveSpecimen(**base)
    rate = vm.simulate(drive, fast).channels["specimen_N"].max()
    # Cowper-Symonds: factor 1 + (eps_dot / C)^(1/p) at eps_dot ≈ (3-5 m/s) / 30 mm.
    low = 1 + (3.0 / fast.gauge_length_m / fast.cowper_symonds_C_per_s) ** 0.2
    high = 1 + (5.0 / fast.gauge_length_m / fast.cowper_symonds_C_per_s) ** 0.2
    assert low * 0.95 < rate / plain < high * 1.05


def test_compression_specimen_resists_with_positive_force(vm: VirtualMachine) -> None:
    drive = vm.constant_drive(2.5, 0.07)
    specimen = ElasticPlasticSpecimen(
        40e3, 0.006, 2e7, slack_m=0.1, mode="compression", residual_force_ratio=0.3
    )
    sim = vm.simulate(drive, specimen)
    force = sim.channels["specimen_N"]
    assert force.max() == pytest.approx(40e3, rel=0.05)
    assert sim.channels["damage"][-1] == pytest.approx(1.0)
    # A crushed specimen keeps carrying part of the load.
    assert force[-1] > 0.1 * 40e3


def test_specimen_parameters_are_checked() -> None:
    with pytest.raises(InputError, match="bogus"):
        make_specimen("elastic-plastic", breaking_force_N=1e3, elongation_at_break_m=0.01, bogus=1)
    with pytest.raises(InputError, match="elongation"):
        ElasticPlasticSpecimen(100e3, 0.001, 2e7)
    with pytest.raises(InputError, match="mode"):
        ElasticPlasticSpecimen(1e3, 0.01, mode="shear")
    with pytest.raises(InputError):
        make_specimen("brittle", breaking_force_N=1e3)


def test_table1_cases_are_the_papers() -> None:
    assert TABLE1_CASES == [(2.5, 50e3), (2.5, 100e3), (5.0, 50e3), (5.0, 100e3)]


def test_drive_start_before_zero_is_hold(vm: VirtualMachine) -> None:
    # The valve holds at 0 V before the drive starts: a run starts from rest.
    drive = DriveSignal.uniform(np.full(200, 3.0), RATE)
    sim = vm.simulate(drive)
    assert sim.channels["velocity_m_s"][0] == 0.0
    assert abs(sim.channels["velocity_m_s"][10]) < 0.05  # still within the valve delay


def test_variation_scatters_hit_time_and_strength(vm: VirtualMachine) -> None:
    from hrt_gui.machine import Variation, initial_specimen_test

    hits, peaks = [], []
    for seed in range(8):
        record = initial_specimen_test(vm, 2.5, 50e3, seed=seed, variation=Variation())
        hits.append(record.time_s[np.flatnonzero(record.force_N > 1000)[0]])
        peaks.append(np.percentile(record.force_N, 99.5))
    # Jitter 0.3 ms and a 0.5 mm grip tolerance at 2.5 m/s (0.2 ms): about 0.36 ms rms.
    assert 0.1e-3 < np.std(hits) < 1.0e-3
    # 3 % strength scatter.
    assert 0.005 < np.std(peaks) / np.mean(peaks) < 0.08
