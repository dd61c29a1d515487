"""Rendering a :class:`~hrt_gui.report.content.ReportContent` as HTML and as CSV files.

The HTML is one self-contained file (inline CSS and SVG, no scripts, no external
resources) so it can be mailed, archived or printed to PDF from any browser. The CSV
files carry the same numbers for a spreadsheet: the shot table, the model table and
one file of curves per shot.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable
from datetime import UTC, datetime
from html import escape
from pathlib import Path

import numpy as np

from hrt_gui.io.atomic import atomic_write_text
from hrt_gui.report.content import Quantity, ReportContent, ShotTraces
from hrt_gui.report.svg import Chart, Series, render_chart

#: Margin around the test in the per-shot charts, s (the test itself lasts 1–10 ms).
ZOOM_MARGIN_S = 5e-3

_CSS = """
body { font-family: sans-serif; margin: 2em; color: #222; max-width: 1000px; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { border: 1px solid #bbb; padding: 3px 8px; text-align: right; }
th { background: #f0f0f0; } td.text, th.text { text-align: left; }
p.note { color: #555; font-size: 0.9em; }
"""


def _number(value: float | None, digits: int = 4) -> str:
    if value is None or not np.isfinite(value):
        return "–"
    return f"{value:.{digits}g}"


def _table(header: Iterable[str], rows: Iterable[Iterable[str]], text_columns: int = 1) -> str:
    cells = ["<table><tr>"]
    for number, name in enumerate(header):
        cls = ' class="text"' if number < text_columns else ""
        cells.append(f"<th{cls}>{escape(name)}</th>")
    cells.append("</tr>")
    for row in rows:
        cells.append("<tr>")
        for number, value in enumerate(row):
            cls = ' class="text"' if number < text_columns else ""
            cells.append(f"<td{cls}>{escape(value)}</td>")
        cells.append("</tr>")
    cells.append("</table>")
    return "".join(cells)


def _quantity_rows(quantities: list[Quantity]) -> list[list[str]]:
    return [
        [q.label, _number(q.value, 5), "" if q.sigma is None else _number(q.sigma, 2), q.unit]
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


def render_html(content: ReportContent, *, generated_utc: datetime | None = None) -> str:
    """The report as one self-contained HTML page."""
    when = (generated_utc or datetime.now(UTC)).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>{escape(content.title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{escape(content.title)}</h1><p class='note'>generated {when} by hrt_gui</p>",
    ]
    parts.extend(f"<p class='note'>{escape(note)}</p>" for note in content.notes)
    if content.machine:
        parts.append("<h2>Machine (datasheet)</h2>")
        parts.append(_table(["quantity", "value", "±1σ", "unit"], _quantity_rows(content.machine)))
    if content.model:
        parts.append("<h2>Identified model</h2>")
        parts.append(_table(["parameter", "value", "±1σ", "unit"], _quantity_rows(content.model)))
    if content.fits:
        parts.append("<h2>Fit figures (normalised RMS fit)</h2>")
        rows = [
            [name, _number(overall, 3), ", ".join(f"{v:.1f}" for v in per_record)]
            for name, overall, per_record in content.fits
        ]
        parts.append(_table(["step", "fit (%)", "per record (%)"], rows))
    if content.shots:
        parts.append("<h2>Shots</h2>")
        parts.append(
            "<p class='note'>e over the test: from the hit (force above "
            f"{content.threshold_N / 1e3:g} kN) to the break. eq. 35 as written: every sample "
            "above the threshold, including the load cell's ringing after the break. Velocity "
            f"from position, zero-phase Butterworth at {content.velocity_cutoff_Hz:g} Hz.</p>"
        )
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
                    _number(shot.target_velocity_m_s),
                    _number(shot.e_max_test_m_s),
                    relative,
                    _number(shot.e_mean_test_m_s),
                    _number(shot.e_max_eq35_m_s),
                    _number(shot.e_mean_eq35_m_s),
                    _number(shot.drive_peak_V),
                ]
            )
        header = [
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
        parts.append(_table(header, rows, text_columns=6))
        for number in range(len(content.shots)):
            for chart in shot_charts(content, number):
                parts.append(render_chart(chart))
    parts.append("</body></html>")
    return "\n".join(parts)


def _csv_text(header: list[str], rows: Iterable[Iterable[object]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in row])
    return buffer.getvalue()


def csv_files(content: ReportContent) -> dict[str, str]:
    """File name → CSV text of the shot table, the model and each shot's curves."""
    files = {
        "shots.csv": _csv_text(
            [
                "shot",
                "method",
                "specimen_id",
                "material",
                "operator",
                "date_utc",
                "target_velocity_m_s",
                "e_max_test_m_s",
                "e_mean_test_m_s",
                "e_max_eq35_m_s",
                "e_mean_eq35_m_s",
                "hit_s",
                "break_s",
                "drive_peak_V",
            ],
            (
                [
                    s.index,
                    s.method,
                    s.specimen_id,
                    s.material,
                    s.operator,
                    s.date_utc,
                    s.target_velocity_m_s,
                    s.e_max_test_m_s,
                    s.e_mean_test_m_s,
                    s.e_max_eq35_m_s,
                    s.e_mean_eq35_m_s,
                    s.hit_s,
                    s.break_s,
                    s.drive_peak_V,
                ]
                for s in content.shots
            ),
        ),
        "model.csv": _csv_text(
            ["parameter", "value", "sigma", "unit"],
            ([q.key, q.value, q.sigma, q.unit] for q in content.machine + content.model),
        ),
    }
    for traces in content.traces:
        files[f"shot_{traces.index:03d}_drive.csv"] = _csv_text(
            ["time_s", "drive_V"],
            zip(map(float, traces.time_s), map(float, traces.drive_V), strict=True),
        )
        if traces.record_time_s is not None:
            files[f"shot_{traces.index:03d}_record.csv"] = _csv_text(
                ["time_s", "velocity_m_s", "force_N"],
                zip(
                    map(float, traces.record_time_s),
                    map(float, traces.velocity_m_s),
                    map(float, traces.force_N),
                    strict=True,
                ),
            )
    return files


def write_report(
    content: ReportContent,
    path: str | Path,
    *,
    csv_dir: str | Path | None = None,
    overwrite: bool = False,
) -> list[Path]:
    """Write the HTML report (and, with ``csv_dir``, its CSV files) atomically.

    Returns
    -------
    list of Path
        Every file written.
    """
    path = Path(path)
    written = [path]
    atomic_write_text(path, render_html(content), overwrite=overwrite)
    if csv_dir is not None:
        folder = Path(csv_dir)
        folder.mkdir(parents=True, exist_ok=True)
        for name, text in csv_files(content).items():
            target = folder / name
            atomic_write_text(target, text, overwrite=overwrite)
            written.append(target)
    return written
