"""Checking a model against records it was not fitted to ("check the match", Section 4.3).

"It is advisable to check the match between model and plant before the first
iteration, whenever the target velocity is changed, or a new type of specimen is
tested." These functions simulate the model on records exactly as the fitters do
(same windows, same filtering of the model response) but change no parameter, so the
fit figures they return are honest out-of-sample figures.
"""

from __future__ import annotations

from collections.abc import Sequence

from hrt_gui.errors import InputError
from hrt_gui.identification import specimen as _specimen
from hrt_gui.identification import square_wave as _square
from hrt_gui.identification.results import FitResult, RecordFit, combined_fit
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import Record
from hrt_gui.signals.metrics import DEFAULT_FORCE_THRESHOLD_N


def compare_square_wave(
    model: PlantModel, records: Sequence[Record], *, velocity_cutoff_Hz: float = 500.0
) -> FitResult:
    """Velocity predicted by ``model`` for square-wave records, over their square-wave parts.

    Raises
    ------
    RecordContentError
        A record whose drive never switches.
    """
    records = list(records)
    if not records:
        raise InputError("no square-wave records given")
    segments = []
    for rec in _square._prepare(records, model, velocity_cutoff_Hz):
        response = _square._simulate(model, rec, model.delay, velocity_cutoff_Hz, integer=True)
        segments.append(
            RecordFit(
                rec.name, rec.time[rec.window], rec.measured[rec.window], response[rec.window]
            )
        )
    return _result("square_wave_check", segments)


def compare_specimen(
    model: PlantModel,
    records: Sequence[Record],
    target_velocities_m_s: Sequence[float | None] | float | None = None,
    *,
    c1: float | None = None,
    force_threshold_N: float = DEFAULT_FORCE_THRESHOLD_N,
    window_margins_s: tuple[float, float] = (2e-3, 5e-3),
    velocity_cutoff_Hz: float = 500.0,
) -> FitResult:
    """Velocity predicted by ``model`` with the measured force, around each loading window.

    ``c1`` overrides the model's (velocity-dependent) c₁, e.g. ``c1=0`` to see what the
    load factor contributes.

    Raises
    ------
    RecordContentError
        A record with no force above the threshold.
    """
    records = list(records)
    if not records:
        raise InputError("no specimen records given")
    if target_velocities_m_s is None or isinstance(target_velocities_m_s, int | float):
        targets: list[float | None] = [target_velocities_m_s] * len(records)  # type: ignore[list-item]
    else:
        targets = list(target_velocities_m_s)
        if len(targets) != len(records):
            raise InputError(
                f"{len(targets)} target velocities given for {len(records)} specimen records"
            )
    prepared = _specimen._prepare(
        records, targets, force_threshold_N, window_margins_s, velocity_cutoff_Hz, model
    )
    segments = []
    for rec in prepared:
        used = model.c1_at(rec.velocity) if c1 is None else float(c1)
        response = _specimen._simulate(model, rec, used, velocity_cutoff_Hz)
        segments.append(
            RecordFit(
                rec.name, rec.time[rec.window], rec.measured[rec.window], response[rec.window]
            )
        )
    return _result("specimen_check", segments)


def _result(step: str, segments: list[RecordFit]) -> FitResult:
    measured = [s.measured for s in segments]
    return FitResult(
        step=step,
        parameters={},
        uncertainties={},
        fit_percent=combined_fit(measured, [s.model_response for s in segments]),
        segments=tuple(segments),
        source=", ".join(s.source for s in segments),
    )
