"""General CSV import: the layouts controllers and spreadsheets export.

Beyond the project's own form (:mod:`hrt_gui.io.csv_records`) this reads a names row
optionally followed by a units row (or units in the names, ``"Load [kN]"``), comma,
semicolon or tab delimiters, a decimal comma, a time column or a stated sample rate,
an explicit column mapping, unit conversion to SI and sign flips. All choices live in
:class:`CsvImportOptions`; the CLI builds one from its options and the GUI's preview
dialog from its widgets, using :func:`preview` to show what will be imported.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.io.csv_records import sniff_text_file
from hrt_gui.io.mapping import Column, auto_mapping, build_record, split_name_unit
from hrt_gui.record import Record

DELIMITERS = {"comma": ",", "semicolon": ";", "tab": "\t", ",": ",", ";": ";", "\t": "\t"}


@dataclass
class CsvImportOptions:
    """How to read a CSV record.

    Attributes
    ----------
    delimiter
        ``","``, ``";"``, ``"\\t"`` (or ``"comma"``, ``"semicolon"``, ``"tab"``);
        ``None`` detects it from the names row.
    decimal
        ``"."`` or ``","``; ``None`` detects a decimal comma (only possible when the
        delimiter is not a comma).
    skip_rows
        Lines to skip before anything else (a controller's banner).
    units_row
        Whether the row after the names holds units; ``None`` detects it (a row with
        no numbers).
    encoding
        Text encoding (``"utf-8"``, ``"latin-1"``, ``"cp1252"``, ...).
    columns
        ``channel -> column name or 0-based index`` (channels ``time_s``, ``drive_V``,
        ``position_m``, ``force_N``, ``velocity_m_s``, ``acceleration_m_s2``); unmapped
        channels are guessed from the names.
    units
        ``column name -> unit`` overriding the file's units; without any, SI is assumed.
    flip
        Channels whose sign is inverted.
    time_column, sample_rate_Hz
        The time column, or a stated sample rate (then time starts at 0 s).
    """

    delimiter: str | None = None
    decimal: str | None = None
    skip_rows: int = 0
    units_row: bool | None = None
    encoding: str = "utf-8"
    comment: str = "#"
    columns: dict[str, str | int] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    flip: tuple[str, ...] = ()
    time_column: str | int | None = None
    sample_rate_Hz: float | None = None

    def __post_init__(self) -> None:
        if self.delimiter is not None:
            if self.delimiter not in DELIMITERS:
                raise InputError(
                    f"delimiter must be comma, semicolon or tab, got {self.delimiter!r}"
                )
            self.delimiter = DELIMITERS[self.delimiter]
        if self.decimal not in (None, ".", ","):
            raise InputError(f"decimal mark must be '.' or ',', got {self.decimal!r}")
        if self.delimiter == "," and self.decimal == ",":
            raise InputError("a decimal comma needs a delimiter other than comma")
        if self.skip_rows < 0:
            raise InputError("skip_rows must not be negative")
        self.flip = tuple(self.flip)


@dataclass
class CsvTable:
    """A CSV file split into cells, before mapping (what the preview shows)."""

    names: list[str]
    units: list[str]
    rows: list[list[str]]
    first_data_line: int
    delimiter: str
    decimal: str
    metadata: dict[str, str]
    mapping: dict[str, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)


def _decode(raw: bytes, encoding: str, source: str | None) -> str:
    if b"\x00" in raw:
        raise InputError("file contains NUL bytes; not a text CSV (wrong encoding?)", source)
    try:
        text = raw.decode(
            "utf-8-sig" if encoding.lower().replace("_", "-") in ("utf-8", "utf8") else encoding
        )
    except LookupError:
        raise InputError(f"unknown text encoding {encoding!r}", source) from None
    except UnicodeDecodeError as exc:
        raise InputError(
            f"not {encoding} text (byte {exc.start}); give the file's encoding"
            " (--encoding latin-1 or cp1252, or Encoding in the import dialog)",
            source,
        ) from None
    return text


def _read(path: Path) -> bytes:
    # Size and a look at head and tail first: a binary or sparse file is refused
    # before gigabytes are read.
    sniff_text_file(path)
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a file", path) from None
    except OSError as exc:
        raise InputError(f"cannot read file ({exc.strerror})", path) from None


def _detect_delimiter(line: str, decimal: str | None) -> str:
    if "\t" in line:
        return "\t"
    if ";" in line:
        return ";"
    if decimal == ",":
        raise InputError("cannot detect the delimiter (none of ; or tab with a decimal comma)")
    return ","


def _split(line: str, delimiter: str) -> list[str]:
    # csv handles quoted cells ("Load, kN"); a single line never spans records here.
    try:
        return [cell.strip() for cell in next(csv.reader([line], delimiter=delimiter))]
    except (csv.Error, StopIteration):
        return [line.strip()]


def _is_number(cell: str, decimal: str) -> bool:
    text = cell.replace(",", ".") if decimal == "," else cell
    try:
        float(text)
    except ValueError:
        return False
    return True


def split_table(
    text: str, options: CsvImportOptions, source: str | None = None, max_rows: int | None = None
) -> CsvTable:
    """Split CSV text into names, units and raw data cells (no mapping yet).

    Raises
    ------
    InputError
        No names row, duplicate names, or undetectable delimiter.
    """
    lines = text.splitlines()[options.skip_rows :]
    metadata: dict[str, str] = {}
    index = 0
    while index < len(lines):
        stripped = lines[index].strip()
        if stripped and not stripped.startswith(options.comment):
            break
        if stripped:
            key, sep, value = stripped[len(options.comment) :].partition(":")
            if sep:
                metadata[key.strip()] = value.strip()
        index += 1
    if index >= len(lines):
        raise InputError("no names row", source)
    try:
        delimiter = options.delimiter or _detect_delimiter(lines[index], options.decimal)
    except InputError as exc:
        raise InputError(exc.reason, source, f"line {options.skip_rows + index + 1}") from None
    names = _split(lines[index], delimiter)
    if len(set(names)) != len(names) or any(not n for n in names):
        raise InputError(
            "names row has an empty or repeated name",
            source,
            f"line {options.skip_rows + index + 1}",
        )
    index += 1
    data_lines = [
        (i, line)
        for i, line in enumerate(lines[index:], index)
        if line.strip() and not line.strip().startswith(options.comment)
    ]
    decimal = options.decimal
    if decimal is None:
        sample = " ".join(line for _, line in data_lines[:20])
        decimal = "," if delimiter != "," and "," in sample and "." not in sample else "."
    units = [""] * len(names)
    units_row = options.units_row
    if units_row is None and data_lines:
        cells = _split(data_lines[0][1], delimiter)
        units_row = any(cells) and not any(_is_number(c, decimal) for c in cells if c)
    if units_row:
        if not data_lines:
            raise InputError("no units row", source)
        units = _split(data_lines.pop(0)[1], delimiter)
        if len(units) != len(names):
            units = (units + [""] * len(names))[: len(names)]
        units = [u.strip("[]() ") for u in units]
    first = data_lines[0][0] if data_lines else len(lines)
    if max_rows is not None:
        data_lines = data_lines[:max_rows]
    rows = [_split(line, delimiter) for _, line in data_lines]
    return CsvTable(names, units, rows, options.skip_rows + first + 1, delimiter, decimal, metadata)


def _to_matrix(table: CsvTable, source: str | None) -> np.ndarray:
    n = len(table.names)
    for offset, row in enumerate(table.rows):
        if len(row) != n:
            raise InputError(
                f"has {len(row)} fields, names row has {n}",
                source,
                f"data row {offset + 1} (line {table.first_data_line + offset}?)",
            )
    if len(table.rows) < 2:
        raise InputError("needs at least two data rows", source)
    cells = table.rows
    if table.decimal == ",":
        cells = [[c.replace(",", ".") for c in row] for row in cells]
    try:
        matrix = np.array(cells, dtype=np.float64)
    except ValueError:
        matrix = None
    if matrix is None or not np.all(np.isfinite(matrix)):
        # Slow path only to name the first bad cell.
        for r, row in enumerate(cells):
            for c, cell in enumerate(row):
                try:
                    value = float(cell)
                except ValueError:
                    raise InputError(
                        f"{cell[:40]!r} is not a number",
                        source,
                        f"data row {r + 1}, column {table.names[c]!r}",
                    ) from None
                if not math.isfinite(value):
                    raise InputError(
                        "value is not finite",
                        source,
                        f"data row {r + 1}, column {table.names[c]!r}",
                    )
        if matrix is None:
            # numpy's string parser refused something float() accepts: use float().
            matrix = np.array([[float(c) for c in row] for row in cells], dtype=np.float64)
    return matrix


def parse_csv_text(
    text: str, options: CsvImportOptions | None = None, source: str | Path | None = None
) -> Record:
    """Import CSV text as a :class:`Record` (see :class:`CsvImportOptions`)."""
    options = options or CsvImportOptions()
    src = None if source is None else str(source)
    table = split_table(text, options, src)
    matrix = _to_matrix(table, src)
    columns = [
        Column(name, matrix[:, i], table.units[i] or split_name_unit(name)[1])
        for i, name in enumerate(table.names)
    ]
    return build_record(
        columns,
        mapping=options.columns,
        units=options.units,
        flip=options.flip,
        time_column=options.time_column,
        sample_rate_Hz=options.sample_rate_Hz,
        metadata=table.metadata,
        source=src,
    )


def parse_csv_bytes(
    raw: bytes, options: CsvImportOptions | None = None, source: str | Path | None = None
) -> Record:
    """Decode and import CSV bytes (see :func:`parse_csv_text`)."""
    options = options or CsvImportOptions()
    src = None if source is None else str(source)
    return parse_csv_text(_decode(raw, options.encoding, src), options, src)


def import_csv(path: str | Path, options: CsvImportOptions | None = None) -> Record:
    """Import a CSV record file.

    Raises
    ------
    InputError
        For any problem, naming the file and the line or column.
    """
    path = Path(path)
    return parse_csv_bytes(_read(path), options, path)


#: Bytes of the file's head a preview reads (whole lines only).
PREVIEW_BYTES = 1 << 20


def _read_head(path: Path, limit: int) -> bytes:
    # A preview redraws on every change in the dialog: it reads only the head, cut
    # after the last whole line, so a 2 GiB record previews as fast as a small one.
    sniff_text_file(path)
    try:
        with open(path, "rb") as handle:
            raw = handle.read(limit + 1)
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a file", path) from None
    except OSError as exc:
        raise InputError(f"cannot read file ({exc.strerror})", path) from None
    if len(raw) <= limit:
        return raw
    end = raw.rfind(b"\n", 0, limit)
    return raw[: end + 1] if end >= 0 else raw[:limit]


def preview(
    path: str | Path,
    options: CsvImportOptions | None = None,
    n_rows: int = 20,
    max_bytes: int = PREVIEW_BYTES,
) -> CsvTable:
    """The first ``n_rows`` data rows as cells, with detected layout and mapping.

    Only the file's first ``max_bytes`` are read (whole lines). Mapping and number
    problems are listed in ``problems`` instead of raised, so a dialog can show them
    while the user adjusts the options; an unreadable file still raises
    :class:`InputError`.
    """
    path = Path(path)
    options = options or CsvImportOptions()
    raw = _read_head(path, max_bytes)
    table = split_table(_decode(raw, options.encoding, str(path)), options, str(path), n_rows)
    columns = [
        Column(name, np.zeros(0), table.units[i] or split_name_unit(name)[1])
        for i, name in enumerate(table.names)
    ]
    mapping = auto_mapping(columns)
    for channel, key in options.columns.items():
        mapping[channel] = (
            table.names[key] if isinstance(key, int) and key < len(table.names) else str(key)
        )
    if options.time_column is not None:
        mapping["time_s"] = str(options.time_column)
    table.mapping = mapping
    table.units = [
        u or split_name_unit(n)[1] for n, u in zip(table.names, table.units, strict=True)
    ]
    try:
        _to_matrix(table, str(path))
    except InputError as exc:
        table.problems.append(
            exc.reason if exc.location is None else f"{exc.location}: {exc.reason}"
        )
    for channel in ("drive_V", "position_m", "force_N"):
        if channel not in mapping:
            table.problems.append(f"no column mapped to {channel}")
    if "time_s" not in mapping and options.sample_rate_Hz is None:
        table.problems.append("no time column and no sample rate")
    return table
