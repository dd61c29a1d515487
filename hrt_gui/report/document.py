"""The report as a sequence of blocks (headings, notes, tables, charts), for every format.

:func:`report_blocks` turns a :class:`~hrt_gui.report.content.ReportContent` into the
headings, paragraphs, tables and charts of the report, in order, with every number
formatted; the HTML renderer (:mod:`hrt_gui.report.render`) and the PDF writer
(:mod:`hrt_gui.report.pdf`) only present these blocks, so both formats say the same.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import UTC, datetime

import numpy as np

from hrt_gui.report.chart import Chart, Series
from hrt_gui.report.content import Quantity, ReportContent, ShotTraces

#: Margin around the test in the per-shot charts, s (the test itself lasts 1–10 ms).
ZOOM_MARGIN_S = 5e-3


@dataclass(frozen=True)
class Heading:
    """A heading: level 1 (the title), 2 (a section) or 3 (one shot)."""

    text: str
    level: int = 2


@dataclass(frozen=True)
class Paragraph:
    """A paragraph; ``note`` paragraphs are explanations in smaller grey text.

    ``lead`` is a short bold phrase that starts the paragraph (e.g. ``"shot 1"``).
    """

    text: str
    note: bool = True
    lead: str = ""


@dataclass(frozen=True)
class Table:
    """A table of text cells; the first ``text_columns`` columns are left-aligned."""

    header: list[str]
    rows: list[list[str]]
    text_columns: int = 1


@dataclass(frozen=True)
class Figure:
    """One chart of a shot."""

    chart: Chart


@dataclass
class Document:
    """The report's title, when it was made and its blocks in reading order."""

    title: str
    generated: str
    blocks: list[Heading | Paragraph | Table | Figure] = field(default_factory=list)


def number(value: float | None, digits: int = 4) -> str:
    """A value with ``digits`` significant digits; ``–`` when there is none."""
    if value is None or not np.isfinite(value):
        return "–"
    return f"{value:.{digits}g}"


def _quantity_rows(quantities: list[Quantity]) -> list[list[str]]:
    return [
        [q.label, number(q.value, 5), "" if q.sigma is None else number(q.sigma, 2), q.unit]
        for q in quantities
    ]


def _zoom(traces: ShotTraces, hit_s: float | None, break_s: float | None) -> tuple[float, float]:
    if hit_s is not None and break_s is not None:
        return hit_s - ZOOM_MARGIN_S, break_s + ZOOM_MARGIN_S
    time = traces.record_time_s if traces.record_time_s is not None else traces.time_s
    return float(time[0]), float(time[-1])


def _cut(time_s: np.ndarray, values: np.ndarray, span: tuple[float, float]) -> tuple:
    keep = (time_s >= span[0]) & (time_s <= span[1])
    return time_s[keep] * 1e3, values[keep]


def shot_charts(content: ReportContent, number: int) -> list[Chart]:
    """Velocity, force and drive charts of one shot, zoomed to its test."""
    traces, row = content.traces[number], content.shots[number]
    span = _zoom(traces, row.hit_s, row.break_s)
    band = None if row.hit_s is None else (row.hit_s * 1e3, row.break_s * 1e3)
    charts = []
    if traces.velocity_m_s is not None and traces.record_time_s is not None:
        t, v = _cut(traces.record_time_s, traces.velocity_m_s, span)
        series = [Series(t, v, "measured velocity")]
        if row.target_velocity_m_s is not None:
            series.append(
                Series(t, np.full(t.size, row.target_velocity_m_s), "target", dashed=True)
            )
        charts.append(Chart(f"shot {row.index}: velocity", "time (ms)", "velocity (m/s)", series))
        t, f = _cut(traces.record_time_s, np.asarray(traces.force_N), span)
        force = [Series(t, f / 1e3, "force")]
        charts.append(Chart(f"shot {row.index}: force", "time (ms)", "force (kN)", force))
    t, d = _cut(np.asarray(traces.time_s), np.asarray(traces.drive_V), span)
    drive = [Series(t, d, "drive")]
    charts.append(Chart(f"shot {row.index}: drive", "time (ms)", "drive (V)", drive))
    for chart in charts:
        chart.band = band
    return charts


#: Columns of the shot table (the CSV's ``shots.csv`` carries the same in SI names).
SHOT_HEADER = [
    "shot",
    "method",
    "specimen",
    "material",
    "operator",
    "date (UTC)",
    "target (m/s)",
    "e_max test (m/s)",
    "e_max test (% of first)",
    "e_mean test (m/s)",
    "e_max eq. 35 (m/s)",
    "e_mean eq. 35 (m/s)",
    "drive peak (V)",
]


def shot_table(content: ReportContent) -> Table:
    """One row per shot with both error figures (``SHOT_HEADER``)."""
    first = next((s.e_max_test_m_s for s in content.shots if s.e_max_test_m_s), None)
    rows = []
    for shot in content.shots:
        relative = (
            ""
            if first is None or shot.e_max_test_m_s is None
            else f"{100 * shot.e_max_test_m_s / first:.0f}"
        )
        rows.append(
            [
                str(shot.index),
                shot.method,
                shot.specimen_id,
                shot.material,
                shot.operator,
                shot.date_utc,
                number(shot.target_velocity_m_s),
                number(shot.e_max_test_m_s),
                relative,
                number(shot.e_mean_test_m_s),
                number(shot.e_max_eq35_m_s),
                number(shot.e_mean_eq35_m_s),
                number(shot.drive_peak_V),
            ]
        )
    return Table(list(SHOT_HEADER), rows, text_columns=6)


def report_blocks(content: ReportContent, *, generated_utc: datetime | None = None) -> Document:
    """The report's blocks in reading order (module docstring)."""
    when = (generated_utc or datetime.now(UTC)).strftime("%Y-%m-%d %H:%M UTC")
    document = Document(content.title, f"generated {when} by hrt_gui")
    blocks = document.blocks
    blocks.extend(Paragraph(note) for note in content.notes)
    if content.machine:
        blocks.append(Heading("Machine (datasheet)"))
        blocks.append(Table(["quantity", "value", "±1σ", "unit"], _quantity_rows(content.machine)))
    if content.model:
        blocks.append(Heading("Identified model"))
        blocks.append(Table(["parameter", "value", "±1σ", "unit"], _quantity_rows(content.model)))
    if content.fits:
        blocks.append(Heading("Fit figures (normalised RMS fit)"))
        rows = [
            [name, number(overall, 3), ", ".join(f"{v:.1f}" for v in per_record)]
            for name, overall, per_record in content.fits
        ]
        blocks.append(Table(["step", "fit (%)", "per record (%)"], rows))
    if not content.shots:
        return document
    blocks.append(Heading("Shots"))
    blocks.append(
        Paragraph(
            "e over the test: from the hit (force above "
            f"{content.threshold_N / 1e3:g} kN) to the break. eq. 35 as written: every sample "
            "above the threshold, including the load cell's ringing after the break. Velocity "
            f"from position, zero-phase Butterworth at {content.velocity_cutoff_Hz:g} Hz."
        )
    )
    blocks.append(shot_table(content))
    for index, shot in enumerate(content.shots):
        blocks.append(Heading(f"Shot {shot.index} ({shot.method})", level=3))
        if shot.safety:
            blocks.append(Paragraph(shot.safety, lead="drive check:"))
        if shot.check:
            blocks.append(Paragraph("; ".join(shot.check), lead="check before the shot:"))
        blocks.extend(Figure(chart) for chart in shot_charts(content, index))
    return document
