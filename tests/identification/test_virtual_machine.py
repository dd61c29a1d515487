"""Identification on the virtual machine's records (sensor noise, nonlinear plant).

Identification starts from the operator's datasheet (``load_reference_machine()``) and
sees only records. The *tests* then read the VM's truth file through the machine
package to check the accuracy. "True" values:

* ω₂: the truth's linearised actuator frequency by eq. 15, sqrt(2kA²/M) with
  k = B / V at mid stroke — the VM itself is nonlinear, with chamber volumes that vary
  with position (eq. 30), frame and load-cell dynamics, friction;
* ω₁, delay: the truth's valve parameters (the VM's valve also has slew-rate limit,
  hysteresis and overlap, which the linear valve model of eq. 4 does not);
* the calibration: the VM's own noise-free steady-state table (``calibration_table``).

Model quality where no single true value exists (ζ₂₀, ζ₂₁, c₁ are properties of the
linearised model): prediction fit on held-out records of other seeds, velocities and
specimen strengths.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrt_gui.identification import compare_specimen, compare_square_wave

from .conftest import STANDARD_SPECIMEN_VELOCITIES


@pytest.fixture(scope="module")
def truth():
    from hrt_gui.machine.truth import MachineTruth, default_truth_path

    return MachineTruth.from_toml(default_truth_path())


def test_omega2_within_5_percent_of_the_linearised_truth(identified, truth) -> None:
    k = truth.B / (0.5 * (truth.V10 + truth.V20))
    omega2_true = math.sqrt(2.0 * k * truth.area**2 / truth.M)  # eq. 15
    omega2 = identified.model.omega2
    assert abs(omega2 / omega2_true - 1.0) < 0.05, (omega2, omega2_true)
    # ... and much closer than the datasheet estimate it started from.
    assert abs(omega2 - omega2_true) < 0.2 * abs(identified.initial.omega2 - omega2_true)


def test_valve_within_10_percent_and_delay_within_one_sample(identified, truth) -> None:
    model = identified.model
    assert abs(model.omega1 / truth.omega1 - 1.0) < 0.10, model.omega1
    dt = 1.0 / 10_000.0
    assert abs(round(model.delay / dt) - round(truth.delay / dt)) <= 1, model.delay


def test_calibration_within_2_percent_of_the_true_steady_state(identified, vm) -> None:
    true_table = vm.calibration_table()
    fit = identified.fits["calibration"]
    for point in fit.points:
        true = float(true_table.velocity(point.drive_V))
        assert abs(point.velocity_m_s / true - 1.0) < 0.02, (point.drive_V, point.velocity_m_s)
    # Between the measured points too (both directions, away from the deadband).
    drives = np.concatenate([np.linspace(-6.0, -0.5, 23), np.linspace(0.5, 6.0, 23)])
    ratio = identified.model.calibration.velocity(drives) / true_table.velocity(drives)
    assert np.max(np.abs(ratio - 1.0)) < 0.02


def test_held_out_square_waves_predicted_with_fit_above_80(identified, held_out) -> None:
    check = compare_square_wave(identified.model, held_out["square_wave"])
    figures = [s.fit_percent for s in check.segments]
    assert check.fit_percent >= 80.0, figures
    assert min(figures) >= 80.0, figures


def test_held_out_specimen_tests_predicted_with_fit_above_80(identified, held_out) -> None:
    model = identified.model
    check = compare_specimen(model, held_out["specimen"], held_out["specimen_velocities"])
    figures = [s.fit_percent for s in check.segments]
    assert check.fit_percent >= 80.0, figures
    assert min(figures) >= 75.0, figures


def test_c1_above_zero_beats_c1_zero(identified, standard_set, held_out) -> None:
    model = identified.model
    assert model.c1 > 0.0
    for records, speeds in (
        (standard_set["specimen"], STANDARD_SPECIMEN_VELOCITIES),
        (held_out["specimen"], held_out["specimen_velocities"]),
    ):
        with_c1 = compare_specimen(model, records, speeds).fit_percent
        without = compare_specimen(model, records, speeds, c1=0.0).fit_percent
        assert with_c1 > without + 1.0, (with_c1, without)
    # A fairer rival: c1 = 0 with the force-path mass re-tuned for it on the training
    # records (grid search), judged on the held-out records.
    import dataclasses

    def fit_for(mass: float, records, speeds) -> float:
        trial = model.with_updates(machine=dataclasses.replace(model.machine, M=mass))
        return compare_specimen(trial, records, speeds, c1=0.0).fit_percent

    masses = np.linspace(15.0, 80.0, 27)
    best = max(
        masses, key=lambda m: fit_for(m, standard_set["specimen"], STANDARD_SPECIMEN_VELOCITIES)
    )
    rival = fit_for(best, held_out["specimen"], held_out["specimen_velocities"])
    tuned = compare_specimen(model, held_out["specimen"], held_out["specimen_velocities"])
    assert tuned.fit_percent > rival


def test_every_step_reports_quality_and_provenance(identified) -> None:
    model = identified.model
    assert set(identified.fits) == {
        "calibration",
        "shut_valve",
        "square_wave",
        "spool_rate",
        "specimen",
    }
    for name, fit in identified.fits.items():
        assert model.fits[name]["fit_percent"] == pytest.approx(fit.fit_percent)
        assert all(np.isfinite(v) and v >= 0 for v in fit.uncertainties.values()), name
    records = model.provenance["records"]
    assert len(records["calibration"]) == 16 and len(records["specimen"]) == 4
    assert all(len(r["sha256"]) == 64 for role in records.values() for r in role)
    from hrt_gui.model.parameters import load_reference_machine

    assert model.provenance["machine_datasheet"] == load_reference_machine().to_dict()
