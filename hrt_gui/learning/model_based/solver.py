"""The Gauss–Newton solver of the model-based update (item 3 of :mod:`.problem`).

It minimises the objective of :class:`~hrt_gui.learning.model_based.problem.ForecastProblem`
(the norm-optimal update of Amann, Owens & Rogers 1996 on the lifted system of the
profiling window) by Gauss–Newton steps with a backtracking line search.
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
        for alpha in (1.0, 0.5, 0.25, 0.125):
            trial = p + alpha * delta
            trial_cost, trial_forecasts = problem.cost(trial)
            if trial_cost < cost:
                p, cost, forecasts = trial, trial_cost, trial_forecasts
                accepted = True
                steps_taken += 1
                break
        if not accepted or trial_cost > (1.0 - GN_TOLERANCE) * previous_cost:
            break
    nominal = forecasts[0]
    info = {
        "objective_start": start_cost,
        "objective_end": cost,
        "gauss_newton_steps_taken": steps_taken,
        "forecast": nominal,
    }
    return p, info
