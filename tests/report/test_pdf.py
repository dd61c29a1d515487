"""The PDF report: a valid file (checked by an independent reader below), the HTML's
content as text, Greek and subscripts in the Symbol font, page breaks and the command."""

from __future__ import annotations

import re
import zlib
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.io.project import IterationEntry, Project, save_project
from hrt_gui.report import build_report, render_html, render_pdf
from hrt_gui.report.chart import Chart, Series, layout_chart
from hrt_gui.report.document import Table, report_blocks, shot_table
from hrt_gui.report.pdf import (
    CELL_PAD,
    CONTENT_WIDTH,
    PAGE_HEIGHT,
    PAGE_WIDTH,
    TABLE_MIN_SIZE,
    _column_widths,
    text_runs,
    text_width,
    wrap,
)
from hrt_gui.report.svg import render_chart

WHEN = datetime(2026, 12, 17, 8, 0, tzinfo=UTC)


# -- an independent reader of what the writer promises (PDF 1.4, ISO 32000-1 §7.5) ----------
def parse_pdf(data: bytes) -> dict:
    """Objects, pages and decoded page text of a PDF whose xref table is exact.

    Checks the header, ``%%EOF``, that ``startxref`` points at the xref table, that every
    xref offset points at ``N 0 obj`` of its own number, and that the page tree lists
    every page object. Returns ``{"objects", "pages", "text"}`` with the text of each page
    (the string operands of ``Tj``, octal escapes decoded as WinAnsi/Symbol codes).
    """
    assert data.startswith(b"%PDF-1.4\n")
    assert data.rstrip().endswith(b"%%EOF")
    start = int(re.search(rb"startxref\s+(\d+)\s+%%EOF\s*$", data).group(1))
    assert data[start : start + 4] == b"xref"
    head = re.match(rb"xref\n0 (\d+)\n", data[start:])
    count = int(head.group(1))
    entries = data[start + head.end() : start + head.end() + 20 * count]
    objects = {}
    for number in range(1, count):
        line = entries[20 * number : 20 * number + 20]
        offset, _, kind = line.split()[:3]
        assert kind == b"n"
        offset = int(offset)
        assert data[offset:].startswith(f"{number} 0 obj".encode()), number
        end = data.index(b"endobj", offset)
        objects[number] = data[offset:end]
    trailer = data[data.index(b"trailer", start) :]
    assert f"/Size {count}".encode() in trailer
    root = int(re.search(rb"/Root (\d+) 0 R", trailer).group(1))
    pages_ref = int(re.search(rb"/Pages (\d+) 0 R", objects[root]).group(1))
    kids = [int(k) for k in re.findall(rb"(\d+) 0 R", objects[pages_ref].split(b"/Kids")[1])]
    assert f"/Count {len(kids)}".encode() in objects[pages_ref]
    texts = []
    for kid in kids:
        page = objects[kid]
        assert b"/Type /Page" in page and b"/MediaBox [0 0 595.28 841.89]" in page
        content = objects[int(re.search(rb"/Contents (\d+) 0 R", page).group(1))]
        length = int(re.search(rb"/Length (\d+)", content).group(1))
        body = content[content.index(b"stream\n") + 7 :]
        stream = zlib.decompress(body[:length]).decode("latin-1")
        assert body[length:].lstrip().startswith(b"endstream")
        texts.append(_shown_text(stream))
    return {"objects": objects, "pages": kids, "text": texts}


def _shown_text(stream: str) -> str:
    """The text a page shows: its ``Tj`` strings, one ``BT … ET`` block per line."""
    lines = []
    for block in re.findall(r"BT(.*?)ET", stream, re.S):
        parts = re.findall(r"\(((?:\\.|[^\\)])*)\) Tj", block)
        decoded = [
            re.sub(r"\\([0-7]{3}|.)", lambda m: _unescape(m.group(1)), part) for part in parts
        ]
        lines.append("".join(decoded))
    return "\n".join(lines)


def _unescape(escape: str) -> str:
    return bytes([int(escape, 8)]).decode("cp1252") if len(escape) == 3 else escape


# -- tests ------------------------------------------------------------------------------------
def test_pdf_parses_and_carries_the_shot_tables_numbers(project: Project) -> None:
    content = build_report(project, title="demo")
    parsed = parse_pdf(render_pdf(content, generated_utc=WHEN))
    text = "\n".join(parsed["text"])
    # Every number of the shot table, formatted as the HTML formats it.
    for row in shot_table(content).rows:
        for cell in row:
            if cell:
                assert cell in text, cell
    for heading in ("Machine (datasheet)", "Identified model", "Fit figures", "Shots"):
        assert heading in text
    # Every page numbered "page i of n".
    n = len(parsed["pages"])
    assert n >= 2
    for number, page in enumerate(parsed["text"], 1):
        assert f"page {number} of {n}" in page


def test_pdf_shows_every_block_of_the_html(project: Project) -> None:
    content = build_report(project, title="demo")
    document = report_blocks(content, generated_utc=WHEN)
    html = render_html(content, generated_utc=WHEN)
    parsed = parse_pdf(render_pdf(content, generated_utc=WHEN))
    # Table cells and chart titles of the shared document, in both formats.
    tables = [b for b in document.blocks if isinstance(b, Table)]
    assert len(tables) == 4
    pdf_text = "".join(parsed["text"]).replace("\n", "")
    for table in tables:
        for cell in (c for row in table.rows for c in row if c and c.isascii()):
            assert cell in pdf_text and cell in html
    charts = [t for t in ("shot 0: velocity", "shot 1: force", "shot 1: drive")]
    for title in charts:
        assert title in pdf_text and title in html


def test_greek_letters_and_subscripts_use_the_symbol_font() -> None:
    runs = text_runs("actuator ζ₂₀ ±1σ")
    fonts = [(r.font, r.codes, r.script) for r in runs]
    # ζ is 'z' (122) and σ is 's' (115) in the Symbol font's own encoding (psyr.afm).
    assert ("F3", bytes([122]), 0) in fonts and ("F3", bytes([115]), 0) in fonts
    assert ("F1", b"20", -1) in fonts  # subscript digits: smaller, lowered Helvetica
    assert ("F1", b" \xb11", 0) in fonts  # ± is WinAnsi 0xB1
    # Widths from the AFM metrics: "H" is 722/1000 em in Helvetica (phvr8a.afm).
    assert text_width("H", 10.0) == pytest.approx(7.22)


def test_a_character_no_standard_font_has_is_a_question_mark() -> None:
    assert [(r.font, r.codes) for r in text_runs("Probe 试")] == [("F1", b"Probe ?")]


def test_a_table_too_wide_for_the_page_shrinks_and_wraps() -> None:
    header = [f"column with a long heading {i}" for i in range(13)]
    rows = [["2026-12-17T06:00:00+00:00 specimen AA6082-T6"] * 13 for _ in range(3)]
    size, widths = _column_widths(Table(header, rows, text_columns=13))
    assert size == TABLE_MIN_SIZE
    assert sum(widths) == pytest.approx(CONTENT_WIDTH)
    for cell, width in zip(rows[0], widths, strict=True):
        lines = wrap(cell, width - 2 * CELL_PAD, size)
        assert len(lines) > 1 and all(text_width(x, size) <= width - 2 * CELL_PAD for x in lines)


def test_wrap_keeps_every_word_and_the_width() -> None:
    text = "update converges up to 787 Hz; " * 12 + "x" * 200
    lines = wrap(text, 200.0, 9.0)
    assert " ".join(lines).split() != []
    assert "".join(lines).replace(" ", "") == text.replace(" ", "")
    assert all(text_width(line, 9.0) <= 200.0 + 1e-9 for line in lines)


def test_long_reports_break_pages_and_repeat_the_table_header(project: Project) -> None:
    entry = project.iterations[1]
    many = replace(
        project,
        # Enough shots that their table outgrows a page wherever it starts.
        iterations=[replace(entry, index=i, settings=dict(entry.settings)) for i in range(70)],
    )
    content = build_report(many, title="seventy shots")
    parsed = parse_pdf(render_pdf(content, generated_utc=WHEN))
    assert len(parsed["pages"]) > 20  # 3 charts per shot do not fit on one page
    with_header = [page for page in parsed["text"] if "e_mean" in page and "drive" in page]
    assert len(with_header) >= 2  # the shot table spans pages, its header on each
    for row in shot_table(content).rows:
        assert f"\n{row[0]}\n" in "\n".join(parsed["text"])


def test_chart_layout_is_shared_and_inside_the_page() -> None:
    x = np.linspace(0.0, 10.0, 5000)
    chart = Chart("c", "time (ms)", "v (m/s)", [Series(x, np.sin(x), "s")], band=(2.0, 4.0))
    layout = layout_chart(chart)
    curve = layout.curves[0].points
    assert curve.shape[0] <= 1500  # decimated
    plot = layout.plot
    assert curve[:, 0].min() >= plot.x - 1e-9 and curve[:, 0].max() <= plot.x + plot.width + 1e-9
    assert layout.band.x > plot.x and layout.legend[0].kind == "band"
    # Scaled to the PDF's text width, three charts of a shot fit on one A4 page.
    assert CONTENT_WIDTH < PAGE_WIDTH and CONTENT_WIDTH / layout.width * layout.height < (
        PAGE_HEIGHT / 4
    )
    # The SVG draws the same decimated points.
    svg = render_chart(chart)
    drawn = re.search(r'<polyline[^>]*points="([^"]*)"', svg).group(1).split()
    assert len(drawn) == curve.shape[0]
    assert drawn[0] == f"{curve[0, 0]:.1f},{curve[0, 1]:.1f}"


def test_report_command_writes_pdf_and_refuses_other_suffixes(
    project: Project,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = tmp_path / "demo.h5"
    save_project(path, project)
    out = tmp_path / "r.pdf"
    assert main(["report", str(path), "-o", str(out)]) == 0
    parsed = parse_pdf(out.read_bytes())
    assert "Shots" in "".join(parsed["text"])
    assert "report written to" in capsys.readouterr().out
    assert main(["report", str(path), "-o", str(tmp_path / "r.txt")]) == 2
    err = capsys.readouterr().err
    assert "HTML or PDF" in err and "r.txt" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r.txt").exists()


def test_check_before_the_shot_is_in_both_formats(project: Project) -> None:
    lines = ["update converges up to 787 Hz", "WARNING: drive change above the valve bandwidth"]
    entries = [
        IterationEntry(
            e.index, e.drive, e.record, {**e.settings, "safety": "safe", "check_before_shot": lines}
        )
        for e in project.iterations
    ]
    content = build_report(replace(project, iterations=entries), title="checked")
    assert content.shots[1].check == tuple(lines)
    html = render_html(content, generated_utc=WHEN)
    pdf_text = "".join(parse_pdf(render_pdf(content, generated_utc=WHEN))["text"])
    for text in ("check before the shot:", "WARNING: drive change above", "drive check:"):
        assert text in html and text in pdf_text.replace("\n", " ")
