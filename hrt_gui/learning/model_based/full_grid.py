"""The last test on the drive's whole grid, event-aligned, and the finishing of a new drive.

The paper's methods work on the region around the test only
(:func:`hrt_gui.learning.alignment.grid.align_region`). The methods of
:mod:`hrt_gui.learning.model_based` need the run-up as well — to measure its timing
(:func:`~hrt_gui.learning.alignment.events.runup_shift`) and to run the model from rest —
so they take the trial prepared on the whole drive grid
(:func:`~hrt_gui.learning.trial.prepare_trial` with ``extent="full"``). The window,
taper and safety check are the shared ones (:mod:`hrt_gui.learning.settings`,
:mod:`hrt_gui.learning.safety.checks`), so a drive from here passes exactly the checks every
other drive passes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrt_gui.learning.paper.linear import checked_drive, common_details, iterated_metadata
from hrt_gui.learning.safety.checks import DriveLimits
from hrt_gui.learning.settings import IterationResult, IterationSettings, edge_taper
from hrt_gui.learning.trial import Trial, prepare_trial
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record

#: The last test on the whole drive grid (:func:`prepare_full`).
FullInputs = Trial


def prepare_full(
    model: PlantModel,
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
    target_time_s: FloatArray | None = None,
    *,
    event_alignment: bool = True,
) -> Trial:
    """The trial on the whole drive grid; with ``event_alignment`` on the run-up clock.

    :func:`~hrt_gui.learning.trial.prepare_trial` with ``extent="full"``.
    """
    return prepare_trial(
        drive,
        record,
        target_velocity_m_s,
        settings,
        target_time_s,
        extent="full",
        model=model,
        event_alignment=event_alignment,
    )


def on_drive_clock(inputs: Trial, velocity_m_s: FloatArray) -> FloatArray:
    """A forecast made on the run-up clock, moved onto the drive's clock.

    With event alignment the last record is read ``runup_shift_s`` later than the drive's
    clock (the record's sample at drive time ``t + shift``), so that its run-up meets the
    model's; a forecast made on that grid predicts the next shot at ``t + shift`` too. On
    the drive's clock, where the next record will be compared with it (the run table,
    the plots, :mod:`.change_agreement`), the forecast at ``t`` is the one at
    ``t − shift``. Without a shift it is returned unchanged.
    """
    velocity = np.asarray(velocity_m_s, dtype=np.float64)
    shift = float(inputs.runup_shift_s)
    if shift == 0.0:
        return velocity
    t = np.asarray(inputs.aligned.time_s, dtype=np.float64)
    return np.interp(t - shift, t, velocity)


def finish(
    previous: DriveSignal,
    change_V: FloatArray,
    inputs: Trial,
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
