"""Plausibility checks before a drive is computed from a model for a real machine.

Three checks, each refusing (:class:`~hrt_gui.identification.plausibility.ImplausibleInputError`)
where the drive could hurt the machine and warning where the operator may know better:

* **The model** (:func:`check_model_for_learning`): the parameters against the datasheet
  estimates and the fit figures of
  :func:`~hrt_gui.identification.plausibility.model_findings`. Beyond the refusal factor
  (ω₂ hand-edited ×10, say) the model is refused; within it, a warning.
* **The target against the calibration table** (:func:`check_target_in_table`): beyond the
  table's range the drive would extrapolate the table (its outermost segment, eq. 13) to
  a velocity no calibration run has shown the machine reaches; refused.
* **The drive length against the stroke** (:func:`check_stroke`): a constant target held
  for the drive's duration travels ``|U|·T``; more than the stroke drives the piston into
  the end stops at full speed; refused, naming the stroke and the distance, with a hint
  when the duration looks like milliseconds typed as seconds.

The stroke comes from the machine description: eq. 30 puts a chamber's volume at
``V1 = V10 + A1·Y`` and ``V2 = V20 − A2·Y``, so the piston can move at most
``V10/A1 + V20/A2`` end to end (the dead volumes make this a little more than the
mechanical stroke, so the check never refuses a drive the machine can play).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hrt_gui.identification.plausibility import (
    ImplausibleInputError,
    model_findings,
    refusals,
    warnings,
)
from hrt_gui.model.parameters import MachineParameters
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray

#: A duration (s) at least this long that would fit the stroke if read as milliseconds
#: gets the "typed in ms?" hint: high-rate tests last well under a second.
MS_HINT_MIN_S = 1.0


def check_model_for_learning(model: PlantModel, source: str | Path | None = None) -> list[str]:
    """Refuse a model beyond the refusal factors; return the warnings within them.

    Raises
    ------
    ImplausibleInputError
        Naming ``source`` and the first refused figure.
    """
    findings = model_findings(model)
    refused = refusals(findings)
    if refused:
        raise ImplausibleInputError(
            f"model refused for learning: {refused[0]}"
            + (f" (and {len(refused) - 1} more)" if len(refused) > 1 else ""),
            source,
        )
    return warnings(findings)


def table_range(model: PlantModel) -> tuple[float, float]:
    """Lowest and highest velocity (m/s) of the model's calibration table."""
    table = model.calibration
    return float(table.velocity_m_s[0]), float(table.velocity_m_s[-1])


def check_target_in_table(
    model: PlantModel, velocity_m_s: float | FloatArray, location: str | None = None
) -> None:
    """Refuse a target velocity outside the calibration table's range.

    Raises
    ------
    ImplausibleInputError
        Naming the target, the table's range and ``location``.
    """
    target = np.atleast_1d(np.asarray(velocity_m_s, dtype=np.float64))
    low, high = table_range(model)
    outside = target[(target < low) | (target > high)]
    if outside.size:
        worst = float(outside[np.argmax(np.abs(outside))])
        raise ImplausibleInputError(
            f"target {worst:g} m/s is beyond the calibration table's range"
            f" {low:.4g} to {high:.4g} m/s: the drive would extrapolate the table"
            " (run a calibration at that velocity first)",
            location=location,
        )


def stroke_m(machine: MachineParameters) -> float:
    """Largest end-to-end travel (m) eq. 30 allows: ``V10/A1 + V20/A2``."""
    return float(machine.V10 / machine.A1 + machine.V20 / machine.A2)


def travel_m(time_s: FloatArray, velocity_m_s: FloatArray) -> float:
    """Largest distance (m) from the start that a velocity profile reaches (trapezoids)."""
    t = np.asarray(time_s, dtype=np.float64)
    v = np.asarray(velocity_m_s, dtype=np.float64)
    steps = 0.5 * (v[1:] + v[:-1]) * np.diff(t)
    position = np.concatenate(([0.0], np.cumsum(steps)))
    return float(np.max(np.abs(position)))


def check_stroke(
    machine: MachineParameters,
    distance_m: float,
    *,
    velocity_m_s: float | None = None,
    duration_s: float | None = None,
    location: str = "duration",
) -> None:
    """Refuse a drive that travels more than the stroke.

    ``velocity_m_s`` and ``duration_s`` (of a constant target) make the message name
    them and give the milliseconds hint.

    Raises
    ------
    ImplausibleInputError
        Naming the stroke and the distance.
    """
    stroke = stroke_m(machine)
    if distance_m <= stroke:
        return
    what = (
        f"{duration_s:g} s at {velocity_m_s:g} m/s travels {distance_m:.4g} m"
        if velocity_m_s is not None and duration_s is not None
        else f"the target travels {distance_m:.4g} m"
    )
    message = (
        f"{what}, more than the machine's stroke of {stroke:.3g} m"
        " (V10/A1 + V20/A2 of the machine description, eq. 30)"
    )
    if duration_s is not None and duration_s >= MS_HINT_MIN_S and distance_m / 1000.0 <= stroke:
        message += (
            f"; was {duration_s:g} meant in milliseconds? {duration_s:g} ms is"
            f" {duration_s / 1000.0:g} s"
        )
    raise ImplausibleInputError(message, location=location)


def check_constant_target(
    model: PlantModel,
    velocity_m_s: float,
    duration_s: float | None,
    source: str | Path | None = None,
) -> list[str]:
    """Every check of a constant target: model, table range, stroke; returns the warnings.

    ``source`` names the model file in a refusal of the model.
    """
    found = check_model_for_learning(model, source)
    check_target_in_table(model, velocity_m_s)
    if duration_s is not None:
        check_stroke(
            model.machine,
            abs(velocity_m_s) * duration_s,
            velocity_m_s=velocity_m_s,
            duration_s=duration_s,
        )
    return found


def check_profile_target(
    model: PlantModel,
    time_s: FloatArray,
    velocity_m_s: FloatArray,
    source: str | Path | None = None,
) -> list[str]:
    """Every check of a target profile: model, table range, stroke; returns the warnings."""
    found = check_model_for_learning(model, source)
    check_target_in_table(model, velocity_m_s, "target profile")
    check_stroke(model.machine, travel_m(time_s, velocity_m_s), location="target profile")
    return found
