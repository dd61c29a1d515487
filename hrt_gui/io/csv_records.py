"""The project's own CSV forms of records and drives.

Record CSV: a header row ``time_s,drive_V,position_m,force_N[,velocity_m_s]
[,acceleration_m_s2]`` then one row per sample, uniformly sampled, SI units.
Drive CSV: ``time_s,drive_V``. Comment lines starting with ``#`` before the header carry
metadata as ``# key: value``. Other layouts (units rows, decimal commas, column
mapping) are handled by the general importer of :mod:`hrt_gui.io` (see docs).
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_write_text
from hrt_gui.record import DriveSignal, FloatArray, Record

RECORD_REQUIRED = ("time_s", "drive_V", "position_m", "force_N")
RECORD_OPTIONAL = ("velocity_m_s", "acceleration_m_s2")
DRIVE_COLUMNS = ("time_s", "drive_V")

#: Refuse files larger than this before reading them (a record of 10M samples x 6
#: channels as text is about 1 GB); the limit keeps a wrong file from exhausting memory.
MAX_CSV_BYTES = 2 * 1024**3


def _read_text(path: Path) -> str:
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except OSError as exc:
        raise InputError(f"cannot read file ({exc.strerror})", path) from None
    if size > MAX_CSV_BYTES:
        raise InputError(f"file is {size} bytes, larger than the {MAX_CSV_BYTES} allowed", path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read file ({exc.strerror})", path) from None
    if b"\x00" in raw:
        raise InputError("file contains NUL bytes; not a text CSV", path)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", path) from None


def parse_csv_columns(
    text: str, source: str | Path | None
) -> tuple[list[str], FloatArray, dict[str, str], int]:
    """Split CSV text into header names, a float matrix, metadata and the header line number.

    Raises
    ------
    InputError
        Naming the line (1-based) and column of the first problem.
    """
    metadata: dict[str, str] = {}
    lines = text.splitlines()
    header_index = None
    for index, line in enumerate(lines):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            key, sep, value = stripped[1:].partition(":")
            if sep:
                metadata[key.strip()] = value.strip()
            continue
        header_index = index
        break
    if header_index is None:
        raise InputError("no header row", source)
    names = [name.strip() for name in lines[header_index].split(",")]
    if len(set(names)) != len(names):
        raise InputError("duplicate column name in header", source, f"line {header_index + 1}")
    rows: list[list[float]] = []
    for index in range(header_index + 1, len(lines)):
        line = lines[index].strip()
        if not line or line.startswith("#"):
            continue
        cells = line.split(",")
        if len(cells) != len(names):
            raise InputError(
                f"has {len(cells)} fields, header has {len(names)}", source, f"line {index + 1}"
            )
        row = []
        for column, cell in enumerate(cells):
            try:
                value = float(cell)
            except ValueError:
                raise InputError(
                    f"'{cell.strip()[:40]}' is not a number",
                    source,
                    f"line {index + 1}, column '{names[column]}'",
                ) from None
            if not math.isfinite(value):
                raise InputError(
                    "value is not finite", source, f"line {index + 1}, column '{names[column]}'"
                )
            row.append(value)
        rows.append(row)
    if len(rows) < 2:
        raise InputError("needs at least two data rows", source)
    return names, np.asarray(rows, dtype=np.float64), metadata, header_index + 1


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
    names, data, metadata, _ = parse_csv_columns(_read_text(path), path)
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
    names, data, metadata, _ = parse_csv_columns(_read_text(path), path)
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
    # repr-exact floats: a drive written and read back is bit-identical.
    np.savetxt(buffer, matrix, delimiter=",", fmt="%.17g")
    return buffer.getvalue()


def record_to_csv_text(record: Record) -> str:
    """The record as CSV text (see module docstring)."""
    return _format(record.channels(), record.metadata)


def write_record_csv(path: str | Path, record: Record, *, overwrite: bool = True) -> None:
    """Write a record CSV atomically."""
    atomic_write_text(path, record_to_csv_text(record), overwrite=overwrite)


def drive_to_csv_text(drive: DriveSignal) -> str:
    """The drive as CSV text (``time_s,drive_V``).

    Text only: a drive file is written by :func:`hrt_gui.learning.output.write_checked_drive`,
    which checks what it encodes.
    """
    return _format({"time_s": drive.time_s, "drive_V": drive.drive_V}, drive.metadata)
