"""Warm start: the first drive for a new specimen from the last converged drive.

A converged drive holds what the learning found out about the machine and the test:
where the impact comes, how fast the valve must open, when it must close again before the
fracture. For a new specimen *of similar strength* (same material and shape, a different
breaking force — a thicker strip, the next batch) most of that still holds, so the first
run of the new specimen does not have to start from the constant drive and spend a
specimen on an error of 50–150 % (Table 1's initial runs).

Two ways, both returning an :class:`~hrt_gui.learning.settings.IterationResult` whose
drive passed :func:`~hrt_gui.learning.safety.checks.check_drive`:

* ``mode="model"`` (default): the model-based forecast
  (:mod:`hrt_gui.learning.model_based`) of the converged test with the measured specimen
  map scaled by ``expected_force / reference_force``
  (:meth:`~hrt_gui.learning.alignment.events.SpecimenMap.scaled`), and one norm-optimal
  update against that forecast. What the model got wrong about the converged test is
  kept (model-error correction); only the stronger or weaker specimen is new.
* ``mode="scale"``: inside the profiling window the converged drive's deviation from the
  steady drive is multiplied by the force ratio — the change the linear method of
  Section 4.2 would make if the velocity error scaled with the force.
"""

from __future__ import annotations

import math

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.learning.drive_record_check import ensure_drive_record
from hrt_gui.learning.model_based.full_grid import finish, on_drive_clock, prepare_full
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.model_based.problem import build_problem, forecast_metrics
from hrt_gui.learning.model_based.solver import solve_update
from hrt_gui.learning.safety.checks import DriveLimits
from hrt_gui.learning.settings import IterationResult, IterationSettings, default_limits
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record
from hrt_gui.signals.metrics import specimen_peak_force

MODES = ("model", "scale")


def reference_force(record: Record, threshold_N: float = 1000.0) -> float:
    """Peak specimen force of a test, N (the breaking force of a specimen that broke).

    The load-cell ringing after the impact is taken out
    (:func:`~hrt_gui.signals.metrics.specimen_peak_force`).
    """
    force = np.asarray(record.force_N, dtype=np.float64)
    peak = float(np.max(force))
    if peak <= threshold_N:
        raise InputError(
            f"the converged record has no test (peak force {peak:.4g} N)", record.source
        )
    peak = specimen_peak_force(force, record.sample_rate_Hz)
    return peak


def warm_start(
    model: PlantModel,
    converged_drive: DriveSignal,
    converged_record: Record,
    target_velocity_m_s: FloatArray | float,
    expected_force_N: float,
    settings: IterationSettings | None = None,
    *,
    reference_force_N: float | None = None,
    mode: str = "model",
    options: ModelBasedOptions | None = None,
    limits: DriveLimits | None = None,
    clip: bool = False,
    target_time_s: FloatArray | None = None,
) -> IterationResult:
    """First drive for a specimen of breaking force ``expected_force_N``.

    Parameters
    ----------
    converged_drive, converged_record
        The last (converged) drive of the previous specimen and its test.
    expected_force_N
        Expected breaking force of the new specimen, N.
    reference_force_N
        Breaking force of the previous specimen; default the peak force of its record.
    mode
        "model" or "scale" (module docstring).

    Raises
    ------
    InputError
        For a non-positive force, an unknown mode, or a record without a test.
    DriveRecordMismatch
        The record was not made with ``converged_drive`` (nothing is computed).
    """
    if mode not in MODES:
        raise InputError(f"unknown warm-start mode {mode!r} (choose from {', '.join(MODES)})")
    if not (math.isfinite(expected_force_N) and expected_force_N > 0):
        raise InputError(f"expected force must be positive, got {expected_force_N!r}")
    settings = (settings or IterationSettings()).for_method("model-based")
    full_scale = None if limits is None else limits.full_scale_V
    consistency = ensure_drive_record(
        converged_drive, converged_record, settings, full_scale_V=full_scale
    )
    options = options or ModelBasedOptions()
    ref = reference_force(converged_record, settings.force_threshold_N)
    if reference_force_N is not None:
        ref = float(reference_force_N)
    factor = float(expected_force_N) / ref
    inputs = prepare_full(
        model,
        converged_drive,
        converged_record,
        target_velocity_m_s,
        settings,
        target_time_s,
        event_alignment=options.event_alignment,
    )
    limits = limits or default_limits(model.machine.drive_full_scale)
    details: dict[str, object] = {
        "warm_start_mode": mode,
        "force_ratio": factor,
        "reference_force_N": ref,
        "expected_force_N": float(expected_force_N),
    }
    old = np.asarray(converged_drive.drive_V, dtype=np.float64)
    if mode == "scale":
        rows = np.flatnonzero(inputs.mask)
        steady = float(old[rows[0]])
        change = np.zeros(old.size)
        change[rows] = (factor - 1.0) * (old[rows] - steady)
        result = finish(
            converged_drive, change, inputs, settings, "warm-start", limits, clip, details
        )
        result.drive_record = consistency
        return result
    problem = build_problem(
        model, converged_drive, inputs, settings, options, specimen_scale=factor
    )
    p, info = solve_update(problem)
    change = np.zeros(old.size)
    change[problem.rows] = p
    forecast = info.pop("forecast")
    details.update(info)
    details.update(forecast_metrics(forecast, inputs.target_m_s))
    result = finish(converged_drive, change, inputs, settings, "warm-start", limits, clip, details)
    result.predicted_velocity = on_drive_clock(inputs, forecast.velocity_m_s)
    result.drive_record = consistency
    return result
