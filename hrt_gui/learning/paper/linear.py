"""The linear learning method of Section 4.2 (Figure 4) and what all methods share.

One iteration: take the prepared trial (:mod:`hrt_gui.learning.trial`: the record on the
drive's grid, the profiling window around the test, the errors), pass demand and
measured velocity and the measured force through the linear inverse model
(:func:`hrt_gui.model.inverse.linear_inverse_correction`: eq. 26 → inverse calibration
table → × 1/r(c₁F) (eq. 18–19) → eq. 27 → advance by T_d (eq. 24–25) → zero outside the
window → zero-phase ``L`` (eq. 28)), fade the correction in and out at the window edges
and add it to the previous drive. Outside the window the previous drive is kept bit for
bit.

Beyond the paper, the drive is then projected onto the safe set of the drive limits
(:func:`checked_drive`, :mod:`hrt_gui.learning.safety.projection`): the limits are constraints
of the update, not checks after it, so a method never hands back a drive the safety
check refuses (unless the previous drive already was unsafe).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hrt_gui.learning.safety.checks import (
    DriveLimits,
    SafetyReport,
    check_drive,
    clip_drive,
)
from hrt_gui.learning.safety.projection import project_drive
from hrt_gui.learning.settings import (
    IterationResult,
    IterationSettings,
    default_limits,
    edge_taper,
)
from hrt_gui.learning.trial import Trial, prepare_trial
from hrt_gui.model.inverse import linear_inverse_correction
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record


def blend(
    previous: DriveSignal,
    change_V: FloatArray,
    inputs: Trial,
    settings: IterationSettings,
    method: str,
    limits: DriveLimits | None,
    clip: bool,
    details: dict[str, object],
) -> IterationResult:
    """Fade ``change_V`` (on the region) into the window, add it to the previous drive, check.

    Outside the window the previous samples are copied, so the result is bit-identical
    there whatever ``change_V`` holds (even NaN).
    """
    region = inputs.aligned.region
    taper = edge_taper(inputs.aligned.time_s, inputs.window, settings.taper_s)
    old = np.asarray(previous.drive_V, dtype=np.float64)
    old_region = old[region]
    with np.errstate(invalid="ignore", over="ignore"):
        candidate = old_region + taper * np.asarray(change_V, dtype=np.float64)
    new_drive = old.copy()
    new_drive[region] = np.where(inputs.mask, candidate, old_region)
    metadata = iterated_metadata(previous, method, inputs.window)
    # The time axis is shared with the previous drive (never modified in place): the
    # safety check then recognises the identical grid without comparing 100k samples.
    drive = DriveSignal(previous.time_s, new_drive, metadata)
    drive, report = checked_drive(drive, previous, inputs.window, limits, clip)
    correction = np.zeros(old.size)
    with np.errstate(invalid="ignore"):
        correction[region] = np.where(inputs.mask, drive.drive_V[region] - old_region, 0.0)
    return IterationResult(
        drive=drive,
        correction=correction,
        window=inputs.window,
        safety=report,
        method=method,
        metrics=inputs.metrics,
        details={**common_details(inputs), **details},
    )


def iterated_metadata(
    previous: DriveSignal, method: str, window: tuple[float, float]
) -> dict[str, str]:
    """The previous drive's metadata, updated for the drive one iteration later."""
    metadata = dict(previous.metadata)
    metadata.update(
        {
            "kind": f"iterated drive ({method})",
            "iteration": str(_iteration_index(previous) + 1),
            "method": method,
            "window_s": f"{window[0]!r},{window[1]!r}",
        }
    )
    return metadata


def checked_drive(
    drive: DriveSignal,
    previous: DriveSignal,
    window: tuple[float, float],
    limits: DriveLimits | None,
    clip: bool,
) -> tuple[DriveSignal, SafetyReport]:
    """Project a new drive onto the safe set and check it (default limits from full scale).

    The projection (:func:`~hrt_gui.learning.safety.projection.project_drive`, an addition to
    the paper) keeps the limits inside the update: after eq. 28 the change is clipped to
    the amplitude limit (the servo amplifier saturates at full scale anyway), faded in and
    out where it would step at a window edge, slew-limited, and zero outside the window.
    The check then fails only when the previous drive itself is unsafe. With ``clip``
    an unsafe drive is clipped (:func:`~hrt_gui.learning.safety.checks.clip_drive`)
    and the report is that of the clipped drive.
    """
    limits = limits or default_limits(_full_scale(previous))
    old = np.asarray(previous.drive_V, dtype=np.float64)
    projected, changes = project_drive(drive.drive_V, old, previous.time_s, window, limits)
    drive = DriveSignal(drive.time_s, projected, drive.metadata, drive.source)
    report = check_drive(drive, previous, window, limits)
    report.projected = changes
    if clip and not report.ok:
        drive, report = clip_drive(drive, previous, window, limits)
    return drive, report


def drive_projection(
    previous: DriveSignal, window: tuple[float, float], limits: DriveLimits
) -> Callable[[FloatArray], FloatArray]:
    """Projection of a whole drive onto the drives ``check_drive`` accepts after ``previous``.

    An addition to the paper (see :func:`checked_drive`); the model-based update uses it
    as the constraint of its solver.
    """
    old = np.asarray(previous.drive_V, dtype=np.float64)

    def project(drive_V: FloatArray) -> FloatArray:
        return project_drive(drive_V, old, previous.time_s, window, limits)[0]

    return project


def common_details(inputs: Trial) -> dict[str, object]:
    """The details every iteration result reports about its aligned input record."""
    return {
        "operating_velocity_m_s": inputs.operating_velocity_m_s,
        "time_offset_s": inputs.aligned.offset_s,
        "velocity_source": inputs.aligned.velocity_source,
        "window_samples": int(np.count_nonzero(inputs.mask)),
    }


def _iteration_index(drive: DriveSignal) -> int:
    try:
        return int(drive.metadata.get("iteration", "0"))
    except ValueError:
        return 0


def _full_scale(drive: DriveSignal) -> float:
    try:
        return float(drive.metadata["drive_full_scale_V"])
    except (KeyError, ValueError):
        return 10.0


def linear_change(
    model: PlantModel, inputs: Trial, settings: IterationSettings, c1: float | None
) -> tuple[FloatArray, float]:
    """The raw linear correction (V) of Figure 4 and the c₁ used (eq. 19, 26–28)."""
    c1_value = model.c1_at(inputs.operating_velocity_m_s) if c1 is None else float(c1)
    aligned = inputs.aligned
    correction = linear_inverse_correction(
        model,
        inputs.target_m_s,
        aligned.velocity_m_s,
        aligned.force_N,
        aligned.dt_s,
        inputs.operating_velocity_m_s,
        inputs.mask,
        c1=c1_value,
        p=settings.p,
    )
    return settings.gain * correction, c1_value


def linear_iteration(
    model: PlantModel,
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
    *,
    limits: DriveLimits | None = None,
    clip: bool = False,
    target_time_s: FloatArray | None = None,
    trial: Trial | None = None,
) -> IterationResult:
    """One iteration of the linear method (Section 4.2, Figure 4).

    Parameters
    ----------
    model
        Identified plant model.
    drive
        The drive the record was measured with.
    record
        The measured test (any rate, length or start; see :mod:`~hrt_gui.learning.alignment.grid`).
    target_velocity_m_s
        Target velocity: a constant, an array on the drive's grid, or a profile with
        ``target_time_s``.
    settings
        Window, c₁ (None → ``model.c1_at``), ``p`` of ``L``, taper, alignment.
    limits
        Drive limits for the safety check; default ±full scale of the model's machine
        and the default slew limit.
    clip
        Clip an unsafe drive instead of only reporting it.
    trial
        The record already prepared (:func:`~hrt_gui.learning.trial.prepare_trial` with
        this method's settings, ``extent="region"``); prepared here if None.

    Returns
    -------
    IterationResult
        The new drive and its safety report (``result.safety.ok`` must be true before
        the drive is used; the writing functions enforce it).
    """
    settings = settings.for_method("linear")
    inputs = trial or prepare_trial(drive, record, target_velocity_m_s, settings, target_time_s)
    change, c1_value = linear_change(model, inputs, settings, settings.c1)
    limits = limits or default_limits(model.machine.drive_full_scale)
    return blend(drive, change, inputs, settings, "linear", limits, clip, {"c1": c1_value})
