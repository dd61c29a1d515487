"""Choose how hard the model-based update may push, by its worst forecast over plausible plants.

Less regularisation lets the update compensate faster dynamics (the oil-column ringing
after the fracture, at ω₂), which is what the 50 kN cases need; but where the model is
wrong about the valve's large-signal behaviour (the 100 kN cases ask for spool rates the
valve may not reach) the same freedom makes the next run worse. The forecast of the
update's own optimum cannot tell — it is optimistic by construction — so each candidate
update is forecast again with *perturbed* plants:

* the valve limited to the spool rate the model itself drove it at in the last test,
  plus 20 %: the valve is only known to reach rates it has been seen to reach;
* the dead time one sample longer and one sample shorter (the identified δ is known to
  about a sample).

Each perturbed forecast carries its own model-error correction from the measured test
(what that plant gets wrong about the last test is taken from the measurement). The
candidate with the smallest worst-case forecast e_max is used.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.model_based.plant import CoupledPlant
from hrt_gui.learning.model_based.problem import ForecastProblem, forecast_metrics
from hrt_gui.learning.model_based.solver import solve_update
from hrt_gui.model.linear_plant import valve_output
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray

#: Margin on the spool rate seen in the last test.
SEEN_RATE_MARGIN = 1.2


def seen_spool_rate_V_s(model: PlantModel, problem: ForecastProblem) -> float:
    """Largest spool rate (drive volts per second) the model's valve made in the window."""
    dt = 1.0 / problem.sample_rate_Hz
    spool = valve_output(model, problem.drive_V, dt, initial_drive_V=0.0)
    rows = problem.rows
    td = problem.coupled[0].td
    part = spool[min(rows[0] + td, spool.size - 2) : min(rows[-1] + td + 1, spool.size)]
    if part.size < 2:
        return math.inf
    return float(np.max(np.abs(np.diff(part))) / dt)


def plant_variants(model: PlantModel, problem: ForecastProblem) -> list[CoupledPlant]:
    """The perturbed forecast plants of the module docstring."""
    nominal = problem.coupled[0]
    dt = 1.0 / problem.sample_rate_Hz
    variants = [nominal.with_delay_shift(1, dt), nominal.with_delay_shift(-1, dt)]
    seen = SEEN_RATE_MARGIN * seen_spool_rate_V_s(model, problem)
    if math.isfinite(seen):
        current = problem.details.get("adapted_spool_rate_per_s", math.inf)
        current_V_s = current * model.machine.drive_full_scale
        variants.append(
            nominal.with_parameters(c1=nominal.c1, spool_rate_V_s=min(seen, current_V_s))
        )
    return variants


def variant_problem(problem: ForecastProblem, coupled: CoupledPlant) -> ForecastProblem:
    """The forecast problem with another plant and that plant's model-error correction."""
    aligned = problem.inputs.aligned
    force = np.where(aligned.covered, aligned.force_N, 0.0)
    n = problem.drive_V.size
    open_y, _, _ = coupled.run(problem.drive_V, np.zeros(n), prescribed_N=force)
    y_base = np.asarray(aligned.position_m, dtype=np.float64) - open_y
    reference, _, _ = coupled.run(problem.drive_V, y_base, stop=problem.segment.stop)
    return dataclasses.replace(
        problem,
        coupled=[coupled],
        scenario_weights=[1.0],
        y_base=y_base,
        reference_position_m=reference,
        details={k: v for k, v in problem.details.items() if not k.startswith("_")},
    )


def worst_forecast(
    problems: list[ForecastProblem], drive_V: FloatArray, target: FloatArray
) -> float:
    """Largest forecast e_max over the problems (nominal and variants)."""
    worst = 0.0
    for p in problems:
        value = forecast_metrics(p.forecast(drive_V), target)["forecast_e_max_m_s"]
        if math.isfinite(value):
            worst = max(worst, value)
    return worst


def candidate_options(options: ModelBasedOptions) -> list[ModelBasedOptions]:
    """The regularisations tried: as given, and much lighter (no robustness filter)."""
    light = dataclasses.replace(options, q_penalty=0.0, change_penalty=0.1 * options.change_penalty)
    return [options, light]


def select_update(
    model: PlantModel, problem: ForecastProblem
) -> tuple[FloatArray, dict[str, Any], ModelBasedOptions]:
    """Solve for each candidate regularisation and keep the robustly best.

    Returns
    -------
    (p, info, options)
        As :func:`~hrt_gui.learning.model_based.solver.solve_update`, plus the options used;
        ``info["robust_forecast_e_max_m_s"]`` lists the worst-case forecast per candidate.
    """
    variants = [problem] + [variant_problem(problem, v) for v in plant_variants(model, problem)]
    target = problem.inputs.target_m_s
    best: tuple[float, FloatArray, dict[str, Any], ModelBasedOptions] | None = None
    scores = []
    for options in candidate_options(problem.options):
        # Each candidate solves its own copy: the penalty cache and the minimax emphasis
        # belong to the options they were computed with.
        candidate = dataclasses.replace(
            problem,
            options=options,
            details={k: v for k, v in problem.details.items() if k != "_penalty"},
            emphasis=None,
        )
        p, info = solve_update(candidate)
        drive = problem.drive_for(p)
        score = worst_forecast(variants, drive, target)
        scores.append(score)
        if best is None or score < best[0]:
            best = (score, p, info, options)
    assert best is not None
    score, p, info, options = best
    info["robust_forecast_e_max_m_s"] = scores
    info["selected_q_penalty"] = options.q_penalty
    info["selected_change_penalty"] = options.change_penalty
    return p, info, options
