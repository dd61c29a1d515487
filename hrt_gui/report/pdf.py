"""The report as a PDF file: a small PDF 1.4 writer without Qt or a plotting library.

The ``hrt report`` command runs without Qt and the report must not depend on
matplotlib, so the PDF is written here directly. It draws the same blocks as the HTML
report (:func:`hrt_gui.report.document.report_blocks`) on numbered A4 pages:

* **Fonts.** The standard fonts every PDF reader has (no font is embedded):
  Helvetica and Helvetica-Bold with WinAnsi encoding for Latin text, Symbol for Greek
  letters (ω₂, ζ₂₀, σ) and signs like √ and →. Subscript and superscript characters
  (``₂``, ``ᵥ``, ``ⁿ``) are drawn as smaller lowered or raised text. A character none
  of these fonts has is drawn as ``?``. Widths come from the fonts' AFM metrics
  (:mod:`hrt_gui.report.pdf_fonts`), so text wraps and aligns as the reader shows it.
* **Flow.** Headings, paragraphs (wrapped at word boundaries), tables (column widths
  from their contents; a table too wide for the page gets smaller type and wrapped
  cells; the header repeats after a page break) and charts go down the page; a block
  that does not fit starts a new page. Every page carries the title and "page i of n".
* **Charts** are vector paths of the layout the SVG charts use
  (:func:`hrt_gui.report.chart.layout_chart`), scaled to the text width.

The file is plain PDF 1.4: a catalog, one page tree, three font dictionaries, an info
dictionary, one page and one Flate-compressed content stream per page, and a
cross-reference table with the byte offset of every object.
"""

from __future__ import annotations

import unicodedata
import zlib
from dataclasses import dataclass
from datetime import UTC, datetime

from hrt_gui.report.chart import (
    BAND_COLOUR,
    DASH,
    FRAME_COLOUR,
    GRID_COLOUR,
    ChartLayout,
    Label,
    layout_chart,
)
from hrt_gui.report.content import ReportContent
from hrt_gui.report.document import Figure, Heading, Paragraph, Table, report_blocks
from hrt_gui.report.pdf_fonts import HELVETICA_BOLD_WIDTHS, HELVETICA_WIDTHS, SYMBOL_GLYPHS

#: A4 in points (1/72 inch).
PAGE_WIDTH, PAGE_HEIGHT = 595.28, 841.89
MARGIN_X, MARGIN_TOP, MARGIN_BOTTOM = 50.0, 56.0, 56.0
CONTENT_WIDTH = PAGE_WIDTH - 2 * MARGIN_X
#: Type sizes, points.
TITLE_SIZE, HEADING_SIZE, SHOT_SIZE, BODY_SIZE, NOTE_SIZE = 16.0, 12.0, 10.5, 9.5, 8.5
FOOTER_SIZE = 7.5
#: Room a shot's heading needs below it: its notes and first chart stay with it.
SHOT_KEEP = 250.0
TABLE_SIZE, TABLE_MIN_SIZE = 8.0, 6.0
#: Sub- and superscripts: size relative to the text and shift of the baseline.
SCRIPT_SCALE, SUB_RISE, SUPER_RISE = 0.7, -0.22, 0.38
LINE_SPACING = 1.3
CELL_PAD = 3.0
TEXT_COLOUR, NOTE_COLOUR = "#222222", "#555555"
TABLE_RULE, TABLE_HEAD_FILL = "#bbbbbb", "#f0f0f0"
_FONTS = {"F1": "Helvetica", "F2": "Helvetica-Bold", "F3": "Symbol"}
_SYMBOL_WIDTHS = dict(SYMBOL_GLYPHS.values())


# -- text ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Run:
    """Consecutive characters in one font and script position."""

    font: str
    codes: bytes
    script: int  # 0 normal, -1 subscript, +1 superscript


def _glyph(char: str, bold: bool) -> tuple[str, int]:
    """(font key, code) of one character; ``?`` for one no standard font has."""
    latin = "F2" if bold else "F1"
    try:
        code = char.encode("cp1252")[0] if len(char) == 1 else -1
    except UnicodeEncodeError:
        code = -1
    widths = HELVETICA_BOLD_WIDTHS if bold else HELVETICA_WIDTHS
    if 32 <= code <= 255 and widths[code - 32] > 0:
        return latin, code
    if char in SYMBOL_GLYPHS:
        return "F3", SYMBOL_GLYPHS[char][0]
    if char in "\t\n\r\u00a0\u2009\u202f":
        return latin, 32
    return latin, ord("?")


def _script(char: str) -> tuple[str, int]:
    """A sub- or superscript character as (its base character, -1 or +1); else (char, 0)."""
    try:
        char.encode("cp1252")  # ², ³ and ¹ are glyphs of their own in WinAnsi
        return char, 0
    except UnicodeEncodeError:
        pass
    kind, _, base = unicodedata.decomposition(char).partition(" ")
    if kind in ("<sub>", "<super>") and base:
        return chr(int(base.split()[0], 16)), -1 if kind == "<sub>" else 1
    return char, 0


def text_runs(text: str, bold: bool = False) -> list[_Run]:
    """``text`` split into runs of one font and script position (module docstring)."""
    runs: list[_Run] = []
    for char in text:
        base, script = _script(char)
        font, code = _glyph(base, bold)
        if runs and runs[-1].font == font and runs[-1].script == script:
            last = runs[-1]
            runs[-1] = _Run(font, last.codes + bytes([code]), script)
        else:
            runs.append(_Run(font, bytes([code]), script))
    return runs


def _code_width(font: str, code: int) -> float:
    if font == "F3":
        return _SYMBOL_WIDTHS.get(code, 500)
    widths = HELVETICA_BOLD_WIDTHS if font == "F2" else HELVETICA_WIDTHS
    return widths[code - 32] if 32 <= code <= 255 else 0


def text_width(text: str, size: float, bold: bool = False) -> float:
    """Width of ``text`` in points as a PDF reader sets it at ``size``."""
    total = 0.0
    for run in text_runs(text, bold):
        scale = SCRIPT_SCALE if run.script else 1.0
        total += sum(_code_width(run.font, c) for c in run.codes) * scale
    return total * size / 1000.0


def _pdf_string(codes: bytes) -> str:
    out = []
    for code in codes:
        char = chr(code)
        if char in "()\\":
            out.append("\\" + char)
        elif 32 <= code < 127:
            out.append(char)
        else:
            out.append(f"\\{code:03o}")
    return "(" + "".join(out) + ")"


def _colour(hex_colour: str, op: str) -> str:
    value = hex_colour.lstrip("#")
    r, g, b = (int(value[i : i + 2], 16) / 255 for i in (0, 2, 4))
    return f"{r:.3f} {g:.3f} {b:.3f} {op}"


def _text_ops(
    x: float,
    y: float,
    text: str,
    size: float,
    *,
    bold: bool = False,
    colour: str = TEXT_COLOUR,
    rotated: bool = False,
) -> str:
    """Operators that set ``text`` with its baseline starting at ``(x, y)``."""
    matrix = f"0 1 -1 0 {x:.2f} {y:.2f}" if rotated else f"1 0 0 1 {x:.2f} {y:.2f}"
    ops = ["BT", _colour(colour, "rg"), f"{matrix} Tm"]
    for run in text_runs(text, bold):
        run_size = size * (SCRIPT_SCALE if run.script else 1.0)
        rise = size * (SUB_RISE if run.script < 0 else SUPER_RISE if run.script > 0 else 0.0)
        ops.append(f"/{run.font} {run_size:.2f} Tf {rise:.2f} Ts {_pdf_string(run.codes)} Tj")
    ops.append("ET")
    return " ".join(ops)


def wrap(text: str, width: float, size: float, bold: bool = False) -> list[str]:
    """``text`` broken into lines no wider than ``width`` (words longer than that split)."""
    lines: list[str] = []
    current = ""
    for word in text.split():
        while text_width(word, size, bold) > width and len(word) > 1:
            cut = len(word) - 1
            while cut > 1 and text_width(word[:cut], size, bold) > width:
                cut -= 1
            if current:
                lines.append(current)
                current = ""
            lines.append(word[:cut])
            word = word[cut:]
        candidate = f"{current} {word}" if current else word
        if current and text_width(candidate, size, bold) > width:
            lines.append(current)
            current = word
        else:
            current = candidate
    if current or not lines:
        lines.append(current)
    return lines


# -- page flow -------------------------------------------------------------------------------
class _Pages:
    """Blocks placed down A4 pages; a block that does not fit starts the next page."""

    def __init__(self) -> None:
        self.pages: list[list[str]] = []
        self.y = 0.0
        self.new_page()

    def new_page(self) -> None:
        self.pages.append([])
        self.y = PAGE_HEIGHT - MARGIN_TOP

    def need(self, height: float) -> bool:
        """Start a new page unless ``height`` fits below the cursor; True if it did."""
        if self.y - height < MARGIN_BOTTOM and self.y < PAGE_HEIGHT - MARGIN_TOP:
            self.new_page()
            return True
        return False

    def add(self, ops: str) -> None:
        self.pages[-1].append(ops)

    def space(self, height: float) -> None:
        if self.y < PAGE_HEIGHT - MARGIN_TOP:  # no gap at the top of a page
            self.y -= height

    # -- blocks --------------------------------------------------------------------------
    def heading(self, text: str, size: float, keep: float = 4 * BODY_SIZE) -> None:
        self.space(size * 0.9)
        lines = wrap(text, CONTENT_WIDTH, size, bold=True)
        # Keep a heading with ``keep`` points of what follows it.
        self.need(len(lines) * size * LINE_SPACING + keep)
        for line in lines:
            self.y -= size
            self.add(_text_ops(MARGIN_X, self.y, line, size, bold=True))
            self.y -= size * (LINE_SPACING - 1)
        self.y -= size * 0.3

    def paragraph(self, block: Paragraph) -> None:
        size = NOTE_SIZE if block.note else BODY_SIZE
        colour = NOTE_COLOUR if block.note else TEXT_COLOUR
        lead_width = text_width(block.lead + " ", size, bold=True) if block.lead else 0.0
        # The bold lead stands at the start of the first line; the text wraps after it.
        first = wrap(block.text, CONTENT_WIDTH - lead_width, size)
        rest = " ".join(first[1:])
        lines = [first[0], *(wrap(rest, CONTENT_WIDTH, size) if rest else [])]
        self.space(size * 0.4)
        for number, line in enumerate(lines):
            self.need(size * LINE_SPACING)
            self.y -= size
            x = MARGIN_X
            if number == 0 and block.lead:
                self.add(_text_ops(x, self.y, block.lead, size, bold=True, colour=colour))
                x += lead_width
            self.add(_text_ops(x, self.y, line, size, colour=colour))
            self.y -= size * (LINE_SPACING - 1)
        self.y -= size * 0.4

    def table(self, table: Table) -> None:
        size, widths = _column_widths(table)
        line = size * LINE_SPACING
        self.space(4.0)

        def cells(row: list[str], bold: bool) -> list[list[str]]:
            return [
                wrap(cell, w - 2 * CELL_PAD, size, bold)
                for cell, w in zip(row, widths, strict=False)
            ]

        def draw(row: list[str], bold: bool, fill: str | None) -> None:
            wrapped = cells(row, bold)
            height = max(len(c) for c in wrapped) * line + 2 * CELL_PAD - (line - size)
            top = self.y
            x = MARGIN_X
            ops = [f"0.5 w {_colour(TABLE_RULE, 'RG')}"]
            for column, (lines, w) in enumerate(zip(wrapped, widths, strict=False)):
                if fill is not None:
                    ops.append(f"{_colour(fill, 'rg')} {x:.2f} {top - height:.2f} {w:.2f} "
                               f"{height:.2f} re f")  # fmt: skip
                ops.append(f"{x:.2f} {top - height:.2f} {w:.2f} {height:.2f} re S")
                baseline = top - CELL_PAD - size * 0.8
                for text in lines:
                    if column < table.text_columns:
                        tx = x + CELL_PAD
                    else:
                        tx = x + w - CELL_PAD - text_width(text, size, bold)
                    ops.append(_text_ops(tx, baseline, text, size, bold=bold))
                    baseline -= line
                x += w
            self.add(" ".join(ops))
            self.y -= height

        def row_height(row: list[str], bold: bool) -> float:
            return max(len(c) for c in cells(row, bold)) * line + 2 * CELL_PAD - (line - size)

        header_height = row_height(table.header, True)
        first = table.rows[0] if table.rows else table.header
        self.need(header_height + row_height(first, False))
        draw(table.header, True, TABLE_HEAD_FILL)
        for row in table.rows:
            if self.need(row_height(row, False)):
                draw(table.header, True, TABLE_HEAD_FILL)  # the header again on a new page
            draw(row, False, None)
        self.y -= 6.0

    def figure(self, layout: ChartLayout) -> None:
        scale = CONTENT_WIDTH / layout.width
        self.space(6.0)
        self.need(layout.height * scale)
        self.add(_chart_ops(layout, MARGIN_X, self.y, scale))
        self.y -= layout.height * scale


def _column_widths(table: Table) -> tuple[float, list[float]]:
    """Type size and column widths (points) so the table fits the text width."""
    size = TABLE_SIZE
    while True:
        pad = 2 * CELL_PAD + 0.5
        body = [0.0] * len(table.header)
        for row in table.rows:
            for column, cell in enumerate(row[: len(body)]):
                body[column] = max(body[column], text_width(cell, size) + pad)
        head_full = [text_width(h, size, True) + pad for h in table.header]
        head_word = [
            max((text_width(w, size, True) for w in h.split()), default=0.0) + pad
            for h in table.header
        ]
        widths = [max(b, w) for b, w in zip(body, head_word, strict=True)]
        if sum(widths) <= CONTENT_WIDTH or size <= TABLE_MIN_SIZE:
            break
        size = max(TABLE_MIN_SIZE, size - 0.5)
    if sum(widths) > CONTENT_WIDTH:
        # Still too wide at the smallest type: every column shrinks, its cells wrap.
        factor = CONTENT_WIDTH / sum(widths)
        return size, [w * factor for w in widths]
    # Room to spare: headers that would wrap get it first (fewer header lines).
    spare = CONTENT_WIDTH - sum(widths)
    for column, (width, full) in enumerate(zip(widths, head_full, strict=True)):
        extra = min(max(full - width, 0.0), spare)
        widths[column] += extra
        spare -= extra
    return size, widths


def _chart_ops(layout: ChartLayout, x0: float, y_top: float, scale: float) -> str:
    """A chart layout as vector paths and text, its top-left corner at ``(x0, y_top)``."""

    def px(x: float) -> float:
        return x0 + x * scale

    def py(y: float) -> float:
        return y_top - y * scale

    ops: list[str] = []

    def label(item: Label) -> None:
        size = item.size * scale
        width = text_width(item.text, size, item.bold)
        shift = {"start": 0.0, "middle": width / 2, "end": width}[item.anchor]
        if item.rotated:
            ops.append(_text_ops(px(item.x), py(item.y) - shift, item.text, size, rotated=True))
        else:
            x, y = px(item.x) - shift, py(item.y)
            ops.append(_text_ops(x, y, item.text, size, bold=item.bold))

    def rect(x: float, y: float, w: float, h: float) -> str:
        return f"{px(x):.2f} {py(y + h):.2f} {w * scale:.2f} {h * scale:.2f} re"

    plot = layout.plot
    label(layout.title)
    if layout.band is not None:
        band = layout.band
        ops.append(
            f"{_colour(BAND_COLOUR, 'rg')} {rect(band.x, band.y, band.width, band.height)} f"
        )
    ops.append(
        f"0.75 w {_colour(FRAME_COLOUR, 'RG')} {rect(plot.x, plot.y, plot.width, plot.height)} S"
    )
    ops.append(f"0.5 w {_colour(GRID_COLOUR, 'RG')}")
    for x in layout.grid_x:
        ops.append(f"{px(x):.2f} {py(plot.y):.2f} m {px(x):.2f} {py(plot.y + plot.height):.2f} l S")
    for y in layout.grid_y:
        ops.append(f"{px(plot.x):.2f} {py(y):.2f} m {px(plot.x + plot.width):.2f} {py(y):.2f} l S")
    for item in layout.labels:
        label(item)
    dash = f"[{DASH[0] * scale:.2f} {DASH[1] * scale:.2f}] 0 d"
    for curve in layout.curves:
        if len(curve.points) < 2:
            continue
        path = [f"{px(curve.points[0, 0]):.2f} {py(curve.points[0, 1]):.2f} m"]
        path += [f"{px(a):.2f} {py(b):.2f} l" for a, b in curve.points[1:]]
        style = dash if curve.dashed else "[] 0 d"
        ops.append(f"{1.3 * scale:.2f} w 1 J 1 j {style} {_colour(curve.colour, 'RG')}")
        ops.append(" ".join(path) + " S")
    for entry in layout.legend:
        if entry.kind == "band":
            ops.append(f"{_colour(entry.colour, 'rg')} {rect(entry.x, entry.y - 8, 18, 10)} f")
        else:
            style = dash if entry.dashed else "[] 0 d"
            ops.append(
                f"{2 * scale:.2f} w 0 J {style} {_colour(entry.colour, 'RG')} {px(entry.x):.2f}"
                f" {py(entry.y - 3):.2f} m {px(entry.x + 18):.2f} {py(entry.y - 3):.2f} l S"
            )
        label(Label(entry.x + 24, entry.y, entry.label))
    return "q " + "\n".join(ops) + " [] 0 d Q"


# -- file ------------------------------------------------------------------------------------
def _pdf_text_string(text: str) -> str:
    """A text string of the info dictionary (UTF-16BE with byte-order mark, hex)."""
    return "<FEFF" + text.encode("utf-16-be").hex().upper() + ">"


def pdf_bytes(pages: list[str], *, title: str, created: datetime) -> bytes:
    """A PDF 1.4 file of A4 pages from their content streams (module docstring)."""
    n_fixed = 3 + len(_FONTS)  # catalog, page tree, fonts, info
    page_ids = [n_fixed + 1 + 2 * i for i in range(len(pages))]
    objects: list[bytes] = [
        b"<< /Type /Catalog /Pages 2 0 R >>",
        (f"<< /Type /Pages /Kids [{' '.join(f'{i} 0 R' for i in page_ids)}]"
         f" /Count {len(pages)} >>").encode(),
    ]  # fmt: skip
    for name in _FONTS.values():
        encoding = "" if name == "Symbol" else " /Encoding /WinAnsiEncoding"
        objects.append(f"<< /Type /Font /Subtype /Type1 /BaseFont /{name}{encoding} >>".encode())
    stamp = created.astimezone(UTC).strftime("D:%Y%m%d%H%M%SZ")
    objects.append(
        f"<< /Title {_pdf_text_string(title)} /Producer (hrt_gui)"
        f" /CreationDate ({stamp}) >>".encode()
    )
    fonts = " ".join(f"/{key} {3 + i} 0 R" for i, key in enumerate(_FONTS))
    for number, content in enumerate(pages):
        data = zlib.compress(content.encode("latin-1"), 9)
        objects.append(
            (f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {PAGE_WIDTH} {PAGE_HEIGHT}]"
             f" /Resources << /Font << {fonts} >> >> /Contents {page_ids[number] + 1} 0 R >>"
             ).encode()
        )  # fmt: skip
        objects.append(
            f"<< /Length {len(data)} /Filter /FlateDecode >>\nstream\n".encode()
            + data
            + b"\nendstream"
        )
    out = bytearray(b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n")
    offsets = []
    for number, body in enumerate(objects, 1):
        offsets.append(len(out))
        out += f"{number} 0 obj\n".encode() + body + b"\nendobj\n"
    xref = len(out)
    out += f"xref\n0 {len(objects) + 1}\n0000000000 65535 f \n".encode()
    out += b"".join(f"{offset:010d} 00000 n \n".encode() for offset in offsets)
    out += (
        f"trailer\n<< /Size {len(objects) + 1} /Root 1 0 R /Info {n_fixed} 0 R >>\n"
        f"startxref\n{xref}\n%%EOF\n"
    ).encode()
    return bytes(out)


def render_pdf(content: ReportContent, *, generated_utc: datetime | None = None) -> bytes:
    """The report as the bytes of a PDF file (A4 pages, numbered)."""
    created = generated_utc or datetime.now(UTC)
    document = report_blocks(content, generated_utc=created)
    flow = _Pages()
    flow.heading(document.title, TITLE_SIZE)
    flow.paragraph(Paragraph(document.generated))
    for block in document.blocks:
        if isinstance(block, Heading) and block.level == 3:
            flow.heading(block.text, SHOT_SIZE, keep=SHOT_KEEP)
        elif isinstance(block, Heading):
            flow.heading(block.text, TITLE_SIZE if block.level == 1 else HEADING_SIZE)
        elif isinstance(block, Paragraph):
            flow.paragraph(block)
        elif isinstance(block, Table):
            flow.table(block)
        elif isinstance(block, Figure):
            flow.figure(layout_chart(block.chart))
    total = len(flow.pages)
    streams = []
    for number, ops in enumerate(flow.pages, 1):
        footer_y = MARGIN_BOTTOM / 2
        page_text = f"page {number} of {total}"
        ops.append(_text_ops(MARGIN_X, footer_y, document.title, FOOTER_SIZE, colour=NOTE_COLOUR))
        right = PAGE_WIDTH - MARGIN_X - text_width(page_text, FOOTER_SIZE)
        ops.append(_text_ops(right, footer_y, page_text, FOOTER_SIZE, colour=NOTE_COLOUR))
        streams.append("\n".join(ops))
    return pdf_bytes(streams, title=document.title, created=created)
