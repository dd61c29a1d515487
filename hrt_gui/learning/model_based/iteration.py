"""One model-based iteration: the method of :mod:`hrt_gui.learning.model_based` end to end.

Takes the last test prepared on the drive's whole grid (:mod:`.full_grid`), sets up the forecast
problem (:mod:`.problem`), solves it (:mod:`.solver`, or the robust choice of
regularisation, :mod:`.robust`) and finishes the drive with the shared window, taper and
safety check. The drive limits are constraints of the update: every drive the solver
judges is first projected onto the safe set (:mod:`hrt_gui.learning.safety.projection`, with the
window the safety check uses), so the drive it settles on is the drive that is written.
It has the signature and result of :func:`hrt_gui.learning.paper.linear.linear_iteration`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from hrt_gui.learning.model_based.full_grid import finish, on_drive_clock, prepare_full
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.model_based.problem import build_problem, forecast_metrics, step_gain
from hrt_gui.learning.model_based.robust import select_update
from hrt_gui.learning.model_based.solver import solve_update
from hrt_gui.learning.paper.linear import drive_projection
from hrt_gui.learning.safety.checks import DriveLimits
from hrt_gui.learning.settings import IterationResult, IterationSettings, default_limits
from hrt_gui.learning.trial import Trial
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record

METHOD_NAME = "model-based"


def model_based_iteration(
    model: PlantModel,
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
    *,
    limits: DriveLimits | None = None,
    clip: bool = False,
    target_time_s: FloatArray | None = None,
    options: ModelBasedOptions | None = None,
    trial: Trial | None = None,
) -> IterationResult:
    """One model-based iteration (see the module docstring).

    Parameters are those of :func:`hrt_gui.learning.paper.linear.linear_iteration` (``settings``
    gives the window, taper, threshold, velocity filter and clock alignment; its
    ``method`` and ``p`` are not used; its ``q_penalty_scale`` multiplies the options'
    λ_Q); ``options`` tunes the update. ``trial`` is the
    record already prepared on the whole grid (:func:`~.full_grid.prepare_full` with
    these options' event alignment), prepared here if None.

    Returns
    -------
    IterationResult
        ``method`` is ``"model-based"``; ``predicted_velocity`` is the forecast of the
        next test; ``details`` holds the forecast e_max/e_mean, the run-up shift and the
        options.
    """
    options = options or ModelBasedOptions()
    if settings.q_penalty_scale != 1.0:
        # The trust region's ratio test (agreement.py) sets how far the model is trusted.
        options = dataclasses.replace(
            options, q_penalty=options.q_penalty * settings.q_penalty_scale
        )
    if settings.forecast_plant != "auto" and options.plant == "auto":
        # The series found this plant the better forecaster (plant_choice.py).
        options = dataclasses.replace(options, plant=settings.forecast_plant)
    settings = settings.for_method("model-based")
    inputs = trial or prepare_full(
        model,
        drive,
        record,
        target_velocity_m_s,
        settings,
        target_time_s,
        event_alignment=options.event_alignment,
    )
    problem = build_problem(model, drive, inputs, settings, options)
    limits = limits or default_limits(model.machine.drive_full_scale)
    problem.project = drive_projection(drive, inputs.window, limits)
    if options.select_regularisation:
        p, info, options = select_update(model, problem)
    else:
        p, info = solve_update(problem)
    forecast = info.pop("forecast")
    gain = step_gain(problem, options)
    if gain != 1.0:
        p = gain * p
        forecast = problem.forecast(problem.drive_for(p))
    change = np.zeros(problem.drive_V.size)
    change[problem.rows] = p
    details: dict[str, Any] = {
        **{k: v for k, v in problem.details.items() if not k.startswith("_")},
        **info,
        **forecast_metrics(forecast, inputs.target_m_s),
        "forecast_impact_s": forecast.impact_time_s,
        "forecast_break_s": forecast.break_time_s,
        "c1": options.c1 if options.c1 is not None else model.c1_at(inputs.operating_velocity_m_s),
        "options": options.to_dict(),
        "step_gain": gain,
        "q_penalty_scale": settings.q_penalty_scale,
        "forecast_plant": settings.forecast_plant,
    }
    result = finish(drive, change, inputs, settings, METHOD_NAME, limits, clip, details)
    result.predicted_velocity = on_drive_clock(inputs, forecast.velocity_m_s)
    return result
