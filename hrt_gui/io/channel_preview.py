"""Previews and mapping of record files with named channels: RPC III, TDMS and HDF5.

A CSV file is text the import dialog splits into columns
(:func:`hrt_gui.io.csv_import.preview`). The other formats name their channels
themselves, so their preview is the same table built from the file's channels: one
column per channel (its name and unit as the file states them: ``UNITS.CHAN_n`` in
RPC III, ``unit_string`` in TDMS, the SI unit of each record channel in HDF5), the
first values as cells, the mapping detected from the names
(:func:`hrt_gui.io.mapping.auto_mapping`) with the options' explicit one on top, and
the sample rate the file implies. The mapping, unit overrides and sign flips then apply
the same way as for CSV (:func:`hrt_gui.io.mapping.build_record`), for HDF5 records
too (:func:`remap_record`) when the options name the record's own channels
(:func:`maps_record_channels`; options made for a CSV export leave an HDF5 record as it
is).

Some files hold several records: a TDMS file one per *group*, an HDF5 project one per
entry under ``/records``. :func:`file_choices` lists them; the choice is
:attr:`~hrt_gui.io.import_options.ImportOptions.group` or
:attr:`~hrt_gui.io.import_options.ImportOptions.record_name`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hrt_gui.errors import InputError
from hrt_gui.io.csv_import import CsvImportOptions, CsvTable
from hrt_gui.io.mapping import CHANNEL_UNITS, REQUIRED, Column, auto_mapping, build_record
from hrt_gui.record import Record

RPC3_SUFFIXES = (".rsp", ".tim", ".rpc")
TDMS_SUFFIXES = (".tdms",)
HDF5_SUFFIXES = (".h5", ".hdf5")
#: Record files whose channels are named in the file (previewed as a table of channels).
CHANNEL_FILE_SUFFIXES = RPC3_SUFFIXES + TDMS_SUFFIXES + HDF5_SUFFIXES
#: What each format calls the records it holds, as the import dialog labels the choice.
FORMAT_NAMES = {".rsp": "RPC III", ".tim": "RPC III", ".rpc": "RPC III", ".tdms": "TDMS"}


@dataclass(frozen=True)
class FileChoices:
    """The records a file holds, to choose one: ``kind`` is "group", "record" or ""."""

    kind: str = ""
    names: list[str] = field(default_factory=list)


def format_name(path: str | Path) -> str:
    """The name of a record file's format (CSV, RPC III, TDMS or HDF5), from the suffix."""
    suffix = Path(path).suffix.lower()
    if suffix in HDF5_SUFFIXES:
        return "HDF5"
    return FORMAT_NAMES.get(suffix, "CSV")


def _h5_kind_and_records(path: Path) -> tuple[str, list[str]]:
    from hrt_gui.io.hdf5 import _attr_text, child, child_names, open_h5, read_attr

    with open_h5(path) as (handle, src, _):
        kind = _attr_text(read_attr(handle, "file_kind", ""))
        if kind != "project":
            return kind, []
        records = child(handle, "records", src, required=False)
        return kind, [] if records is None else child_names(records, src)


def file_choices(path: str | Path) -> FileChoices:
    """The groups of a TDMS file or the records of an HDF5 project (else none).

    Raises
    ------
    InputError
        The file cannot be read.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in TDMS_SUFFIXES:
        from hrt_gui.io.tdms import read_tdms_channels

        return FileChoices("group", read_tdms_channels(path).groups)
    if suffix in HDF5_SUFFIXES:
        kind, names = _h5_kind_and_records(path)
        return FileChoices("record", names) if kind == "project" else FileChoices()
    return FileChoices()


def _table(
    columns: Sequence[Column],
    csv: CsvImportOptions,
    n_rows: int,
    sample_rate_Hz: float | None,
    metadata: dict[str, str],
) -> CsvTable:
    """The preview table of named channels (module docstring)."""
    names = [c.name for c in columns]
    n = min(n_rows, min((c.values.size for c in columns), default=0))
    rows = [[f"{c.values[i]:.6g}" for c in columns] for i in range(n)]
    mapping = auto_mapping([Column(c.name, c.values[:0], c.unit) for c in columns])
    for channel, key in csv.columns.items():
        mapping[channel] = names[key] if isinstance(key, int) and key < len(names) else str(key)
    if sample_rate_Hz is not None:
        metadata = {**metadata, "sample_rate_Hz": f"{sample_rate_Hz:.6g}"}
    table = CsvTable(
        names,
        [c.unit for c in columns],
        rows,
        first_data_line=0,
        delimiter="",
        decimal=".",
        metadata=metadata,
        mapping=mapping,
    )
    table.problems = [f"no column mapped to {c}" for c in REQUIRED if c not in mapping]
    return table


def record_columns(record: Record) -> list[Column]:
    """A record's channels as imported columns (named after the channel, SI units)."""
    return [Column(name, values, CHANNEL_UNITS[name]) for name, values in record.channels().items()]


def _h5_record(path: Path, record_name: str | None) -> tuple[Record, str]:
    """The record (default: a project's first) and its name ("" in a record file)."""
    from hrt_gui.io.hdf5 import read_record_h5

    if record_name is None:
        kind, names = _h5_kind_and_records(path)
        if kind == "project":
            if not names:
                raise InputError("project file holds no records", path)
            record_name = names[0]
    return read_record_h5(path, name=record_name), record_name or ""


def channel_preview(
    path: str | Path,
    csv: CsvImportOptions,
    n_rows: int,
    *,
    group: str | None = None,
    record_name: str | None = None,
) -> CsvTable:
    """The preview of an RPC III, TDMS or HDF5 record file (module docstring).

    ``group`` (TDMS) and ``record_name`` (HDF5 project) choose the record; default the
    first. ``metadata`` of the table names the format and the record chosen.

    Raises
    ------
    InputError
        Unreadable file, unknown group or record, or another file type.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in RPC3_SUFFIXES:
        from hrt_gui.io.rpc3 import read_rpc3

        parsed = read_rpc3(path)
        columns = [Column(c.name, c.values, c.units) for c in parsed.channels]
        return _table(columns, csv, n_rows, 1.0 / parsed.dt_s, {"format": "RPC III"})
    if suffix in TDMS_SUFFIXES:
        from hrt_gui.io.tdms import has_time_channel, read_tdms_channels

        read = read_tdms_channels(path, group)
        rate = None
        if not has_time_channel(read.columns) and read.increment_s and read.increment_s > 0:
            rate = 1.0 / read.increment_s
        meta = {"format": "TDMS", "group": read.group}
        return _table(read.columns, csv, n_rows, rate, meta)
    if suffix in HDF5_SUFFIXES:
        record, name = _h5_record(path, record_name)
        meta = {"format": "HDF5", "record": name}
        return _table(record_columns(record), csv, n_rows, record.sample_rate_Hz, meta)
    raise InputError("no channel preview for this file type", path)


def has_mapping(csv: CsvImportOptions) -> bool:
    """Whether ``csv`` maps, rescales or flips channels (or sets the time axis)."""
    return bool(
        csv.columns or csv.units or csv.flip or csv.time_column is not None or csv.sample_rate_Hz
    )


def maps_record_channels(csv: CsvImportOptions) -> bool:
    """Whether the options' mapping was made for the channels of an HDF5 record.

    True when the options map channels (as the import dialog always does) and every
    column they name (mapping, units, time column) is a record channel (``time_s``,
    ``drive_V``, …), none by index. Options made for a controller's CSV name its columns
    (``Kraft [kN]``, index 0) or leave them to auto-detection: they do not apply to an
    HDF5 record, which is then read as it is, never flipped twice.
    """
    names = set(CHANNEL_UNITS)
    keys = [*csv.columns.values(), *csv.units]
    if csv.time_column is not None:
        keys.append(csv.time_column)
    return bool(csv.columns) and all(isinstance(key, str) and key in names for key in keys)


def remap_record(record: Record, csv: CsvImportOptions) -> Record:
    """A record read from HDF5 with the options' mapping, units and sign flips applied.

    The record's own channels are the columns (:func:`record_columns`), so a mapping
    that names them all unchanged gives the same record back.

    Raises
    ------
    InputError
        A mapping problem, naming the column.
    """
    kwargs: dict[str, Any] = {
        "mapping": csv.columns,
        "units": csv.units,
        "flip": csv.flip,
        "time_column": csv.time_column,
        "sample_rate_Hz": csv.sample_rate_Hz,
    }
    return build_record(
        record_columns(record), metadata=record.metadata, source=record.source, **kwargs
    )
