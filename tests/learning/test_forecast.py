"""The check before the shot: convergence curves, robustness corners, forecast and warnings."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from hrt_gui.learning import IterationSettings, constant_drive
from hrt_gui.learning.model_based.forecast import (
    check_before_shot,
    convergence_curves,
    linear_update_response,
    model_based_update_response,
    parameter_corners,
    plant_response,
)
from hrt_gui.learning.model_based.full_grid import prepare_full
from hrt_gui.learning.model_based.iteration import model_based_iteration
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.model.discrete import delay_samples, pole_mapped
from hrt_gui.model.linear import force_factor
from hrt_gui.record import DriveSignal
from hrt_gui.signals.filters import record_velocity
from tests.learning.helpers import rig_record

TARGET = 3.0
RATE = 10_000.0
TS = 1.0 / RATE


@pytest.fixture(scope="module")
def first_run(model):
    drive = constant_drive(model, TARGET, 0.08, RATE)
    return drive, rig_record(drive, model, rate_Hz=RATE, pretrigger_s=0.0)


def test_plant_response_matches_scipy_freqz_of_figure_3(model) -> None:
    """Reference: scipy.signal.freqz of D(z)·V(z)·slope·r·A(z) built from eq. 22–25."""
    f = np.array([1.0, 50.0, 200.0, 1000.0])
    g = plant_response(model, f, TS, TARGET, force_N=40e3)
    v = pole_mapped(model.omega1, model.zeta1, TS)
    a = pole_mapped(model.omega2, model.zeta2(TARGET), TS)
    td = delay_samples(model.delay, TS)
    w = 2 * np.pi * f * TS
    _, hv = signal.freqz([v.b], [1, v.a1, v.a2], worN=w)
    _, ha = signal.freqz([a.b], [1, a.a1, a.a2], worN=w)
    slope = float(model.calibration.slope(model.calibration.drive(TARGET)))
    r = float(force_factor(40e3, model.c1, model.machine.area, model.machine.pressure_drop))
    expected = np.exp(-1j * w * td) * hv * ha * slope * r
    assert np.allclose(g, expected, rtol=1e-10, atol=1e-12)


def test_linear_update_is_the_inverse_times_the_zero_phase_low_pass(model) -> None:
    """Closed form: L·G = |(1−p)/(1−p e^{−jωT})|² for the exact inverse of Figure 4."""
    f = np.linspace(10.0, 4000.0, 50)
    p = 0.7
    lg = linear_update_response(model, f, TS, TARGET, p=p) * plant_response(model, f, TS, TARGET)
    z = np.exp(1j * 2 * np.pi * f * TS)
    assert np.allclose(lg, np.abs((1 - p) / (1 - p / z)) ** 2)


def test_model_based_update_contracts_for_the_nominal_model(model) -> None:
    """Closed form: |1 − L·G| = λ/(|G|² + λ) ∈ (0, 1) for the norm-optimal update."""
    f = np.linspace(10.0, 4990.0, 200)
    options = ModelBasedOptions()
    lg = model_based_update_response(model, f, TS, TARGET, options) * plant_response(
        model, f, TS, TARGET, c1=options.c1
    )
    assert np.allclose(lg.imag, 0.0, atol=1e-12)
    assert np.all((np.abs(1 - lg) > 0) & (np.abs(1 - lg) < 1))


def test_robust_convergence_is_worse_than_nominal_and_limits_the_trusted_band(model) -> None:
    f, nominal, worst, trusted = convergence_curves(model, TS, TARGET, method="linear", c1=0.7)
    assert np.all(worst >= nominal - 1e-12)
    # The exact inverse with a 0.1 ms dead-time error: |1 − e^{−jωΔ}L_p| reaches 1 well
    # below Nyquist (phase error ωΔ = 60° at 1.67 kHz without the low-pass).
    assert trusted < 0.5 * RATE / 2
    assert np.all(worst[f < trusted] < 1.0)


def test_check_before_shot_forecasts_and_stays_quiet_for_a_sound_drive(model, first_run) -> None:
    drive, record = first_run
    result = model_based_iteration(model, drive, record, TARGET, IterationSettings())
    check = check_before_shot(model, drive, record, result.drive, TARGET)
    assert check.forecast_e_max_m_s == pytest.approx(result.details["forecast_e_max_m_s"])
    # (Its eq. 35 figure may be above the last run's: the update weighs the motion after
    # the break little, ModelBasedOptions.post_break_weight.) The warning about a worse
    # forecast judges the headline, over the test (hit → break).
    forecast_test = result.details["forecast_e_max_test_m_s"]
    assert check.forecast_e_max_test_m_s == pytest.approx(forecast_test)
    assert check.forecast_e_max_test_m_s < check.last_e_max_test_m_s
    assert not any("larger than the last" in w for w in check.warnings), check.warnings
    assert not any("diverge" in w or "saturates" in w for w in check.warnings), check.warnings
    # The forecast of the last drive is the last test: no warning that it is not.
    replay = check.details["replay_forecast_e_max_test_m_s"]
    assert abs(replay - check.last_e_max_test_m_s) < 0.1 * check.last_e_max_test_m_s
    assert not any("does not reproduce" in w for w in check.warnings), check.warnings
    assert check.details["error_index_fallback"] is None
    lines = check.summary_lines()
    assert any("forecast next run" in line for line in lines)
    assert check.to_dict()["trusted_up_to_Hz"] == check.trusted_up_to_Hz


def test_check_before_shot_warns_about_untrusted_frequencies_and_saturation(
    model, first_run
) -> None:
    drive, record = first_run
    result = model_based_iteration(model, drive, record, TARGET, IterationSettings())
    t = drive.time_s
    window = (t >= result.window[0]) & (t <= result.window[1])
    # A 2.5 kHz ripple inside the window: far above what the update can be trusted for.
    ripple = result.drive.drive_V + window * 0.5 * np.sin(2 * np.pi * 2500.0 * t)
    noisy = DriveSignal(t, ripple, dict(drive.metadata))
    warnings = check_before_shot(model, drive, record, noisy, TARGET).warnings
    assert any("may diverge" in w for w in warnings), warnings
    assert any("valve" in w for w in warnings), warnings
    # A drive that runs into full scale inside the window.
    full = result.drive.drive_V.copy()
    full[window] = np.minimum(full[window] + 9.0 * np.hanning(window.sum()), 10.0)
    warnings = check_before_shot(
        model, drive, record, DriveSignal(t, full, dict(drive.metadata)), TARGET
    ).warnings
    assert any("saturates" in w for w in warnings), warnings


def test_check_before_shot_warns_when_the_forecast_test_is_worse_than_the_last(
    model, first_run
) -> None:
    """A drive lowered by 15 % inside the window slows the piston through the test: the
    forecast over the test (hit → break) is then worse than the last run's, and the
    warning names that figure."""
    drive, record = first_run
    t = drive.time_s
    result = model_based_iteration(model, drive, record, TARGET, IterationSettings())
    window = (t >= result.window[0]) & (t <= result.window[1])
    slower = drive.drive_V * np.where(window, 1.0 - 0.15 * np.hanning(window.size), 1.0)
    check = check_before_shot(
        model, drive, record, DriveSignal(t, slower, dict(drive.metadata)), TARGET
    )
    assert check.forecast_e_max_test_m_s > check.last_e_max_test_m_s
    worse = [w for w in check.warnings if "larger than the last" in w]
    assert len(worse) == 1 and "over the test" in worse[0], check.warnings


def test_check_before_shot_says_when_the_next_drive_is_the_last_one(model, first_run) -> None:
    """When the update finds no better drive it returns the last one; playing it only
    repeats the last test, and the check says so. A changed drive does not get the note."""
    drive, record = first_run
    same = check_before_shot(model, drive, record, drive, TARGET)
    unchanged = [w for w in same.warnings if "equals the last one" in w]
    assert len(unchanged) == 1, same.warnings
    result = model_based_iteration(model, drive, record, TARGET, IterationSettings())
    assert np.max(np.abs(result.correction)) > 0.01
    changed = check_before_shot(model, drive, record, result.drive, TARGET)
    assert not any("equals the last one" in w for w in changed.warnings), changed.warnings


def test_check_before_shot_draws_the_first_steps_lengthened_update(model, first_run) -> None:
    """The first update from the constant drive is applied ``first_step_gain`` times; the
    check's ``|1 − L·G|`` is that of the lengthened update, ``gain · L``."""
    drive, record = first_run
    result = model_based_iteration(model, drive, record, TARGET, IterationSettings())
    gain = result.details["step_gain"]
    assert gain == pytest.approx(ModelBasedOptions().first_step_gain) and gain != 1.0
    check = check_before_shot(model, drive, record, result.drive, TARGET)
    operating = result.details["operating_velocity_m_s"]
    _, lengthened, _, _ = convergence_curves(model, TS, operating, gain=gain)
    _, plain, _, _ = convergence_curves(model, TS, operating)
    np.testing.assert_allclose(check.convergence, lengthened, rtol=1e-12)
    assert np.max(np.abs(check.convergence - plain)) > 1e-3


def _closed_form_plant(model, f, ts, velocity, force_N=0.0, c1=None, **overrides):
    """The hand-written D(z)·V(z)·slope·r·A(z) of eq. 22–25 with the fast-path coefficients."""
    values = {**model.parameters(), **overrides}
    z = np.exp(1j * 2.0 * np.pi * np.asarray(f, float) * ts)
    c1_value = model.c1_at(velocity) if c1 is None else c1
    slope = float(model.calibration.slope(model.calibration.drive(velocity)))
    r = float(force_factor(force_N, c1_value, model.machine.area, model.machine.pressure_drop))
    v = pole_mapped(values["omega1"], values["zeta1"], ts)
    a = pole_mapped(values["omega2"], values["zeta21"] * velocity + values["zeta20"], ts)
    valve = v.b / (1.0 + v.a1 / z + v.a2 / z**2)
    actuator = a.b / (1.0 + a.a1 / z + a.a2 / z**2)
    return z ** (-delay_samples(values["delay"], ts)) * valve * slope * r * actuator


@pytest.mark.parametrize("method", ["linear", "model-based"])
def test_convergence_curves_through_python_control_equal_the_closed_form(
    model, method, monkeypatch
) -> None:
    """|1 − L·G| from python-control's frequency responses = the closed form to 1e-9."""
    f, nominal, worst, trusted = convergence_curves(model, TS, TARGET, method=method, c1=0.7)
    c1 = 0.7 if method == "linear" else ModelBasedOptions().c1
    monkeypatch.setattr("hrt_gui.learning.model_based.forecast.plant_response", _closed_form_plant)
    if method == "linear":
        update = linear_update_response(model, f, TS, TARGET, c1=c1)
    else:
        update = model_based_update_response(model, f, TS, TARGET)
    expected = np.abs(1.0 - update * _closed_form_plant(model, f, TS, TARGET, c1=c1))
    expected_worst = expected.copy()
    for corner in parameter_corners(model):
        g = _closed_form_plant(model, f, TS, TARGET, c1=c1, **corner)
        expected_worst = np.maximum(expected_worst, np.abs(1.0 - update * g))
    np.testing.assert_allclose(nominal, expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(worst, expected_worst, rtol=1e-9, atol=1e-12)
    bad = np.flatnonzero(expected_worst >= 1.0)
    assert trusted == (f[bad[0]] if bad.size else 0.5 / TS)


def test_where_the_model_does_not_reproduce_the_last_test_the_error_is_read_by_time() -> None:
    """The forecast of an unchanged drive, its model error read by elongation, can miss
    the test it learns from (table1 "45%-long" of ``hrt bench machines``, seed 0, its
    third update: 0.17 m/s against the measured 0.33 m/s e_max over the test, whose
    largest error sits on the last sample before the break, where the forecast specimen
    already broke). The update then reads the error at the same instant, where the
    forecast velocity of the last drive is the last test's (closed form:
    ``v̂(w_k) = v_measured``), and the check says so, naming both figures. Its e_max over
    the test is still 0.17 m/s here: the forecast specimen, 6 µm ahead of the last test's
    position, breaks one sample earlier, before that sample (docs/beyond-the-paper.md §6,
    "Where e_max falls after the third iteration"), and the by-time figure reads 0.173
    m/s too: the fallback does not help this case. (Until the forecast read the
    last test's post-break error from its break, 2026-12-18, the case was figure2
    "90%-long", second update, where the by-time figure met the test within 1 %.)"""
    from hrt_gui.experiments.family_bench import CaseTask, MachinesConfig, run_case
    from hrt_gui.experiments.identified import family_identified_model
    from hrt_gui.learning.model_based.problem import REPLAY_MISMATCH
    from hrt_gui.machine import family

    name = "table1"
    member = family.member(name)
    index = [m.name for m in family.members()].index(name)
    case_index, case = next((i, c) for i, c in enumerate(member.cases) if c.name == "45%-long")
    config = MachinesConfig(machines=(name,), iterations=3, jobs=1)
    model = family_identified_model(name, 0)
    task = CaseTask(name, index, False, case, case_index, None, model, config)
    records, drives = {}, {}
    run_case(
        task,
        on_shot=lambda m, k, r: records.update({(m, k): r}),
        on_drive=lambda m, k, d: drives.update({(m, k): d}),
    )
    key = ("model-based", 2)
    check = check_before_shot(
        model, drives[key], records[key], drives[("model-based", 3)], case.velocity_m_s
    )
    last = check.last_e_max_test_m_s
    fallback = check.details["error_index_fallback"]
    by_elongation = fallback["replay_forecast_e_max_test_m_s"]
    assert fallback["error_index"] == "elongation"
    assert abs(by_elongation - last) > REPLAY_MISMATCH * last
    # By time the figure is 0.173 m/s as well (see the docstring): not asserted equal to
    # the test's, only reported by the check.
    assert math.isfinite(check.details["replay_forecast_e_max_test_m_s"])
    warning = [w for w in check.warnings if "does not reproduce the last test" in w]
    assert len(warning) == 1, check.warnings
    assert f"{by_elongation:.3f} m/s" in warning[0] and f"{last:.3f} m/s" in warning[0]
    assert "reads the model error at the same instant" in warning[0]


def test_the_stall_warning_reads_the_specimen_force_not_the_load_cells_ringing(model) -> None:
    """Closed form: the warning's figure is the specimen's peak over A (Ps − Pr) (eq. 18);
    the load cell's ringing at the impact, which reads above the stall force on a test the
    piston runs through, does not set it off."""
    stall = model.machine.area * model.machine.pressure_drop
    drive = constant_drive(model, TARGET, 0.08, RATE)
    record = rig_record(drive, model, rate_Hz=RATE, pretrigger_s=0.0, breaking_force_N=0.8 * stall)
    hit = int(np.flatnonzero(record.force_N > 1e3)[0])
    after = np.arange(record.n_samples) - hit
    # A 3 kHz ringing of ±50 % on the loading, as a lightly damped load cell shows.
    ringing = np.sin(2 * np.pi * 0.3 * after)
    record.force_N = record.force_N * (1.0 + 0.5 * np.where(after >= 0, ringing, 0.0))
    assert record.force_N.max() > stall  # the raw load-cell peak
    warnings = check_before_shot(model, drive, record, drive, TARGET).warnings
    assert not any("stall force" in w for w in warnings), warnings
    near = rig_record(drive, model, rate_Hz=RATE, pretrigger_s=0.0, breaking_force_N=0.95 * stall)
    warnings = check_before_shot(model, drive, near, drive, TARGET).warnings
    assert any("95 % of the actuator's stall force" in w for w in warnings), warnings


def test_the_forecast_of_the_last_drive_is_the_last_record_on_the_drives_clock(model) -> None:
    """Closed form: for the unchanged drive the forecast is the last test itself.

    The rig's valve responds 0.3 ms later than the model's, so the update reads the
    record on a run-up clock 0.3 ms behind the drive's (event alignment). The forecast
    handed out (plots, run table, the change agreement) is on the drive's clock: there
    it must be the measured velocity, not the measured velocity 0.3 ms late.
    """
    late = 3e-4
    drive = constant_drive(model, TARGET, 0.08, RATE)
    record = rig_record(drive, model.with_updates(delay=model.delay + late), rate_Hz=RATE)
    check = check_before_shot(model, drive, record, drive, TARGET)
    settings = IterationSettings().for_method("model-based")
    shift = prepare_full(model, drive, record, TARGET, settings).runup_shift_s
    assert shift == pytest.approx(late, abs=1.5 * TS)
    measured = np.interp(drive.time_s, record.time_s, record_velocity(record))
    t = drive.time_s
    run_up = (t > 0.005) & (t < 0.03)  # the run-up's rise: 30 m/s² × 0.3 ms = 0.01 m/s
    off = np.abs(check.forecast_velocity_m_s - measured)[run_up]
    late_by_shift = np.abs(np.interp(t - late, t, measured) - measured)[run_up]
    assert np.max(late_by_shift) > 0.05  # the shift is visible in the run-up
    assert np.max(off) < 0.1 * np.max(late_by_shift)
