"""Records to and from files, the format chosen by extension.

=================  =========================================  ===========================
extension          read                                       write
=================  =========================================  ===========================
``.csv``           project form, else general import          project form (exact)
``.h5``/``.hdf5``  record file, or ``name=`` of a project     record file (NeXus layout)
``.rsp``/``.tim``  RPC III, channels mapped by descriptor     RPC III response, float32
``.tdms``          npTDMS (optional extra)                    --
=================  =========================================  ===========================

Import options (keyword arguments of :func:`read_record`): for CSV the fields of
:class:`~hrt_gui.io.csv_import.CsvImportOptions` (or ``options=`` an instance); for
RPC III and TDMS ``columns``, ``units``, ``flip``, ``time_column``, ``sample_rate_Hz``
(and ``group`` for TDMS); for HDF5 ``name`` (a record of a project file).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_write_bytes
from hrt_gui.io.csv_import import CsvImportOptions, import_csv
from hrt_gui.io.csv_records import RECORD_REQUIRED, read_record_csv, write_record_csv
from hrt_gui.io.mapping import CHANNEL_UNITS, Column, build_record
from hrt_gui.io.rpc3 import build_header, read_rpc3, rpc3_bytes
from hrt_gui.record import Record

if TYPE_CHECKING:  # h5py is imported when an HDF5 file is read or written (start-up time)
    from hrt_gui.io.hdf5 import ReadObserver

RECORD_EXTENSIONS = (".csv", ".h5", ".hdf5", ".rsp", ".tim", ".rpc", ".tdms")
_MAPPING_KEYS = {"columns", "units", "flip", "time_column", "sample_rate_Hz"}


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in RECORD_EXTENSIONS:
        raise InputError(
            f"unknown record file type {suffix or '(none)'!r};"
            f" use one of {', '.join(RECORD_EXTENSIONS)}",
            path,
        )
    return suffix


def _check_keys(options: dict[str, Any], allowed: set[str], path: Path) -> None:
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise InputError(f"option {unknown[0]!r} does not apply to this file type", path)


def _is_project_csv(path: Path) -> bool:
    # The project's own header: first non-comment line starts with the required names.
    try:
        with open(path, encoding="utf-8-sig", errors="replace") as handle:
            for line in handle:
                if line.strip() and not line.lstrip().startswith("#"):
                    names = [n.strip() for n in line.split(",")]
                    return tuple(names[:4]) == RECORD_REQUIRED
    except OSError:
        return False
    return False


def read_record(
    path: str | Path, *, observer: ReadObserver | None = None, **import_options: Any
) -> Record:
    """Read a record from any supported file (see module docstring).

    ``observer`` (:class:`~hrt_gui.io.hdf5.ReadObserver`), if given, sees the metadata
    and each channel: for HDF5 as soon as each is read (time and position first, so
    derived work can overlap the rest of the read), for the other formats once the
    record is complete.

    Raises
    ------
    InputError
        Unknown extension, unknown option, or any problem in the file.
    """
    path = Path(path)
    if path.suffix.lower() in (".h5", ".hdf5"):
        from hrt_gui.io.hdf5 import read_record_h5

        _check_keys(import_options, {"name"}, path)
        return read_record_h5(path, name=import_options.get("name"), observer=observer)
    record = _read_other(path, import_options)
    if observer is not None:
        observe(record, observer)
    return record


def observe(record: Record, observer: ReadObserver) -> None:
    """Show a complete record to an observer as a reader would (metadata, then channels)."""
    from hrt_gui.io.hdf5 import READ_ORDER

    channels = record.channels()
    names = tuple(n for n in READ_ORDER if n in channels)
    observer.begin(dict(record.metadata), names)
    for name in names:
        observer.channel(name, channels[name])


def _read_other(path: Path, import_options: dict[str, Any]) -> Record:
    """Every format but HDF5."""
    suffix = _suffix(path)
    if suffix == ".csv":
        options = import_options.pop("options", None)
        if options is None and not import_options and _is_project_csv(path):
            return read_record_csv(path)
        if options is None:
            fields = set(CsvImportOptions.__dataclass_fields__)
            _check_keys(import_options, fields, path)
            options = CsvImportOptions(**import_options)
        return import_csv(path, options)
    if suffix == ".tdms":
        from hrt_gui.io.tdms import read_record_tdms

        _check_keys(import_options, _MAPPING_KEYS | {"group"}, path)
        return read_record_tdms(path, **import_options)
    _check_keys(import_options, _MAPPING_KEYS, path)
    parsed = read_rpc3(path)
    columns = [Column(c.name, c.values, c.units) for c in parsed.channels]
    if import_options.get("time_column") is None:
        import_options.setdefault("sample_rate_Hz", 1.0 / parsed.dt_s)
    return build_record(
        columns,
        mapping=import_options.get("columns"),
        units=import_options.get("units"),
        flip=import_options.get("flip", ()),
        time_column=import_options.get("time_column"),
        sample_rate_Hz=import_options.get("sample_rate_Hz"),
        metadata={"rpc3_time_type": parsed.header.get("TIME_TYPE", "")},
        source=str(path),
    )


def record_rpc3_bytes(record: Record) -> bytes:
    """A record as an RPC III response file: one float32 channel per record channel.

    The time axis is implicit (``DELTA_T``; the start time is not kept) and metadata are
    dropped; HDF5 keeps both.
    """
    channels = {k: v for k, v in record.channels().items() if k != "time_s"}
    header = build_header(
        len(channels),
        record.dt_s,
        time_type="RESPONSE",
        data_type="FLOATING_POINT",
        descriptors=list(channels),
        units=[CHANNEL_UNITS[k] for k in channels],
        scales=[1.0] * len(channels),
    )
    return rpc3_bytes(header, [np.asarray(v) for v in channels.values()], source=record.source)


def write_record(path: str | Path, record: Record, *, overwrite: bool = True) -> None:
    """Write a record atomically, the format chosen by extension (not ``.tdms``)."""
    path = Path(path)
    suffix = _suffix(path)
    if suffix == ".csv":
        write_record_csv(path, record, overwrite=overwrite)
    elif suffix in (".h5", ".hdf5"):
        from hrt_gui.io.hdf5 import write_record_h5

        write_record_h5(path, record, overwrite=overwrite)
    elif suffix == ".tdms":
        raise InputError("writing TDMS is not supported; use .h5, .csv or .rsp", path)
    else:
        atomic_write_bytes(path, record_rpc3_bytes(record), overwrite=overwrite)
