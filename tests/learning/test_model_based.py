"""The model-based (norm-optimal, Gauss–Newton) iteration and its coupled forecast models."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.learning import IterationSettings, constant_drive
from hrt_gui.learning.alignment.events import specimen_map
from hrt_gui.learning.alignment.grid import align_record
from hrt_gui.learning.model_based.coupled_linear import CoupledModel
from hrt_gui.learning.model_based.coupled_nonlinear import PARAMETER_NAMES, CoupledNonlinear
from hrt_gui.learning.model_based.full_grid import prepare_full
from hrt_gui.learning.model_based.iteration import model_based_iteration
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.model_based.problem import build_problem
from hrt_gui.learning.safety.checks import window_mask
from hrt_gui.model.linear_plant import simulate_linear
from tests.learning.helpers import e_max_test, rig_record

TARGET = 3.0
RATE = 10_000.0


@pytest.fixture(scope="module")
def first_run(model):
    drive = constant_drive(model, TARGET, 0.08, RATE)
    return drive, rig_record(drive, model, rate_Hz=RATE, pretrigger_s=0.0)


def test_coupled_linear_model_reproduces_simulate_linear(model, first_run) -> None:
    """With the measured force prescribed the recursion is Figure 3 term by term."""
    drive, record = first_run
    aligned = align_record(record, drive)
    smap = specimen_map(aligned)
    coupled = CoupledModel.build(model, 1.0 / RATE, TARGET, smap)
    position, _, _ = coupled.run(
        drive.drive_V, np.zeros(drive.n_samples), prescribed_N=aligned.force_N
    )
    reference = simulate_linear(
        model, drive.drive_V, aligned.force_N, 1.0 / RATE, TARGET, initial_drive_V=0.0
    )
    # Y[i+1] = Y[i] + T_s u[i]: the increments are the reference velocity.
    velocity = np.diff(position) * RATE
    assert np.max(np.abs(velocity - reference[:-1])) < 1e-9


def test_coupled_nonlinear_model_reaches_the_steady_velocity_of_eq_7(model) -> None:
    """Constant drive and force: the velocity settles at eq. 7.

    ``A U = Kv X √((Ps − Pr − F/A)/2) − (F/A) c_l``.
    """
    machine = model.machine
    n = 300  # 30 ms from -0.15 m: stays well inside the stroke
    drive = np.full(n, 2.0)
    force = np.full(n, 30e3)
    dummy = specimen_map_stub()
    coupled = CoupledNonlinear.build(model, 1.0 / RATE, dummy, -0.15)
    position, _, _ = coupled.run(drive, np.zeros(n), prescribed_N=force)
    velocity = np.diff(position[-50:]) * RATE
    # The calibration table of make_model is eq. 13's gain, so X = drive / full scale.
    # c_l of the coupled model comes from ζ₂₀ (eq. 15); with the accumulator drop of
    # eq. 31 over the few cm travelled the supply is a little lower than Ps0.
    leak = coupled.parameters[8]
    ps = machine.Ps0 - machine.d_acc * (-0.15 + position[-1])
    x = 2.0 / machine.drive_full_scale
    area = machine.area
    expected = (
        machine.Kv * x * np.sqrt((ps - machine.Pr - 30e3 / area) / 2.0) - 30e3 / area * leak
    ) / area
    assert velocity.mean() == pytest.approx(expected, rel=0.01)
    # ... and without load the identified calibration table (eq. 13) is reproduced.
    position0, _, _ = coupled.run(drive, np.zeros(n), prescribed_N=np.zeros(n))
    v0 = np.diff(position0[-50:]).mean() * RATE
    ps0 = machine.Ps0 - machine.d_acc * (-0.15 + position0[-1])
    supply = np.sqrt((ps0 - machine.Pr) / (machine.Ps0 - machine.Pr))
    assert v0 == pytest.approx(float(model.calibration.velocity(2.0)) * supply, rel=0.01)


@pytest.mark.parametrize("scale", [0.8, 1.2])
def test_pressure_scale_moves_the_stall_force_and_keeps_the_no_load_velocity(model, scale) -> None:
    """Eq. 7 with the pressure drop ``scale·(Ps − Pr)`` and the spool opening of eq. 13
    read from the same calibration (``X`` divided by ``√scale``)."""
    machine = model.machine
    n = 300
    drive = np.full(n, 2.0)
    force = np.full(n, 30e3)
    base = CoupledNonlinear.build(model, 1.0 / RATE, specimen_map_stub(), -0.15)
    coupled = base.with_pressure_scale(scale)
    position, _, _ = coupled.run(drive, np.zeros(n), prescribed_N=force)
    velocity = np.diff(position[-50:]).mean() * RATE
    leak = coupled.parameters[8]
    drop = scale * (machine.Ps0 - machine.Pr)
    ps = machine.Pr + drop - machine.d_acc * (-0.15 + position[-1])
    x = 2.0 / machine.drive_full_scale / np.sqrt(scale)
    area = machine.area
    expected = (
        machine.Kv * x * np.sqrt((ps - machine.Pr - 30e3 / area) / 2.0) - 30e3 / area * leak
    ) / area
    assert velocity == pytest.approx(expected, rel=0.01)
    loaded_base, _, _ = base.run(drive, np.zeros(n), prescribed_N=force)
    slower = np.diff(loaded_base[-50:]).mean() * RATE
    assert (velocity > slower) == (scale > 1.0)
    free, _, _ = coupled.run(drive, np.zeros(n), prescribed_N=np.zeros(n))
    free_base, _, _ = base.run(drive, np.zeros(n), prescribed_N=np.zeros(n))
    v_free = np.diff(free[-50:]).mean() * RATE
    assert v_free == pytest.approx(np.diff(free_base[-50:]).mean() * RATE, rel=0.01)


@pytest.mark.parametrize("scale", [0.5, 2.0])
def test_mass_scale_keeps_omega2_and_zeta20_and_scales_the_inertia(model, scale) -> None:
    """Eq. 15 (ω₂² = 2kA²/M, ζ₂₀ = √(kMc_l²/(2A²)), k = B/V) from the plant's own
    parameters before and after; a force step decelerates the piston as F/M (Newton)
    before the oil pressure answers, so the first samples' velocity drop scales 1/M."""
    names = {name: i for i, name in enumerate(PARAMETER_NAMES)}
    base = CoupledNonlinear.build(model, 1.0 / RATE, specimen_map_stub(), -0.15)
    scaled = base.with_mass_scale(scale)

    def omega2_zeta20(p):
        area = model.machine.area
        volume = model.machine.V10 + model.machine.A1 * 1.0  # the stub's grip position
        k = p[names["B"]] / volume
        mass = p[names["M"]]
        zeta20 = np.sqrt(k * mass * p[names["cl"]] ** 2 / (2 * area**2))
        return np.sqrt(2 * k * area**2 / mass), zeta20

    assert scaled.parameters[names["M"]] == pytest.approx(scale * base.parameters[names["M"]])
    assert omega2_zeta20(scaled.parameters) == pytest.approx(omega2_zeta20(base.parameters))
    n, step = 400, 300
    drive = np.full(n, 2.0)
    force = np.where(np.arange(n) >= step, 30e3, 0.0)
    drops = []
    for plant in (base, scaled):
        position, _, _ = plant.run(drive, np.zeros(n), prescribed_N=force)
        velocity = np.diff(position) * RATE
        drops.append(velocity[step - 1] - velocity[step + 1])
    assert drops[1] / drops[0] == pytest.approx(1.0 / scale, rel=0.1)


def specimen_map_stub():
    from hrt_gui.learning.alignment.events import SpecimenMap

    return SpecimenMap(
        position_m=np.array([1.0, 1.001]),
        force_N=np.array([0.0, 1.0]),
        grip_position_m=1.0,
        break_position_m=1.002,
        unload_stiffness_N_m=1e3,
        post_break_s=0.0,
        threshold_N=1000.0,
    )


def test_jacobian_predicts_the_forecast_change(model, first_run) -> None:
    """The Jacobian is that of the coupled model; with the model error read by time it is
    the forecast's. (Read by elongation, the default, the error's own shift with the
    forecast position is left out of it: measured worse with it, docs/beyond-the-paper.md.)"""
    drive, record = first_run
    settings = IterationSettings()
    inputs = prepare_full(model, drive, record, TARGET, settings)
    options = ModelBasedOptions(plant="linear", error_index="time")
    problem = build_problem(model, drive, inputs, settings, options)
    rng = np.random.default_rng(1)
    p = np.zeros(problem.rows.size)
    delta = 1e-3 * rng.standard_normal(p.size)
    jac = problem.jacobian(p, 0)
    base = problem.forecast(problem.drive_V).velocity_m_s[problem.rows]
    bumped_drive = problem.drive_V.copy()
    bumped_drive[problem.rows] += problem.taper[problem.rows] * delta
    bumped = problem.forecast(bumped_drive).velocity_m_s[problem.rows]
    predicted = jac @ delta
    actual = bumped - base
    assert np.linalg.norm(predicted - actual) <= 0.05 * np.linalg.norm(actual)


@pytest.mark.parametrize("plant", ["linear", "auto"])
def test_one_iteration_removes_most_of_the_error_and_the_drive_is_safe(
    model, first_run, plant
) -> None:
    drive, record = first_run
    settings = IterationSettings()
    result = model_based_iteration(
        model, drive, record, TARGET, settings, options=ModelBasedOptions(plant=plant)
    )
    assert result.method == "model-based"
    assert result.safety.ok, result.safety.summary()
    outside = ~window_mask(drive.time_s, result.window)
    assert np.array_equal(result.drive.drive_V[outside], drive.drive_V[outside])
    assert result.predicted_velocity is not None
    assert np.all(np.isfinite(result.predicted_velocity))
    before = e_max_test(TARGET, record)
    after = e_max_test(TARGET, rig_record(result.drive, model, rate_Hz=RATE, pretrigger_s=0.0))
    # The rig has the model's structure (with c1 = 0.7 and an elastic-brittle specimen),
    # so one Newton-type step must take out most of the error over the test (hit →
    # break, the headline); the forecast's figure over its own test must be of the size
    # of what the rig then does (it is typically optimistic, see the docs).
    assert before > 0.3
    assert after < 0.35 * before, (before, after)
    # The forecast of the step the model rates best (without the longer first step,
    # whose forecast is the model's opinion of a deliberately longer step).
    plain = model_based_iteration(
        model,
        drive,
        record,
        TARGET,
        settings,
        options=ModelBasedOptions(plant=plant, first_step_gain=1.0),
    )
    plain_after = e_max_test(TARGET, rig_record(plain.drive, model, rate_Hz=RATE, pretrigger_s=0.0))
    assert plain_after < 0.35 * before, (before, plain_after)
    forecast = plain.details["forecast_e_max_test_m_s"]
    assert 0.3 * plain_after < forecast < 1.5 * plain_after, (forecast, plain_after)


def test_options_are_validated() -> None:
    with pytest.raises(InputError):
        ModelBasedOptions(change_penalty=-1.0)
    with pytest.raises(InputError):
        ModelBasedOptions(plant="quantum")
    with pytest.raises(InputError):
        ModelBasedOptions(gauss_newton_steps=0)
    assert ModelBasedOptions().to_dict()["plant"] == "auto"


@pytest.fixture(scope="module")
def identified():
    """The model identified from the virtual machine's standard records (never its truth)."""
    from hrt_gui.experiments.identified import identified_model

    return identified_model(seed=0)


def test_on_the_virtual_machine_one_iteration_more_than_halves_e_max(identified) -> None:
    """5 m/s, 50 kN Table 1 case, over the test (hit → break): the paper's best first
    iteration reaches 35.5 % (Table 1, eq. 35)."""
    from hrt_gui.machine import VirtualMachine
    from hrt_gui.machine.procedures import slack_for_hit_time, specimen_test, table1_specimen

    vm = VirtualMachine.default()
    drive = constant_drive(identified, 5.0, 0.075, RATE)
    specimen = table1_specimen(50e3, slack_for_hit_time(vm, drive, 0.042))
    record = specimen_test(vm, drive, specimen, seed=11)
    result = model_based_iteration(identified, drive, record, 5.0, IterationSettings())
    assert result.safety.ok, result.safety.summary()
    after = specimen_test(vm, result.drive, specimen, seed=12)
    before_m_s, after_m_s = e_max_test(5.0, record), e_max_test(5.0, after)
    assert after_m_s < 0.5 * before_m_s, (before_m_s, after_m_s)


def test_robust_selection_keeps_the_candidate_with_the_best_worst_case(model, first_run) -> None:
    drive, record = first_run
    options = ModelBasedOptions(plant="linear", select_regularisation=True)
    result = model_based_iteration(
        model, drive, record, TARGET, IterationSettings(), options=options
    )
    scores = result.details["robust_forecast_e_max_m_s"]
    assert len(scores) == 2 and all(np.isfinite(scores))
    chosen = 0 if result.details["selected_q_penalty"] == options.q_penalty else 1
    assert scores[chosen] == min(scores)
    assert result.safety.ok, result.safety.summary()


@pytest.mark.parametrize(("floor_s", "rang_s"), [(0.0, 5e-4), (2.5e-3, 5e-4), (2.5e-3, 3e-3)])
def test_forecast_counts_at_least_post_break_min_after_the_fracture(
    model, first_run, floor_s, rang_s
) -> None:
    """The full-weight region ends max(ringing of the last test, floor) after the fracture.

    Reference: the definition of ``post_break_min_s`` (eq. 35 counts the ringing above the
    threshold; its duration changes between shots, so a short one is not trusted).
    """
    from dataclasses import replace

    drive, record = first_run
    settings = IterationSettings()
    options = ModelBasedOptions(plant="linear", post_break_min_s=floor_s)
    inputs = prepare_full(model, drive, record, TARGET, settings)
    problem = build_problem(model, drive, inputs, settings, options)
    problem.specimen = replace(problem.specimen, post_break_s=rang_s)
    forecast = problem.forecast(problem.drive_V)
    t = inputs.aligned.time_s
    assert forecast.counted is not None
    counted = t[forecast.counted]
    assert forecast.break_time_s is not None
    expected = forecast.break_time_s + max(rang_s, floor_s) + options.timing_margin_s
    assert counted.max() < t[problem.rows].max(), "the window must not cut the region"
    assert counted.max() == pytest.approx(expected, abs=1.5 / RATE)


@pytest.mark.parametrize(
    ("test_weight", "post_break_weight"), [(1.0, 1.0), (5.0, 1.0), (25.0, 0.05)]
)
def test_forecast_weights_the_test_the_run_up_and_the_ringing_after_the_break(
    model, first_run, test_weight, post_break_weight
) -> None:
    """Reference: the definitions of ``test_weight`` and ``post_break_weight`` (the
    headline e_max's samples, hit to break, weigh ``test_weight``; the run-up before the
    impact 1; the rest of what eq. 35 counts, after the break, ``post_break_weight``),
    without the short test's raised weight (``short_test_s = 0``)."""
    drive, record = first_run
    settings = IterationSettings()
    options = ModelBasedOptions(
        plant="linear",
        test_weight=test_weight,
        post_break_weight=post_break_weight,
        short_test_s=0.0,
    )
    inputs = prepare_full(model, drive, record, TARGET, settings)
    problem = build_problem(model, drive, inputs, settings, options)
    forecast = problem.forecast(problem.drive_V)
    t = inputs.aligned.time_s
    assert forecast.impact_time_s is not None and forecast.break_time_s is not None
    assert forecast.counted is not None
    test = (t >= forecast.impact_time_s) & (t <= forecast.break_time_s)
    assert np.count_nonzero(test) > 5
    assert np.all(forecast.weights[test] == test_weight)
    before = forecast.counted & (t < forecast.impact_time_s)
    after = forecast.counted & (t > forecast.break_time_s)
    assert np.any(before) and np.any(after), "the run-up and the ringing are counted too"
    assert np.all(forecast.weights[before] == 1.0)
    assert np.all(forecast.weights[after] == post_break_weight)
    assert np.array_equal(forecast.counted, forecast.counted & (forecast.weights > 0))


def test_a_short_test_at_light_load_weighs_more_in_proportion_to_its_shortness(
    model, first_run
) -> None:
    """Reference: the definition of ``short_test_s`` (the test's samples, and the counted
    samples after its break with them, weigh ``short_test_s`` over the test's duration
    times more, between 1 and ``SHORT_TEST_BOOST_MAX``, when the last test's peak is at
    most ``short_test_load_ratio`` of the stall force)."""
    from hrt_gui.learning.model_based.options import SHORT_TEST_BOOST_MAX

    drive, record = first_run
    settings = IterationSettings()
    inputs = prepare_full(model, drive, record, TARGET, settings)
    t = inputs.aligned.time_s

    def weights(**changes):
        options = ModelBasedOptions(plant="linear", **changes)
        problem = build_problem(model, drive, inputs, settings, options)
        forecast = problem.forecast(problem.drive_V)
        first, last = forecast.test_span
        after = forecast.counted & (t > t[last])
        assert np.any(after)
        return problem, forecast.weights[first : last + 1], forecast.weights[after]

    problem, test, after = weights(short_test_s=0.0)
    duration_s = test.size / problem.sample_rate_Hz
    load = problem.details["load_ratio"]
    assert 0.0 < load < 1.0
    assert np.all(test == 25.0) and np.all(after == 0.05)
    light = load + 0.01
    _, test, after = weights(short_test_s=2.0 * duration_s, short_test_load_ratio=light)
    assert np.allclose(test, 2.0 * 25.0) and np.allclose(after, 2.0 * 0.05)
    _, test, after = weights(short_test_s=0.5 * duration_s, short_test_load_ratio=light)
    assert np.all(test == 25.0), "a test longer than short_test_s keeps test_weight"
    assert np.all(after == 0.05)
    _, test, after = weights(short_test_s=100.0 * duration_s, short_test_load_ratio=1.0)
    assert np.allclose(test, SHORT_TEST_BOOST_MAX * 25.0)
    assert np.allclose(after, SHORT_TEST_BOOST_MAX * 0.05)
    heavy = load - 0.01
    _, test, after = weights(short_test_s=2.0 * duration_s, short_test_load_ratio=heavy)
    assert np.all(test == 25.0), "above short_test_load_ratio the weight stays"
    assert np.all(after == 0.05)


def test_default_weights_favour_the_test_over_the_motion_after_the_break() -> None:
    """The defaults measured in ``ModelBasedOptions`` (docs/beyond-the-paper.md)."""
    options = ModelBasedOptions()
    assert options.test_weight == 25.0
    assert options.post_break_weight == 0.05
    assert options.short_test_s == pytest.approx(8e-3)
    assert options.short_test_load_ratio == pytest.approx(0.6)
    assert options.post_break_weight <= options.outside_weight


def test_forecast_eq35_figure_counts_the_ringing_whatever_its_weight(model, first_run) -> None:
    """``forecast_e_max_m_s`` is eq. 35 as written on the forecast: the samples after the
    break count in it although they weigh ``post_break_weight`` < 1 in the update."""
    from hrt_gui.learning.model_based.problem import forecast_metrics

    drive, record = first_run
    settings = IterationSettings()
    inputs = prepare_full(model, drive, record, TARGET, settings)
    options = ModelBasedOptions(plant="linear", post_break_weight=0.05)
    problem = build_problem(model, drive, inputs, settings, options)
    forecast = problem.forecast(problem.drive_V)
    assert forecast.counted is not None and forecast.test_span is not None
    light = forecast.counted & (forecast.weights < 1.0)
    assert np.any(light), "the ringing after the break weighs less than 1"
    error = np.abs(forecast.velocity_m_s - inputs.target_m_s)
    figures = forecast_metrics(forecast, inputs.target_m_s)
    assert figures["forecast_e_max_m_s"] == pytest.approx(float(error[forecast.counted].max()))
    first, last = forecast.test_span
    assert figures["forecast_e_max_test_m_s"] == pytest.approx(float(error[first : last + 1].max()))


def test_penalty_scale_of_the_settings_multiplies_lambda_q(model, first_run) -> None:
    """The ratio test's factor reaches the update's λ_Q, and the forecast of the test."""
    drive, record = first_run
    plain = model_based_iteration(model, drive, record, TARGET, IterationSettings())
    scaled = model_based_iteration(
        model, drive, record, TARGET, IterationSettings(q_penalty_scale=16.0)
    )
    q = ModelBasedOptions().q_penalty
    assert plain.details["options"]["q_penalty"] == pytest.approx(q)
    assert scaled.details["options"]["q_penalty"] == pytest.approx(16.0 * q)
    assert scaled.details["q_penalty_scale"] == 16.0
    # A heavier penalty on the change above the filter changes the drive.
    assert not np.allclose(plain.drive.drive_V, scaled.drive.drive_V)
    # The test (hit → break) lies inside the samples eq. 35's forecast counts.
    for result in (plain, scaled):
        test = result.details["forecast_e_max_test_m_s"]
        assert np.isfinite(test)
        assert test <= result.details["forecast_e_max_m_s"] + 1e-12


def test_the_test_weighs_when_the_rest_of_the_window_weighs_nothing(model, first_run) -> None:
    """``outside_weight = 0`` and ``before_weight = 0`` leave the test (and the rest of
    what eq. 35 counts) weighted as defined; the objective stays a number."""
    drive, record = first_run
    settings = IterationSettings()
    inputs = prepare_full(model, drive, record, TARGET, settings)
    default = build_problem(model, drive, inputs, settings, ModelBasedOptions(plant="linear"))
    options = ModelBasedOptions(
        plant="linear", outside_weight=0.0, before_weight=0.0, short_test_s=0.0
    )
    problem = build_problem(model, drive, inputs, settings, options)
    forecast = problem.forecast(problem.drive_V)
    reference = default.forecast(default.drive_V)
    assert forecast.counted is not None and np.any(forecast.counted)
    assert np.array_equal(forecast.counted, reference.counted)
    first, last = forecast.test_span
    assert np.all(forecast.weights[first : last + 1] == options.test_weight)
    outside = ~forecast.counted
    assert np.all(forecast.weights[outside] == 0.0)
    cost, _ = problem.cost(np.zeros(problem.rows.size))
    assert np.isfinite(cost) and cost > 0


def test_the_first_step_from_a_constant_drive_is_lengthened_at_light_load(model, first_run) -> None:
    """``first_step_gain`` scales the solver's change learnt from a drive constant over the
    window, when the specimen's peak force is at most ``nonlinear_load_ratio`` of the
    stall force; a shaped drive, or a heavier load, gets the plain ``learning_gain``."""
    drive, record = first_run
    settings = IterationSettings()
    plain = model_based_iteration(
        model, drive, record, TARGET, settings, options=ModelBasedOptions(first_step_gain=1.0)
    )
    first = model_based_iteration(model, drive, record, TARGET, settings)
    assert first.details["load_ratio"] <= ModelBasedOptions().nonlinear_load_ratio
    assert first.details["step_gain"] == pytest.approx(ModelBasedOptions().first_step_gain)
    assert plain.details["step_gain"] == 1.0
    assert not plain.safety.projected and not first.safety.projected
    moved = np.abs(plain.correction) > 1e-6
    assert moved.sum() > 10
    ratio = first.correction[moved] / plain.correction[moved]
    assert np.allclose(ratio, ModelBasedOptions().first_step_gain, rtol=1e-9)
    # Learnt from the shaped drive of that step: the plain gain.
    second_record = rig_record(first.drive, model, rate_Hz=RATE, pretrigger_s=0.0)
    second = model_based_iteration(model, first.drive, second_record, TARGET, settings)
    assert second.details["step_gain"] == 1.0
    # A load above the threshold: the plain gain, even from the constant drive.
    heavy = model_based_iteration(
        model, drive, record, TARGET, settings, options=ModelBasedOptions(nonlinear_load_ratio=0.0)
    )
    assert heavy.details["step_gain"] == 1.0
