"""One entry point for all learning methods: :func:`iterate`.

======================== ==============================================================
method                   what it does
======================== ==============================================================
"linear"                 Section 4.2 / Figure 4: the velocity error through the linear
                         inverse model, added to the previous drive (c₁ of eq. 19).
"nonlinear"              Section 5.2: the nonlinear inverse model (eq. 29–34) driven by
                         the *demand* motion and the *measured* force gives a new drive
                         inside the profiling window.
"nonlinear-velocity"     As "nonlinear", with the demand velocity perturbed by a
                         fraction of the measured velocity error (Section 5.2).
"nonlinear-then-linear"  "nonlinear" while the drive's iteration index is below
                         ``settings.nonlinear_iterations`` (default 2), "linear" after
                         (Section 6: two nonlinear iterations, then linear c₁ = 0.5).
"model-based"            Beyond the paper (docs/beyond-the-paper.md): event-aligned,
                         regularised Gauss–Newton update through the identified model
                         coupled to the measured specimen, with a robustness filter
                         at 2·ω₁. The default of ``hrt iterate``: it has the lowest
                         worst-case e_max over the Table 1 cases on the virtual machine.
======================== ==============================================================

Before any method runs, :func:`~hrt_gui.learning.drive_record_check.check_drive_record`
makes sure the record was made with the drive (drive channel, metadata, coverage of the
profiling window); a pair that does not belong together is refused with
:class:`~hrt_gui.learning.drive_record_check.DriveRecordMismatch`.
"""

from __future__ import annotations

from hrt_gui.errors import InputError
from hrt_gui.learning.drive_record_check import ensure_drive_record
from hrt_gui.learning.linear import linear_iteration
from hrt_gui.learning.safety import DriveLimits
from hrt_gui.learning.settings import METHOD_NAMES, IterationResult, IterationSettings
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record

METHODS = METHOD_NAMES


def drive_iteration_index(drive: DriveSignal) -> int:
    """The iteration index a drive carries in its metadata (0 for an initial drive)."""
    try:
        return max(0, int(drive.metadata.get("iteration", "0")))
    except ValueError:
        return 0


def resolve_method(method: str, drive: DriveSignal, settings: IterationSettings) -> str:
    """The concrete method ("linear", "nonlinear", "nonlinear-velocity") for a drive."""
    if method not in METHOD_NAMES:
        raise InputError(
            f"unknown method {method!r} (choose from {', '.join(METHOD_NAMES)})",
            location="method",
        )
    if method == "nonlinear-then-linear":
        index = drive_iteration_index(drive)
        return "nonlinear" if index < settings.nonlinear_iterations else "linear"
    return method


def iterate(
    method: str,
    model: PlantModel,
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings | None = None,
    *,
    limits: DriveLimits | None = None,
    clip: bool = False,
    target_time_s: FloatArray | None = None,
) -> IterationResult:
    """Compute the next drive from the previous drive and the test measured with it.

    Parameters
    ----------
    method
        One of :data:`METHODS` (see the module docstring).
    model
        Identified plant model (never the virtual machine's truth).
    drive
        The drive the record was measured with.
    record
        The test record (any source: rate, length and start are aligned).
    target_velocity_m_s
        Constant target (m/s), an array on the drive's grid, or a profile with
        ``target_time_s``.
    settings
        Window, c₁, filters, alignment; default :class:`IterationSettings`.
    limits
        Drive limits for the safety check (default ±full scale, default slew limit).
    clip
        Clip an unsafe drive instead of only reporting it in ``result.safety``.

    Returns
    -------
    IterationResult
        ``result.drive`` has the time grid of ``drive``; it is safe to play only if
        ``result.safety.ok`` (the writing functions refuse it otherwise).
        ``result.drive_record`` is the check that the record belongs to ``drive``
        (its warnings, if any, are for the caller to show).

    Raises
    ------
    DriveRecordMismatch
        The record was not made with ``drive`` (nothing is computed).
    """
    settings = (settings or IterationSettings()).with_updates(method=method)
    concrete = resolve_method(method, drive, settings)
    full_scale = None if limits is None else limits.full_scale_V
    consistency = ensure_drive_record(drive, record, settings, full_scale_V=full_scale)
    if concrete == "model-based":
        from hrt_gui.learning.model_based import model_based_iteration

        result = model_based_iteration(
            model,
            drive,
            record,
            target_velocity_m_s,
            settings,
            limits=limits,
            clip=clip,
            target_time_s=target_time_s,
        )
    elif concrete == "linear":
        result = linear_iteration(
            model,
            drive,
            record,
            target_velocity_m_s,
            settings,
            limits=limits,
            clip=clip,
            target_time_s=target_time_s,
        )
    else:
        from hrt_gui.learning.nonlinear import nonlinear_iteration

        result = nonlinear_iteration(
            model,
            drive,
            record,
            target_velocity_m_s,
            settings,
            perturb_velocity=concrete == "nonlinear-velocity",
            limits=limits,
            clip=clip,
            target_time_s=target_time_s,
        )
    result.details["requested_method"] = method
    result.drive_record = consistency
    return result
