"""Rendering a :class:`~hrt_gui.report.content.ReportContent` as HTML, PDF and CSV files.

The HTML is one self-contained file (inline CSS and SVG, no scripts, no external
resources) so it can be mailed, archived or printed from any browser; the PDF
(:mod:`hrt_gui.report.pdf`) shows the same blocks (:mod:`hrt_gui.report.document`) on
numbered A4 pages. The CSV files carry the same numbers for a spreadsheet: the shot
table, the model table and one file of curves per shot.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable
from datetime import datetime
from html import escape
from pathlib import Path

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_write_bytes, atomic_write_text
from hrt_gui.report.content import ReportContent
from hrt_gui.report.document import Figure, Heading, Paragraph, Table, report_blocks
from hrt_gui.report.svg import render_chart

#: Report file types by suffix.
REPORT_SUFFIXES = {".html": "html", ".htm": "html", ".pdf": "pdf"}

_CSS = """
body { font-family: sans-serif; margin: 2em; color: #222; max-width: 1000px; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { border: 1px solid #bbb; padding: 3px 8px; text-align: right; }
th { background: #f0f0f0; } td.text, th.text { text-align: left; }
p.note { color: #555; font-size: 0.9em; }
"""


def _table(table: Table) -> str:
    cells = ["<table><tr>"]
    for number, name in enumerate(table.header):
        cls = ' class="text"' if number < table.text_columns else ""
        cells.append(f"<th{cls}>{escape(name)}</th>")
    cells.append("</tr>")
    for row in table.rows:
        cells.append("<tr>")
        for number, value in enumerate(row):
            cls = ' class="text"' if number < table.text_columns else ""
            cells.append(f"<td{cls}>{escape(value)}</td>")
        cells.append("</tr>")
    cells.append("</table>")
    return "".join(cells)


def _block(block: Heading | Paragraph | Table | Figure) -> str:
    if isinstance(block, Heading):
        return f"<h{block.level}>{escape(block.text)}</h{block.level}>"
    if isinstance(block, Paragraph):
        cls = " class='note'" if block.note else ""
        lead = f"<b>{escape(block.lead)}</b> " if block.lead else ""
        return f"<p{cls}>{lead}{escape(block.text)}</p>"
    if isinstance(block, Table):
        return _table(block)
    return render_chart(block.chart)


def render_html(content: ReportContent, *, generated_utc: datetime | None = None) -> str:
    """The report as one self-contained HTML page."""
    document = report_blocks(content, generated_utc=generated_utc)
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>{escape(document.title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{escape(document.title)}</h1><p class='note'>{escape(document.generated)}</p>",
    ]
    parts.extend(_block(block) for block in document.blocks)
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


def report_format(path: str | Path) -> str:
    """``"html"`` or ``"pdf"``, from the suffix of a report file.

    Raises
    ------
    InputError
        Any other suffix (the message names the ones that work).
    """
    kind = REPORT_SUFFIXES.get(Path(path).suffix.lower())
    if kind is None:
        raise InputError("a report is HTML or PDF: name it .html or .pdf", path)
    return kind


def write_report(
    content: ReportContent,
    path: str | Path,
    *,
    csv_dir: str | Path | None = None,
    overwrite: bool = False,
) -> list[Path]:
    """Write the report as HTML or PDF (and, with ``csv_dir``, its CSV files) atomically.

    The format follows the suffix of ``path``: ``.html``/``.htm`` or ``.pdf``
    (:data:`REPORT_SUFFIXES`).

    Returns
    -------
    list of Path
        Every file written.

    Raises
    ------
    InputError
        Another suffix, or a target that exists without ``overwrite``.
    WriteError
        The file could not be written (the previous one is unchanged).
    """
    path = Path(path)
    kind = report_format(path)
    written = [path]
    if kind == "pdf":
        from hrt_gui.report.pdf import render_pdf

        atomic_write_bytes(path, render_pdf(content), overwrite=overwrite)
    else:
        atomic_write_text(path, render_html(content), overwrite=overwrite)
    if csv_dir is not None:
        folder = Path(csv_dir)
        folder.mkdir(parents=True, exist_ok=True)
        for name, text in csv_files(content).items():
            target = folder / name
            atomic_write_text(target, text, overwrite=overwrite)
            written.append(target)
    return written
