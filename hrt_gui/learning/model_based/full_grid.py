"""The last test on the drive's whole grid, event-aligned, and the finishing of a new drive.

The paper's methods work on the region around the test only
(:func:`hrt_gui.learning.alignment.grid.align_region`). The methods of
:mod:`hrt_gui.learning.model_based` need the run-up as well — to measure its timing
(:func:`~hrt_gui.learning.alignment.events.runup_shift`) and to run the model from rest —
so they read the record onto the whole drive grid
(:func:`~hrt_gui.learning.alignment.grid.align_record`). The window, taper and safety check
are the shared ones (:mod:`hrt_gui.learning.settings`, :mod:`hrt_gui.learning.safety`),
so a drive from here passes exactly the checks every other drive passes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hrt_gui.learning.alignment.events import runup_shift
from hrt_gui.learning.alignment.grid import AlignedRecord, align_record
from hrt_gui.learning.paper.initial import target_on_grid
from hrt_gui.learning.paper.linear import (
    check_direction,
    checked_drive,
    common_details,
    error_metrics,
    iterated_metadata,
)
from hrt_gui.learning.safety import DriveLimits, window_mask
from hrt_gui.learning.settings import (
    METRIC_VELOCITY_CUTOFF_HZ,
    IterationResult,
    IterationSettings,
    edge_taper,
    profiling_window,
)
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record


@dataclass(frozen=True)
class FullInputs:
    """The last test on the whole drive grid with target, profiling window and errors."""

    aligned: AlignedRecord
    target_m_s: FloatArray
    window: tuple[float, float]
    mask: FloatArray
    operating_velocity_m_s: float
    metrics: dict[str, float]
    runup_shift_s: float
    runup_found: bool


def _prepare_once(
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
    target_time_s: FloatArray | None,
    offset_s: float | None,
) -> FullInputs:
    align = settings.align if offset_s is None else "time"
    offset = settings.time_offset_s if offset_s is None else offset_s
    aligned = align_record(
        record,
        drive,
        align=align,
        time_offset_s=offset,
        velocity_cutoff_Hz=settings.velocity_filter_Hz,
    )
    target = target_on_grid(aligned.time_s, target_time_s, target_velocity_m_s)
    force = np.where(aligned.covered, aligned.force_N, 0.0)
    window = profiling_window(aligned.time_s, force, settings, record.source)
    first, last = aligned.covered_span
    window = (max(window[0], first), min(window[1], last))
    mask = window_mask(aligned.time_s, window)
    test = mask & (force > settings.force_threshold_N)
    check_direction(aligned.velocity_m_s, target, test, record.source)
    covered = aligned.covered
    metric_velocity = aligned.velocity_m_s
    if settings.velocity_filter_Hz != METRIC_VELOCITY_CUTOFF_HZ:
        # The errors reported are those of eq. 35 on the 500 Hz velocity (as hrt metrics
        # and the paper's methods report them), whatever filter the update itself uses.
        metric_velocity = align_record(
            record,
            drive,
            align=align,
            time_offset_s=offset,
            velocity_cutoff_Hz=METRIC_VELOCITY_CUTOFF_HZ,
        ).velocity_m_s
    metrics = error_metrics(
        aligned.time_s[covered],
        metric_velocity[covered],
        target[covered],
        force[covered],
        settings,
        record.source,
    )
    return FullInputs(
        aligned=aligned,
        target_m_s=target,
        window=window,
        mask=mask,
        operating_velocity_m_s=float(np.mean(target[mask])),
        metrics=metrics,
        runup_shift_s=0.0,
        runup_found=False,
    )


def prepare_full(
    model: PlantModel,
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
    target_time_s: FloatArray | None = None,
    *,
    event_alignment: bool = True,
) -> FullInputs:
    """Align the record on the whole drive grid; with ``event_alignment`` on the run-up clock.

    The run-up shift (record run-up minus model run-up,
    :func:`~hrt_gui.learning.alignment.events.runup_shift`) is added to the clock offset
    of ``settings`` and the record is read again; without a run-up from rest in the
    record the settings' clock is used unchanged.
    """
    inputs = _prepare_once(drive, record, target_velocity_m_s, settings, target_time_s, None)
    if not event_alignment:
        return inputs
    shift = runup_shift(
        model, drive.drive_V, inputs.aligned, inputs.window[0], inputs.operating_velocity_m_s
    )
    if not shift.found:
        return inputs
    shifted = _prepare_once(
        drive,
        record,
        target_velocity_m_s,
        settings,
        target_time_s,
        inputs.aligned.offset_s + shift.shift_s,
    )
    return FullInputs(
        **{
            **shifted.__dict__,
            "runup_shift_s": shift.shift_s,
            "runup_found": True,
            # The errors of the test are those of the record itself, whatever the clock.
            "metrics": inputs.metrics,
        }
    )


def finish(
    previous: DriveSignal,
    change_V: FloatArray,
    inputs: FullInputs,
    settings: IterationSettings,
    method: str,
    limits: DriveLimits | None,
    clip: bool,
    details: dict[str, Any],
) -> IterationResult:
    """Fade the change into the window, add it to the previous drive and check the result.

    Outside the window the previous samples are copied bit for bit (safety check 4).
    """
    taper = edge_taper(previous.time_s, inputs.window, settings.taper_s)
    old = np.asarray(previous.drive_V, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        candidate = old + taper * np.asarray(change_V, dtype=np.float64)
    new_drive = np.where(inputs.mask, candidate, old)
    metadata = iterated_metadata(previous, method, inputs.window)
    drive = DriveSignal(previous.time_s.copy(), new_drive, metadata)
    drive, report = checked_drive(drive, previous, inputs.window, limits, clip)
    with np.errstate(invalid="ignore"):
        correction = np.where(inputs.mask, drive.drive_V - old, 0.0)
    return IterationResult(
        drive=drive,
        correction=correction,
        window=inputs.window,
        safety=report,
        method=method,
        metrics=inputs.metrics,
        details={
            **common_details(inputs),
            "runup_shift_s": inputs.runup_shift_s,
            "runup_found": inputs.runup_found,
            **details,
        },
    )
