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
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrt_gui.learning.model_based.problem import ForecastProblem
from hrt_gui.record import FloatArray

#: Gauss–Newton stops when a step after the first lowers the objective by less than this
#: fraction.
GN_TOLERANCE = 0.02


def solve_update(problem: ForecastProblem) -> tuple[FloatArray, dict[str, Any]]:
    """Gauss–Newton with backtracking on the objective of the module docstring.

    Returns
    -------
    (p, info)
        Window parameters (the change before the edge taper) and diagnostics.
    """
    n = problem.rows.size
    p = np.zeros(n)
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
