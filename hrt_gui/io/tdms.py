"""TDMS (NI LabVIEW) record import through npTDMS, an optional extra.

npTDMS is imported only when a TDMS file is read, so the rest of the program works
without it; if it is missing the user gets one line saying how to install it
(``pip install hrt_gui[tdms]``). A TDMS file holds groups of channels; the record is
built from one group (the first, unless ``group`` names another) with the same
mapping, unit and sign options as the CSV importer. Units come from each channel's
``unit_string`` property; the time axis from a ``time`` channel or the channels'
``wf_increment`` (waveform sample interval) property, or a stated sample rate.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.io.mapping import Column, build_record
from hrt_gui.record import Record

MAX_TDMS_BYTES = 4 * 1024**3


def _nptdms(source: str) -> Any:
    try:
        return importlib.import_module("nptdms")
    except ImportError:
        raise InputError(
            "reading TDMS needs the optional package npTDMS (pip install 'hrt_gui[tdms]')",
            source,
        ) from None


@dataclass
class TdmsChannels:
    """The numeric channels of one group of a TDMS file, as the import reads them.

    Attributes
    ----------
    group
        The group the channels come from.
    groups
        Every group of the file, in file order (the import dialog's choice).
    columns
        The group's numeric channels with their ``unit_string``.
    increment_s
        The first channel's ``wf_increment`` (waveform sample interval), if any.
    """

    group: str
    groups: list[str]
    columns: list[Column]
    increment_s: float | None


def read_tdms_channels(path: str | Path, group: str | None = None) -> TdmsChannels:
    """The numeric channels of ``group`` (default: the first) of a TDMS file.

    Raises
    ------
    InputError
        npTDMS missing, file unreadable or malformed, group missing, no numeric
        channels or channels of unequal length.
    """
    path = Path(path)
    src = str(path)
    try:
        size = path.stat().st_size
    except OSError:
        raise InputError("file not found", path) from None
    if size > MAX_TDMS_BYTES:
        raise InputError(f"file is {size} bytes, more than allowed", path)
    nptdms = _nptdms(src)
    try:
        tdms = nptdms.TdmsFile.read(str(path))
        groups = tdms.groups()
        if not groups:
            raise InputError("file has no channel groups", path)
        if group is None:
            chosen = groups[0]
        else:
            matches = [g for g in groups if g.name == group]
            if not matches:
                names = ", ".join(repr(g.name) for g in groups)
                raise InputError(f"no group {group!r} (groups: {names})", path)
            chosen = matches[0]
        found = []
        increment = None
        for channel in chosen.channels():
            data = np.asarray(channel[:])
            if data.dtype.kind not in "fiu" or data.ndim != 1:
                continue  # timestamps or strings: not a measurement channel
            unit = str(channel.properties.get("unit_string", ""))
            # A signalling NaN among float32 samples warns in the cast; the record's
            # finiteness check names it.
            with np.errstate(invalid="ignore"):
                values = data.astype(np.float64)
            found.append(Column(channel.name, values, unit))
            inc = channel.properties.get("wf_increment")
            if inc is not None and increment is None:
                increment = float(inc)
    except InputError:
        raise
    except Exception as exc:  # npTDMS raises many types on corrupted files
        raise InputError(
            f"not a readable TDMS file ({type(exc).__name__}: {str(exc)[:100]})", path
        ) from None
    if not found:
        raise InputError(f"group {chosen.name!r} has no numeric channels", path)
    lengths = {c.values.size for c in found}
    if len(lengths) != 1:
        raise InputError(f"channels have different lengths {sorted(lengths)}", path)
    return TdmsChannels(chosen.name, [g.name for g in groups], found, increment)


def has_time_channel(columns: Sequence[Column]) -> bool:
    """Whether one of the channels is a time axis by its name."""
    return any(c.name.strip().lower() in ("time", "time_s", "t") for c in columns)


def read_record_tdms(
    path: str | Path,
    *,
    group: str | None = None,
    columns: Mapping[str, str | int] | None = None,
    units: Mapping[str, str] | None = None,
    flip: Sequence[str] = (),
    time_column: str | int | None = None,
    sample_rate_Hz: float | None = None,
) -> Record:
    """Import a record from a TDMS file (options as in the CSV importer).

    Raises
    ------
    InputError
        npTDMS missing, file unreadable or malformed, group or channel missing, channels
        of unequal length, or any mapping problem.
    """
    read = read_tdms_channels(path, group)
    has_time = time_column is not None or has_time_channel(read.columns)
    increment = read.increment_s
    if sample_rate_Hz is None and not has_time and increment and increment > 0:
        sample_rate_Hz = 1.0 / increment
    return build_record(
        read.columns,
        mapping=columns,
        units=units,
        flip=flip,
        time_column=time_column,
        sample_rate_Hz=sample_rate_Hz,
        metadata={"tdms_group": read.group},
        source=str(path),
    )
