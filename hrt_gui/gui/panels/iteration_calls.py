"""The Qt-free calls of the iteration controller into the core, beside the panel.

Each wraps one function of :mod:`hrt_gui.learning` the way the iteration panel uses it:

* :func:`shot_check` — the check before the shot
  (:func:`hrt_gui.learning.model_based.forecast.check_before_shot`: ``|1 − L·G|`` per
  frequency for the update of eq. 26–28 or the model-based one, and the forecast of the
  next run), with :func:`check_method` naming the update a drive's curves describe;
* :func:`warm_start_drive` and :func:`reference_force_N` — the first drive for a new
  specimen from the last converged one
  (:func:`hrt_gui.learning.model_based.warm_start.warm_start`);
* :func:`pair_check` — whether a record was made with its drive
  (:func:`hrt_gui.learning.drive_record_check.check_drive_record`).

They run in the panel's worker (the pair check is fast and runs on the GUI thread). The
learning package is imported lazily, as in :mod:`hrt_gui.gui.backend`, so that the GUI
starts (and says what is wrong) even if one of its dependencies fails to import.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hrt_gui.learning.drive_record_check import DriveRecordCheck
    from hrt_gui.learning.model_based.forecast import ShotCheck
    from hrt_gui.learning.settings import IterationResult
    from hrt_gui.model.plant_model import PlantModel
    from hrt_gui.record import DriveSignal, Record


def check_method(method: str, fallback: str | None = None) -> str | None:
    """The update whose ``|1 − L·G|`` describes a drive made by ``method``, or None."""
    from hrt_gui.learning.methods import CHECKED_METHODS  # scipy.signal: not at start-up

    if method in CHECKED_METHODS:
        return method
    return fallback


def shot_check(
    model: PlantModel,
    previous_drive: DriveSignal,
    record: Record,
    next_drive: DriveSignal,
    target_velocity_m_s: float,
    settings: Any,
    method: str | None,
    *,
    specimen_scale: float = 1.0,
    trial: Any = None,
    break_split: bool = False,
) -> ShotCheck | None:
    """The check before the shot for ``next_drive`` (runs in the panel's worker).

    Parameters
    ----------
    previous_drive, record
        The last drive played and its record.
    next_drive
        The drive about to be played.
    method
        "linear" or "model-based" (the update the convergence curves describe); None for
        the nonlinear methods, which have no per-frequency operator: no check then.
    specimen_scale
        Expected strength of the next specimen relative to the measured one (warm start).
    trial
        The trial the next drive was computed from (``result.trial``), so the check does
        not prepare the record again.
    break_split
        The update forecast the drive with the break split between samples
        (``result.details["break_split"]``); the check does too.
    """
    from hrt_gui.learning.methods import CHECKED_METHODS
    from hrt_gui.learning.model_based.forecast import check_before_shot

    if method not in CHECKED_METHODS:
        return None

    return check_before_shot(
        model,
        previous_drive,
        record,
        next_drive,
        target_velocity_m_s,
        settings,
        method=method,
        specimen_scale=specimen_scale,
        trial=trial,
        break_split=break_split,
    )


def reference_force_N(record: Record, threshold_N: float = 1000.0) -> tuple[float | None, str]:
    """Breaking force of the converged specimen, N, and where the value comes from.

    A run on the virtual machine records the specimen force the operator set for it
    (metadata ``breaking_force_N``, the nominal strength an operator also knows of a real
    specimen); otherwise the record's peak specimen force without the load cell's ringing
    (:func:`hrt_gui.learning.model_based.warm_start.reference_force`, what ``hrt warm-start``
    takes by default). The dialog lets the operator correct it.
    """
    from hrt_gui.errors import InputError
    from hrt_gui.learning.model_based.warm_start import reference_force

    nominal = record.metadata.get("breaking_force_N")
    try:
        value = float(nominal) if nominal is not None else math.nan
    except ValueError:
        value = math.nan
    if math.isfinite(value) and value > 0:
        return value, "the specimen force set for that run"
    try:
        return reference_force(record, threshold_N), "the peak specimen force of its record"
    except InputError:
        return None, "no test in the record"


def warm_start_drive(
    model: PlantModel,
    converged_drive: DriveSignal,
    converged_record: Record,
    target_velocity_m_s: float,
    expected_force_N: float,
    settings: Any,
    mode: str,
    reference_force_N: float | None = None,
) -> IterationResult:
    """The checked first drive for a specimen of ``expected_force_N`` (default limits).

    ``reference_force_N`` is the converged specimen's breaking force (default: the peak
    force of ``converged_record``).

    Raises
    ------
    InputError
        For a non-positive force, an unknown mode or a record without a test.
    """
    from hrt_gui.learning.model_based.warm_start import warm_start
    from hrt_gui.learning.settings import default_limits

    return warm_start(
        model,
        converged_drive,
        converged_record,
        target_velocity_m_s,
        expected_force_N,
        settings,
        reference_force_N=reference_force_N,
        mode=mode,
        limits=default_limits(model.machine.drive_full_scale),
    )


def pair_check(
    drive: Any, record: Any, settings: Any, full_scale_V: float | None, drive_name: str
) -> DriveRecordCheck:
    """The Qt-free check of a run's drive and record (fast: no worker needed)."""
    from hrt_gui.learning.drive_record_check import check_drive_record

    return check_drive_record(
        drive, record, settings, full_scale_V=full_scale_V, drive_name=drive_name
    )
