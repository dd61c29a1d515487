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
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrt_gui.learning.model_based.problem import ForecastProblem
from hrt_gui.record import FloatArray

#: Gauss–Newton stops when a step lowers the objective by less than this fraction.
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
        if not accepted or trial_cost > (1.0 - GN_TOLERANCE) * previous_cost:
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
