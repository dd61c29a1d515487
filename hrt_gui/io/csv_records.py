"""The project's own CSV forms of records and drives.

Record CSV: a header row ``time_s,drive_V,position_m,force_N[,velocity_m_s]
[,acceleration_m_s2]`` then one row per sample, uniformly sampled, SI units.
Drive CSV: ``time_s,drive_V``. Comment lines starting with ``#`` before the header carry
metadata as ``# key: value``. Other layouts (units rows, decimal commas, column
mapping) are handled by the general importer of :mod:`hrt_gui.io` (see docs).

Files are read streamed (:func:`read_csv_columns`): checked for size and binary content
before reading, then parsed in chunks into preallocated float64 columns, so a record of
millions of rows takes the memory of its numbers, not of its text.

Numbers are written in the shortest form that reads back to the same double
(:func:`number_text`, Python's ``repr``): ``0.0002``, not ``%.17g``'s
``0.00020000000000000001``. Drives and records read back bit-identical and stay legible.
"""

from __future__ import annotations

import io
import math
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_write_text
from hrt_gui.record import DriveSignal, FloatArray, Record
from hrt_gui.validation import MAX_SAMPLES

RECORD_REQUIRED = ("time_s", "drive_V", "position_m", "force_N")
RECORD_OPTIONAL = ("velocity_m_s", "acceleration_m_s2")
DRIVE_COLUMNS = ("time_s", "drive_V")

#: Refuse files larger than this before reading them (a record of 10M samples x 6
#: channels as text is about 1 GB); the limit keeps a wrong file from exhausting memory.
MAX_CSV_BYTES = 2 * 1024**3

#: Text decoded and parsed at a time by the streaming reader: memory use is this plus
#: the float64 columns, whatever the file's size.
CHUNK_CHARS = 4 * 1024**2

#: Bytes looked at, at the head and at the tail of a file, before it is read: a binary
#: (or sparse, all-zero) file is refused at once instead of after decoding gigabytes.
SNIFF_BYTES = 64 * 1024


def sniff_text_file(path: Path) -> int:
    """Size of a file that plausibly is text; refused before reading otherwise.

    Raises
    ------
    InputError
        Missing or unreadable file, larger than :data:`MAX_CSV_BYTES`, or NUL bytes in
        its first or last :data:`SNIFF_BYTES`.
    """
    try:
        size = path.stat().st_size
        if path.is_dir():
            raise InputError("is a folder, not a file", path)
        if size > MAX_CSV_BYTES:
            raise InputError(f"file is {size} bytes, larger than the {MAX_CSV_BYTES} allowed", path)
        with open(path, "rb") as handle:
            head = handle.read(SNIFF_BYTES)
            tail = b""
            if size > 2 * SNIFF_BYTES:
                handle.seek(size - SNIFF_BYTES)
                tail = handle.read(SNIFF_BYTES)
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except OSError as exc:
        raise InputError(f"cannot read file ({exc.strerror})", path) from None
    if b"\x00" in head or b"\x00" in tail:
        raise InputError("file contains NUL bytes; not a text CSV", path)
    return size


def _file_chunks(path: Path) -> Iterator[list[str]]:
    """The file's lines (without line ends), :data:`CHUNK_CHARS` characters at a time."""
    carry = ""
    line = 1
    try:
        with open(path, encoding="utf-8-sig", newline=None) as handle:
            while True:
                text = handle.read(CHUNK_CHARS)
                if not text:
                    break
                if "\x00" in text:
                    raise InputError(
                        "file contains NUL bytes; not a text CSV", path, f"near line {line}"
                    )
                lines = (carry + text).split("\n")
                carry = lines.pop()
                line += len(lines)
                yield lines
    except UnicodeDecodeError:
        raise InputError("not UTF-8 text", path, f"near line {line}") from None
    except OSError as exc:
        raise InputError(f"cannot read file ({exc.strerror})", path) from None
    if carry:
        yield [carry]


def _number_error(
    line: str, names: list[str], source: str | Path | None, line_no: int
) -> InputError | None:
    """The error of one data line (field count, non-number, non-finite), if any."""
    cells = line.strip().split(",")
    if len(cells) != len(names):
        return InputError(
            f"has {len(cells)} fields, header has {len(names)}", source, f"line {line_no}"
        )
    for column, cell in enumerate(cells):
        try:
            value = float(cell)
        except ValueError:
            return InputError(
                f"'{cell.strip()[:40]}' is not a number",
                source,
                f"line {line_no}, column '{names[column]}'",
            )
        if not math.isfinite(value):
            return InputError(
                "value is not finite", source, f"line {line_no}, column '{names[column]}'"
            )
    return None


def _parse_block(
    lines: list[str], names: list[str], source: str | Path | None, first_line: int
) -> FloatArray:
    """Data lines to a ``(rows, columns)`` float64 array; blank and ``#`` lines skipped.

    The fast path hands all cells of the block to numpy at once; only if that fails
    (or a field count differs) are the lines walked one by one to name the first bad
    line and column, with the same messages and the same ``float()`` rules as always.
    """
    n = len(names)
    kept = [ln for ln in lines if (stripped := ln.strip()) and not stripped.startswith("#")]
    if not kept:
        return np.empty((0, n))
    matrix = None
    if all(ln.count(",") == n - 1 for ln in kept):
        try:
            matrix = np.array(",".join(kept).split(","), dtype=np.float64).reshape(-1, n)
        except ValueError:
            matrix = None
    if matrix is not None and np.isfinite(matrix).all():
        return matrix
    for offset, line in enumerate(lines):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        error = _number_error(line, names, source, first_line + offset)
        if error is not None:
            raise error
    # numpy's parser refused something float() accepts (e.g. "1_000"): use float().
    return np.array([[float(c) for c in ln.strip().split(",")] for ln in kept], dtype=np.float64)


def _parse_chunks(
    chunks: Iterable[list[str]], source: str | Path | None, size_hint: int
) -> tuple[list[str], FloatArray, dict[str, str], int]:
    """Header, metadata and data of CSV lines arriving in chunks (see :func:`parse_csv_columns`).

    Rows are counted as they are read: more than :data:`~hrt_gui.validation.MAX_SAMPLES`
    is refused at that line, before the rest of the file is parsed. The columns are
    stored in one preallocated float64 array sized from ``size_hint`` (the file's bytes)
    and grown if the estimate was short.
    """
    metadata: dict[str, str] = {}
    names: list[str] | None = None
    header_line = 0
    consumed = 0
    columns = np.empty((0, 0))
    n_rows = 0
    for lines in chunks:
        start = 0
        if names is None:
            for index, line in enumerate(lines):
                stripped = line.strip()
                if not stripped:
                    continue
                if stripped.startswith("#"):
                    key, sep, value = stripped[1:].partition(":")
                    if sep:
                        metadata[key.strip()] = value.strip()
                    continue
                header_line = consumed + index + 1
                names = [name.strip() for name in line.split(",")]
                if len(set(names)) != len(names):
                    raise InputError(
                        "duplicate column name in header", source, f"line {header_line}"
                    )
                start = index + 1
                break
            else:
                consumed += len(lines)
                continue
        block = _parse_block(lines[start:], names, source, consumed + start + 1)
        consumed += len(lines)
        k = block.shape[0]
        if columns.shape[0] == 0:
            # Rows in the file ~ its size over the characters per row of the first block.
            chars = sum(len(line) + 1 for line in lines[start:])
            estimate = int(1.02 * size_hint * k / max(chars, 1)) + 16
            columns = np.empty((len(names), min(MAX_SAMPLES, max(estimate, k))))
        if n_rows + k > MAX_SAMPLES:
            raise InputError(
                f"more than {MAX_SAMPLES:,} data rows", source, f"before line {consumed + 1}"
            )
        if n_rows + k > columns.shape[1]:
            grown = np.empty((len(names), min(MAX_SAMPLES, max(n_rows + k, 2 * n_rows))))
            grown[:, :n_rows] = columns[:, :n_rows]
            columns = grown
        columns[:, n_rows : n_rows + k] = block.T
        n_rows += k
    if names is None:
        raise InputError("no header row", source)
    if n_rows < 2:
        raise InputError("needs at least two data rows", source)
    if columns.shape[1] > n_rows + n_rows // 8 + 16:
        # A generous estimate (long comment lines) is given back.
        columns = columns[:, :n_rows].copy()
    return names, columns[:, :n_rows].T, metadata, header_line


def parse_csv_columns(
    text: str, source: str | Path | None
) -> tuple[list[str], FloatArray, dict[str, str], int]:
    """Split CSV text into header names, a float matrix, metadata and the header line number.

    Raises
    ------
    InputError
        Naming the line (1-based) and column of the first problem.
    """
    return _parse_chunks([text.splitlines()], source, len(text))


def read_csv_columns(path: str | Path) -> tuple[list[str], FloatArray, dict[str, str], int]:
    """:func:`parse_csv_columns` of a file, streamed: bounded memory for any file size.

    The file is checked by :func:`sniff_text_file` before it is read, then decoded and
    parsed :data:`CHUNK_CHARS` characters at a time into preallocated float64 columns.
    The values are those of :func:`parse_csv_columns` on the whole text.
    """
    path = Path(path)
    size = sniff_text_file(path)
    return _parse_chunks(_file_chunks(path), path, size)


def _columns(
    names: list[str], required: tuple[str, ...], optional: tuple[str, ...], source: Path
) -> dict[str, int]:
    for name in required:
        if name not in names:
            raise InputError(
                f"column '{name}' is missing (header must start {','.join(required)})", source
            )
    unknown = [n for n in names if n not in required + optional]
    if unknown:
        raise InputError(f"unknown column '{unknown[0]}'", source, "header")
    return {name: names.index(name) for name in names}


def read_record_csv(path: str | Path) -> Record:
    """Read a record CSV (see module docstring).

    Raises
    ------
    InputError
        For a missing file, a missing column, a non-number, NaN/inf, or a time axis that
        is not uniform; the message names the file and the line or column.
    """
    path = Path(path)
    names, data, metadata, _ = read_csv_columns(path)
    index = _columns(names, RECORD_REQUIRED, RECORD_OPTIONAL, path)
    get = {name: data[:, col] for name, col in index.items()}
    return Record(
        time_s=get["time_s"],
        drive_V=get["drive_V"],
        position_m=get["position_m"],
        force_N=get["force_N"],
        velocity_m_s=get.get("velocity_m_s"),
        acceleration_m_s2=get.get("acceleration_m_s2"),
        metadata=metadata,
        source=str(path),
    )


def read_drive_csv(path: str | Path) -> DriveSignal:
    """Read a drive CSV (``time_s,drive_V``); a record CSV is accepted too (its drive)."""
    path = Path(path)
    names, data, metadata, _ = read_csv_columns(path)
    for name in DRIVE_COLUMNS:
        if name not in names:
            raise InputError(f"column '{name}' is missing", path)
    return DriveSignal(
        data[:, names.index("time_s")], data[:, names.index("drive_V")], metadata, str(path)
    )


def _format(columns: dict[str, FloatArray], metadata: dict[str, str]) -> str:
    buffer = io.StringIO()
    for key, value in metadata.items():
        clean = str(value).replace("\n", " ")
        buffer.write(f"# {key}: {clean}\n")
    buffer.write(",".join(columns) + "\n")
    matrix = np.column_stack(list(columns.values()))
    buffer.write(rows_text(matrix))
    return buffer.getvalue()


def number_text(value: float) -> str:
    """The shortest text that reads back as exactly ``value`` (``float(text) == value``)."""
    return repr(float(value))


def rows_text(matrix: np.ndarray) -> str:
    """CSV rows of a 2-D array, each number in its shortest round-trip form.

    ``repr`` of a Python float is the shortest string that ``float()`` reads back to the
    same double, so a drive written and read back is bit-identical.
    """
    rows = np.asarray(matrix, dtype=float).tolist()
    return "".join(",".join(map(repr, row)) + "\n" for row in rows)


def record_to_csv_text(record: Record) -> str:
    """The record as CSV text (see module docstring)."""
    return _format(record.channels(), record.metadata)


def write_record_csv(path: str | Path, record: Record, *, overwrite: bool = True) -> None:
    """Write a record CSV atomically."""
    atomic_write_text(path, record_to_csv_text(record), overwrite=overwrite)


def drive_to_csv_text(drive: DriveSignal) -> str:
    """The drive as CSV text (``time_s,drive_V``).

    Text only: a drive file is written by :func:`hrt_gui.learning.safety.gate.write_checked_drive`,
    which checks what it encodes.
    """
    return _format({"time_s": drive.time_s, "drive_V": drive.drive_V}, drive.metadata)
