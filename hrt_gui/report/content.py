"""What a report says: collected once from a project, rendered as HTML, PDF or CSV.

The report is what an operator hands on after a series of shots: the machine, the
identified model with its 1σ uncertainties and fit figures (Section 4.3), and one row
per shot with both error figures — over the test itself, from the hit to the break, and
eq. 35 as written (every sample above the force threshold, which also counts the load
cell's ringing after the break) — plus the velocity, force and drive of each shot and
the check made before it (the drive's safety check and the model's forecast, as the
iteration panel stored them with the shot).

Everything here is computed from the project's records with the package's one reported
velocity (zero-phase 4th-order Butterworth of the position at
:data:`~hrt_gui.signals.filters.DEFAULT_VELOCITY_CUTOFF_HZ`, as Figure 2 of the paper);
nothing is taken from the GUI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrt_gui.errors import RecordContentError
from hrt_gui.model.parameters import PARAMETER_UNITS
from hrt_gui.model.plant_model import MODEL_PARAMETER_UNITS
from hrt_gui.record import FloatArray
from hrt_gui.signals.filters import DEFAULT_VELOCITY_CUTOFF_HZ, record_velocity
from hrt_gui.signals.metrics import DEFAULT_FORCE_THRESHOLD_N, record_errors

#: Machine and model quantities as an operator reads them: SI key → (label, unit, scale).
DISPLAY: dict[str, tuple[str, str, float]] = {
    "A1": ("piston area A₁", "cm²", 1e4),
    "A2": ("piston area A₂", "cm²", 1e4),
    "M": ("moving mass M", "kg", 1.0),
    "B": ("bulk modulus B", "GPa", 1e-9),
    "V10": ("chamber volume V₁₀", "cm³", 1e6),
    "V20": ("chamber volume V₂₀", "cm³", 1e6),
    "Ps0": ("supply pressure Pₛ₀", "bar", 1e-5),
    "Pr": ("return pressure Pᵣ", "bar", 1e-5),
    "cl": ("leakage cₗ", "m³/(s·Pa)", 1.0),
    "d_acc": ("accumulator discharge d_acc", "bar/mm", 1e-8),
    "Kv": ("valve constant Kᵥ", "m³/(s·√Pa)", 1.0),
    "drive_full_scale": ("drive full scale", "V", 1.0),
    "delay": ("valve dead time δ", "ms", 1e3),
    "omega1": ("valve ω₁", "Hz", 1.0 / (2.0 * math.pi)),
    "zeta1": ("valve ζ₁", "", 1.0),
    "omega2": ("actuator ω₂", "Hz", 1.0 / (2.0 * math.pi)),
    "zeta20": ("actuator ζ₂₀", "", 1.0),
    "zeta21": ("actuator ζ₂₁", "s/m", 1.0),
    "c1": ("load factor c₁", "", 1.0),
    "spool_rate_per_s": ("valve spool rate limit", "1/s", 1.0),
}
#: Identification steps in the order of Section 4.3, with the name an operator knows.
STEPS = (
    ("physical", "1 physical estimates (eq. 15)"),
    ("calibration", "2 velocity calibration"),
    ("shut_valve", "3 shut-valve oscillation"),
    ("square_wave", "4 square waves"),
    ("spool_rate", "4 spool rate (calibration run-ups)"),
    ("specimen", "5 specimen tests (c₁)"),
)


@dataclass(frozen=True)
class Quantity:
    """One displayed value: label, value and 1σ in display units, the unit."""

    key: str
    label: str
    value: float
    sigma: float | None
    unit: str


@dataclass(frozen=True)
class ShotRow:
    """One shot (iteration) of the table: both error figures and what was played."""

    index: int
    method: str
    target_velocity_m_s: float | None
    e_max_test_m_s: float | None
    e_mean_test_m_s: float | None
    e_max_eq35_m_s: float | None
    e_mean_eq35_m_s: float | None
    hit_s: float | None
    break_s: float | None
    drive_peak_V: float
    exports: dict[str, str]
    note: str = ""
    specimen_id: str = ""
    material: str = ""
    operator: str = ""
    date_utc: str = ""
    safety: str = ""
    check: tuple[str, ...] = ()


@dataclass
class ShotTraces:
    """The curves of one shot on the drive's/record's clock (SI)."""

    index: int
    time_s: FloatArray
    drive_V: FloatArray
    record_time_s: FloatArray | None = None
    velocity_m_s: FloatArray | None = None
    force_N: FloatArray | None = None


@dataclass
class ReportContent:
    """Everything a rendered report shows (see :func:`build_report`)."""

    title: str
    machine: list[Quantity] = field(default_factory=list)
    model: list[Quantity] = field(default_factory=list)
    fits: list[tuple[str, float | None, list[float]]] = field(default_factory=list)
    shots: list[ShotRow] = field(default_factory=list)
    traces: list[ShotTraces] = field(default_factory=list)
    threshold_N: float = DEFAULT_FORCE_THRESHOLD_N
    velocity_cutoff_Hz: float = DEFAULT_VELOCITY_CUTOFF_HZ
    notes: list[str] = field(default_factory=list)


def _quantity(key: str, value: float, sigma: float | None) -> Quantity:
    label, unit, scale = DISPLAY.get(key, (key, PARAMETER_UNITS.get(key, ""), 1.0))
    return Quantity(
        key, label, float(value) * scale, None if sigma is None else float(sigma) * scale, unit
    )


def _model_sigma(fits: dict[str, Any], key: str) -> float | None:
    for step, _ in STEPS:
        uncertainties = (fits.get(step) or {}).get("uncertainties") or {}
        if key in uncertainties and uncertainties[key] is not None:
            value = float(uncertainties[key])
            return value if math.isfinite(value) else None
    return None


def _target(entry: Any, project: Any) -> float | None:
    for source in (entry.settings or {}, project.settings or {}):
        value = source.get("target_velocity_m_s")
        if value is not None:
            return float(value)
    if entry.record is not None:
        value = entry.record.metadata.get("target_velocity_m_s")
        if value not in (None, ""):
            return float(value)
    return None


def _errors(record: Any, velocity: FloatArray, target: float, threshold_N: float) -> tuple:
    """(test metrics, eq. 35 metrics), each ``None`` when the record has no test."""
    try:
        eq35, test = record_errors(
            record.time_s, velocity, target, record.force_N, threshold_N, record.source
        )
    except RecordContentError:
        return None, None
    return test, eq35


def _check_lines(settings: dict[str, Any]) -> tuple[str, ...]:
    """The check before the shot as the iteration panel stored it (one fact per line)."""
    lines = settings.get("check_before_shot")
    if isinstance(lines, list | tuple):
        return tuple(str(line) for line in lines)
    return ()


def build_report(project: Any, *, title: str = "hrt_gui report") -> ReportContent:
    """Collect the content of a report from a :class:`hrt_gui.io.project.Project`.

    Parameters
    ----------
    project
        The project (machine, model, iterations with their records).
    title
        Heading of the report.

    Returns
    -------
    ReportContent
        Machine and model tables, fit figures, one row and one set of curves per shot.
    """
    content = ReportContent(title=title)
    if project.machine is not None:
        for key in PARAMETER_UNITS:
            content.machine.append(_quantity(key, getattr(project.machine, key), None))
    else:
        content.notes.append("The project has no machine description.")
    model = project.model
    if model is not None:
        for key in MODEL_PARAMETER_UNITS:
            content.model.append(_quantity(key, getattr(model, key), _model_sigma(model.fits, key)))
        if math.isfinite(model.spool_rate_per_s):
            key = "spool_rate_per_s"
            content.model.append(
                _quantity(key, model.spool_rate_per_s, _model_sigma(model.fits, key))
            )
        for step, name in STEPS:
            fit = (model.fits or {}).get(step)
            if fit is None:
                continue
            per_record = [
                float(r["fit_percent"])
                for r in fit.get("records", [])
                if isinstance(r, dict) and r.get("fit_percent") is not None
            ]
            overall = fit.get("fit_percent")
            content.fits.append((name, None if overall is None else float(overall), per_record))
    else:
        content.notes.append("The project has no identified model.")
    for entry in project.iterations:
        drive = np.asarray(entry.drive.drive_V, dtype=np.float64)
        traces = ShotTraces(entry.index, entry.drive.time_s, drive)
        target = _target(entry, project)
        test = eq35 = None
        if entry.record is not None:
            record = entry.record
            velocity = record_velocity(record, content.velocity_cutoff_Hz, channel=False)
            traces.record_time_s = record.time_s
            traces.velocity_m_s = velocity
            traces.force_N = record.force_N
            if target is not None:
                test, eq35 = _errors(record, velocity, target, content.threshold_N)
        content.traces.append(traces)
        content.shots.append(
            ShotRow(
                index=entry.index,
                method=str(entry.method),
                target_velocity_m_s=target,
                e_max_test_m_s=None if test is None else test.e_max_m_s,
                e_mean_test_m_s=None if test is None else test.e_mean_m_s,
                e_max_eq35_m_s=None if eq35 is None else eq35.e_max_m_s,
                e_mean_eq35_m_s=None if eq35 is None else eq35.e_mean_m_s,
                hit_s=None if test is None else test.window_start_s,
                break_s=None if test is None else test.window_end_s,
                drive_peak_V=float(np.max(np.abs(drive), initial=0.0)),
                exports=dict(entry.exports or {}),
                note=str(entry.note or (entry.settings or {}).get("note", "")),
                specimen_id=entry.shot.specimen_id,
                material=entry.shot.material,
                operator=entry.shot.operator,
                date_utc=entry.shot.date_utc,
                safety=str((entry.settings or {}).get("safety", "")),
                check=_check_lines(entry.settings or {}),
            )
        )
    if not project.iterations:
        content.notes.append("The project has no shots yet.")
    return content
