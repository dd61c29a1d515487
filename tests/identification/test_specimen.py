"""Step 5: c₁ (eq. 19), its velocity dependence and the force-path mass (round trip)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hrt_gui.errors import RecordContentError
from hrt_gui.identification import compare_specimen, fit_c1, initial_model
from hrt_gui.model.linear_plant import simulate_linear
from hrt_gui.model.parameters import load_reference_machine

from .synthetic import FS_HZ, record

CASES = [(1.25, 50e3, 0.8), (1.25, 90e3, 0.8), (2.5, 50e3, 0.4), (2.5, 90e3, 0.4)]


def specimen_records(model, mass_kg: float | None = None):
    truth = (
        model
        if mass_kg is None
        else model.with_updates(machine=dataclasses.replace(model.machine, M=mass_kg))
    )
    t = np.arange(800) / FS_HZ
    records, velocities = [], []
    for i, (drive_V, peak_N, c1) in enumerate(CASES):
        drive = np.full(t.size, drive_V)
        force = np.interp(t, [0, 0.045, 0.048, 0.0482, 1], [0, 0, peak_N, 0, 0])
        operating = float(model.calibration.velocity(drive_V))
        v = simulate_linear(truth.with_updates(c1=c1), drive, force, 1 / FS_HZ, operating)
        noisy = force + np.random.default_rng(i).normal(0.0, 40.0, t.size)
        records.append(record(drive, v, noisy, seed=i, source=f"specimen {i}"))
        velocities.append(operating)
    return records, velocities


@pytest.fixture(scope="module")
def model():
    return initial_model(load_reference_machine()).with_updates(zeta20=0.03)


def test_c1_by_velocity_round_trip(model) -> None:
    records, velocities = specimen_records(model)
    fit = fit_c1(records, model, velocities, fit_mass=False)
    speeds = sorted(fit.c1_by_velocity)
    assert len(speeds) == 2
    assert fit.c1_by_velocity[speeds[0]] == pytest.approx(0.8, abs=0.02)
    assert fit.c1_by_velocity[speeds[1]] == pytest.approx(0.4, abs=0.02)
    assert 0.4 < fit.c1 < 0.8
    assert fit.fit_percent > 98.0
    # c1 > 0 explains the velocity drop better than c1 = 0 (eq. 18-19).
    assert fit.fit_percent > fit.fit_percent_c1_zero + 10.0
    tuned = fit.model
    check = compare_specimen(tuned, records, velocities)
    assert check.fit_percent == pytest.approx(fit.fit_percent)
    assert compare_specimen(tuned, records, velocities, c1=0.0).fit_percent == pytest.approx(
        fit.fit_percent_c1_zero
    )


def test_force_path_mass_round_trip(model) -> None:
    records, velocities = specimen_records(model, mass_kg=31.0)  # datasheet: other
    fit = fit_c1(records, model, velocities, fit_mass=True, by_velocity=False)
    assert fit.parameters["M"] == pytest.approx(31.0, rel=0.02)
    assert fit.model.machine.M == pytest.approx(fit.parameters["M"])
    assert np.isfinite(fit.uncertainties["M"]) and fit.uncertainties["M"] > 0


def test_measured_velocity_as_default_target(model) -> None:
    records, velocities = specimen_records(model)
    fit = fit_c1(records, model, None, fit_mass=False, by_velocity=False)
    assert np.allclose(fit.operating_velocities_m_s, velocities, rtol=0.01)


def test_record_without_force_is_named(model) -> None:
    records, velocities = specimen_records(model)
    empty = record(np.full(800, 1.0), np.full(800, 2.0), np.zeros(800), source="no_force.csv")
    with pytest.raises(RecordContentError, match=r"no_force\.csv.*no force above"):
        fit_c1([records[0], empty], model, [velocities[0], 2.0])


def test_automatic_mass_tuning_only_when_the_data_ask_for_it(model) -> None:
    records, velocities = specimen_records(model)  # datasheet mass is the true mass
    kept = fit_c1(records, model, velocities, by_velocity=False)
    assert not kept.details["mass_fitted"] and "M" not in kept.parameters
    assert kept.model.machine == model.machine
    heavy, velocities = specimen_records(model, mass_kg=1.4 * model.machine.M)
    tuned = fit_c1(heavy, model, velocities, by_velocity=False)
    assert tuned.details["mass_fitted"]
    assert tuned.parameters["M"] == pytest.approx(1.4 * model.machine.M, rel=0.03)
    gain = tuned.details["fit_percent_fitted_mass"] - tuned.details["fit_percent_datasheet_mass"]
    assert gain > 2.0


def test_c1_is_bounded_by_the_specimens_force_not_the_load_cells_ringing() -> None:
    """Eq. 18: r(c₁F) needs c₁F below the stall force A(Ps − Pr), for the force the
    specimen carried. Strong specimens hit at 5 m/s ring the load cell above it: bounded
    by that raw peak, c₁ was held at the bound (0.856 on these records, both velocity
    groups the same value). The medium50 machine identified from its default simulated
    tests and its operator's datasheet, as ``hrt simulate`` and ``hrt identify`` make them."""
    import numpy as np

    from hrt_gui.datasheets import load_datasheet
    from hrt_gui.identification import identify
    from hrt_gui.machine.procedures import (
        calibration_runs,
        initial_specimen_test,
        shut_valve_test,
        square_wave_tests,
    )
    from hrt_gui.machine.virtual_machine import VirtualMachine

    vm = VirtualMachine.shipped("medium50")
    cases = [(v, f) for v in (2.5, 5.0) for f in (34e3, 68e3)]
    specimen = [initial_specimen_test(vm, v, f) for v, f in cases]
    datasheet = load_datasheet("medium50")
    result = identify(
        datasheet,
        calibration_runs(vm),
        shut_valve_test(vm),
        square_wave_tests(vm),
        specimen,
        specimen_velocities_m_s=[v for v, _ in cases],
    )
    stall = datasheet.area * datasheet.pressure_drop
    raw_bound = 0.95 * stall / max(float(np.max(r.force_N)) for r in specimen)
    model = result.model
    assert model.c1 > raw_bound  # the raw peak's bound would have held it
    assert len(set(model.c1_by_velocity.values())) == 2  # each velocity group its own c₁
