"""The Gauss–Newton solver of the model-based update (item 3 of :mod:`.problem`).

It minimises the objective of :class:`~hrt_gui.learning.model_based.problem.ForecastProblem`
(the norm-optimal update of Amann, Owens & Rogers 1996 on the lifted system of the
profiling window) by Gauss–Newton steps with a backtracking line search.

The data weights follow the forecast impact and fracture (:meth:`ForecastProblem.cost`),
so the objective jumps where a step moves either by a sample. When not one step of the
first line search lowers it, the update would be zero and the shot would replay the last
drive; the line search is then repeated with the weights of the linearisation point held
(a Gauss–Newton step on the problem the step was computed for). Measured on the
development machines (``hrt bench machines``, table1, figure2, compact25, heavy45,
longhose, 4 cases each), e_max hit → break after iterations 1/2/3 in % of the initial
run: longhose "45%-long" 100/18/18 → 26/21/21 (the first shot no longer wasted); over the
20 cases mean 43.0/30.5/26.7 → 39.3/30.7/26.8, median 27.5/21.1/17.7 → 26.7/21.1/19.2,
worst 104/77/76 unchanged; with the shots' sensor-noise seed 1 instead of 0, mean
43.6/39.3/30.2 → 43.6/38.8/29.7, median and worst unchanged.

The stopping tolerance (a step lowering the objective by less than 2 %) judges the steps
after the first. The first step is often accepted short or with the weights held; before,
it ended the solve. With the models of ``hrt bench machines --seed 1``, figure2
"45%-long" took one step of 0.6 % and its first shot read 102–103 % of the initial run;
now the first update reads 22 %. Over the 20 development cases (the bench's cases with
the identified models of seed 0, after the longer first step of
:class:`~hrt_gui.learning.model_based.options.ModelBasedOptions`), mean / median / worst
after iterations 1/2/3: shot seed 0 25.1/20.2/18.0, 21.1/14.7/12.1, 74/74/74 →
25.1/19.6/17.9, 21.1/14.0/12.1, 74/74/74; seed 1 24.7/18.9/16.8, 20.0/13.3/13.3, 70/66/66
→ 24.7/18.9/16.5, 20.0/13.3/13.3, 70/66/66. With the first two steps exempt:
25.1/19.5/18.2, 21.1/14.0/12.5 (seed 0).

When neither line search lowers the objective, the least squares sit at the last drive:
the shot would repeat the last test. Their optimum is not the headline's: the objective
is a weighted mean over the window, e_max over the test a maximum over a few samples
(6–10 for a short test). The update is then solved once more with the test's samples
weighted towards their largest forecast error (Lawson's iteration, renewed at every step;
``stall_minimax`` of :class:`~hrt_gui.learning.model_based.options.ModelBasedOptions`),
and taken when its forecast e_max over the test is ``STALL_MINIMAX_GAIN`` lower than the
last drive's. It is not tried when the model does not reproduce the last test
(``REPLAY_MISMATCH``): its forecast of the test is then no guide. For a short test
(``short_test_s``) the re-solve's forecast splits the break between samples
(:attr:`~hrt_gui.learning.alignment.events.SpecimenMap.break_split`): there the break
moves by a sample at the first trial step, and the forecast jumps. In the family bench
(8 machines × 4 cases × 3 iterations, seeds 0 and 1) the least squares took no step in
a few updates each; the measured effect is in the option's docstring.

Where the plants limit the spool's rate (the identified
:attr:`~hrt_gui.model.plant_model.PlantModel.spool_rate_per_s`), the forecast stops
answering the drive wherever a step asks the spool for more, and Gauss–Newton from the
last drive can stay in a poor region. The update is then also solved from the optimum of
the same plants without the limit, and the lower objective is kept. Measured on the
development machines (docs/beyond-the-paper.md §6, "The valve's spool rate limit"):
figure2 "90%-short" with the models of seed 1, 98/95/80 % of the initial run with the
limit alone, 8.5/10.2/12.8 % with the second start; over the 20 cases the worst after
iterations 2/3 69/69 → 42/41 % (seed 0) and 95/80 → 71/30 % (seed 1).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from hrt_gui.learning.model_based.problem import (
    Forecast,
    ForecastProblem,
    forecast_metrics,
    replay_mismatch,
)
from hrt_gui.record import FloatArray

#: Gauss–Newton stops when a step after the first lowers the objective by less than this
#: fraction.
GN_TOLERANCE = 0.02
#: The update solved with the test's largest errors emphasised (``stall_minimax``) is taken
#: when its forecast e_max over the test is lower than the last drive's by this fraction.
#: 0.03 and 0.2 gave the same figures on the development machines (shot seeds 0 and 1).
STALL_MINIMAX_GAIN = 0.1


def solve_update(problem: ForecastProblem) -> tuple[FloatArray, dict[str, Any]]:
    """Gauss–Newton with backtracking on the objective of the module docstring.

    When not one step lowers the least-squares objective, the update would replay the
    last drive; it is then solved once more with the test's samples weighted towards
    their largest forecast error (``stall_minimax``, see the module docstring).

    Returns
    -------
    (p, info)
        Window parameters (the change before the edge taper) and diagnostics.
    """
    p, info = _gauss_newton(problem)
    p, info = _with_start_from_unlimited_spool(problem, p, info)
    if info["gauss_newton_steps_taken"] > 0 or problem.options.stall_minimax <= 0:
        return p, info
    exponent = problem.options.stall_minimax
    target = problem.inputs.target_m_s
    replay, _, mismatch = replay_mismatch(problem, info["forecast"])
    if not math.isfinite(replay) or mismatch:
        info["stall_minimax"] = "not tried"
        info["stall_note"] = (
            "the least squares took no step; not solved again towards the test's largest"
            " error, since the model does not reproduce the last test"
        )
        return p, info
    plants = problem.coupled
    span = info["forecast"].test_span
    short = span is not None and span[1] - span[0] + 1 < (
        problem.options.short_test_s * problem.sample_rate_Hz
    )
    split_used = short and len(plants) == 1
    if split_used:
        # A short test's break moves by whole samples and the forecast jumps with it: no
        # step survives the line search. With the break split between samples the
        # forecast is continuous (measured to break the first steps of long tests, so
        # only here; not with the specimen scenarios of the robust update).
        split = replace(problem.specimen, break_split=1.0)
        problem.coupled = [plant.with_specimen(split) for plant in plants]
    try:
        p_test, info_test = _gauss_newton(problem, test_emphasis=exponent)
    finally:
        problem.coupled = plants
        problem.emphasis = None
    forecast = info_test["forecast"]  # at p_test, by the plants the re-solve used
    improved = forecast_metrics(forecast, target)["forecast_e_max_test_m_s"]
    if not improved < (1.0 - STALL_MINIMAX_GAIN) * replay:
        info["stall_minimax"] = "no gain"
        info["stall_note"] = (
            "the least squares took no step, and solved again towards the test's largest"
            f" error it forecasts e_max over the test {improved:.4g} m/s against"
            f" {replay:.4g} m/s for the last drive: the drive is the last one"
        )
        return p, info
    info_test.update(
        forecast=forecast,
        objective_start=info["objective_start"],
        objective_end=problem.cost(p_test)[0],
        stall_minimax="used",
        break_split=split_used,
        stall_note=(
            "the least squares took no step; solved again towards the test's largest error,"
            f" it forecasts e_max over the test {improved:.4g} m/s against {replay:.4g} m/s"
            " for the last drive"
        ),
    )
    return p_test, info_test


def _with_start_from_unlimited_spool(
    problem: ForecastProblem, p: FloatArray, info: dict[str, Any]
) -> tuple[FloatArray, dict[str, Any]]:
    """Where the plants limit the spool rate, also solve from the unlimited plants' optimum.

    The limit clips the spool's rate: where a step asks for more, the forecast stops
    answering the drive, and Gauss–Newton from the last drive can stall in a poor region
    (a first update that forecasts the initial run's error again). The problem without
    the limit is smooth; its optimum is a second start for Gauss–Newton on the limited
    plants, and the lower objective of the two solutions is kept.
    """
    plants = problem.coupled
    if all(math.isinf(plant.spool_rate_V_s) for plant in plants):
        return p, info
    unlimited = [plant.with_parameters(c1=plant.c1, spool_rate_V_s=math.inf) for plant in plants]
    problem.coupled = unlimited
    try:
        start, _ = _gauss_newton(problem)
    finally:
        problem.coupled = plants
        problem.emphasis = None
    p_other, info_other = _gauss_newton(problem, start=start)
    info["spool_limit_second_start"] = "not better"
    if info_other["objective_end"] < info["objective_end"]:
        steps = info_other["gauss_newton_steps_taken"]
        info_other["objective_start"] = info["objective_start"]
        # Counted as a step taken: the drive differs from the last one even if no step
        # of the limited problem's own iteration lowered the objective further.
        info_other["gauss_newton_steps_taken"] = max(steps, 1)
        info_other["spool_limit_second_start"] = "used"
        return p_other, info_other
    return p, info


def emphasis_on_test(problem: ForecastProblem, forecast: Forecast, exponent: float) -> FloatArray:
    """Lawson-type emphasis on the forecast test's samples, 1 on the rest of the window."""
    rows = problem.rows
    emphasis = np.ones(rows.size)
    if forecast.test_span is None:
        return emphasis
    first, last = forecast.test_span
    inside = (rows >= first) & (rows <= last)
    err = np.abs(problem.inputs.target_m_s[rows] - forecast.velocity_m_s[rows])[inside]
    top = float(err.max()) if err.size else 0.0
    if top > 0:
        emphasis[inside] = (0.25 + err / top) ** exponent
    return emphasis


def _gauss_newton(
    problem: ForecastProblem,
    test_emphasis: float | None = None,
    start: FloatArray | None = None,
) -> tuple[FloatArray, dict[str, Any]]:
    """The Gauss–Newton iteration from the last drive (``p = 0``) or from ``start``.

    ``test_emphasis``: the exponent of :func:`emphasis_on_test`, renewed at every step from
    the forecast there; ``None`` for the plain least squares (or ``options.minimax``).
    """
    n = problem.rows.size
    p = np.zeros(n) if start is None else np.array(start, dtype=np.float64)
    problem.emphasis = None
    if test_emphasis is not None:
        problem.emphasis = emphasis_on_test(problem, problem.cost(p)[1][0], test_emphasis)
    cost, forecasts = problem.cost(p)
    start_cost = cost
    matrix, vector = problem._penalty_matrix()
    target = problem.inputs.target_m_s[problem.rows]
    steps_taken = 0
    held_weights = False
    for _ in range(int(problem.options.gauss_newton_steps)):
        if problem.options.minimax > 0:
            # Lawson-type reweighting towards the largest errors: e_max (eq. 35a) is a
            # max norm, the least-squares objective a mean; weighting each test sample
            # by its share of the largest forecast error moves the optimum towards the
            # minimax one.
            err = np.abs(target - forecasts[0].velocity_m_s[problem.rows])
            top = float(err.max()) if err.size else 0.0
            if top > 0:
                problem.emphasis = (0.25 + err / top) ** problem.options.minimax
            cost, forecasts = problem.cost(p)
        elif test_emphasis is not None and steps_taken > 0:
            problem.emphasis = emphasis_on_test(problem, forecasts[0], test_emphasis)
            cost, forecasts = problem.cost(p)
        normal = matrix.copy()
        rhs = -(matrix @ p + vector)
        for s, (weight, fc) in enumerate(zip(problem.scenario_weights, forecasts, strict=True)):
            q = problem.row_weights(fc)
            norm = weight / max(float(q.sum()), 1e-12)
            jac = problem.jacobian(p, s)
            e = target - fc.velocity_m_s[problem.rows]
            normal += norm * (jac.T * q) @ jac
            rhs += norm * jac.T @ (q * e)
        previous_cost = cost
        normal += 1e-12 * np.trace(normal) / n * np.eye(n)
        delta = np.linalg.solve(normal, rhs)
        accepted = False
        fallbacks: list[list[FloatArray] | None] = [None]
        if steps_taken == 0:
            # The weights follow the forecast impact and fracture and jump when a step
            # moves either; when no step lowers the objective at all, the update would
            # replay the last drive and waste a specimen, so the step is judged once more
            # with the weights of the linearisation point held.
            fallbacks.append([problem.row_weights(fc) for fc in forecasts])
        for fixed in fallbacks:
            for alpha in (1.0, 0.5, 0.25, 0.125):
                trial = p + alpha * delta
                trial_cost, trial_forecasts = problem.cost(trial, fixed)
                if trial_cost < cost:
                    p, cost, forecasts = trial, trial_cost, trial_forecasts
                    if fixed is not None:
                        cost, forecasts = problem.cost(p)
                        held_weights = True
                    accepted = True
                    steps_taken += 1
                    break
            if accepted:
                break
        # The tolerance judges the steps after the first: the first is often accepted
        # only short or with the weights held, and the next Jacobian, taken where it
        # landed, may still go far.
        small = trial_cost > (1.0 - GN_TOLERANCE) * previous_cost
        if not accepted or (small and steps_taken > 1):
            break
    nominal = forecasts[0]
    info = {
        "objective_start": start_cost,
        "objective_end": cost,
        "gauss_newton_steps_taken": steps_taken,
        "first_step_held_weights": held_weights,
        "forecast": nominal,
    }
    return p, info
