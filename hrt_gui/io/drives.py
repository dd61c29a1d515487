"""Drive signals to and from files, the format chosen by extension.

``.csv``: the project's ``time_s,drive_V`` form (:mod:`hrt_gui.io.csv_records`), exact.
``.drv``, ``.rsp``, ``.tim``, ``.rpc``: RPC III (:mod:`hrt_gui.io.rpc3`), written as
``TIME_TYPE=DRIVE``. An existing drive file is never replaced unless ``overwrite=True``
(the CLI's ``--force``, the GUI's confirmation): a drive is what the machine will play.

Full scale of an RPC III drive: taken from ``template`` (the previous iteration's drive
file, whose header is copied so the controller accepts the new file), else from
``full_scale_V``, else from the drive's metadata key ``drive_full_scale_V``, else
:data:`~hrt_gui.io.rpc3.DEFAULT_DRIVE_FULL_SCALE_V` (10 V). It never follows the data:
a scale computed from each drive's peak would change between iterations.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_write_bytes
from hrt_gui.io.csv_records import read_drive_csv, write_drive_csv
from hrt_gui.io.rpc3 import (
    DEFAULT_DRIVE_FULL_SCALE_V,
    DEFAULT_INT_FULL_SCALE,
    Rpc3File,
    build_header,
    read_rpc3,
    rpc3_bytes,
)
from hrt_gui.record import DriveSignal

RPC3_EXTENSIONS = (".drv", ".rsp", ".tim", ".rpc")
DRIVE_EXTENSIONS = (".csv", *RPC3_EXTENSIONS)
#: Relative tolerance between a drive's sample interval and a template's DELTA_T
#: (``%.6E`` keeps seven significant digits, i.e. 5e-7 relative).
DT_RTOL = 2e-6


def _suffix(path: Path, allowed: tuple[str, ...]) -> str:
    suffix = path.suffix.lower()
    if suffix not in allowed:
        raise InputError(
            f"unknown drive file type {suffix or '(none)'!r}; use one of {', '.join(allowed)}",
            path,
        )
    return suffix


def _template_header(
    template: str | Path | Rpc3File | dict[str, str],
) -> tuple[dict[str, str], str]:
    if isinstance(template, Rpc3File):
        return dict(template.header), template.source or "template"
    if isinstance(template, dict):
        return {str(k): str(v) for k, v in template.items()}, "template"
    return dict(read_rpc3(template).header), str(template)


def drive_header(
    drive: DriveSignal,
    *,
    template: str | Path | Rpc3File | dict[str, str] | None = None,
    full_scale_V: float | None = None,
    float32: bool = False,
    descriptor: str = "drive",
    units: str = "V",
) -> dict[str, str]:
    """The RPC III header a drive will be written with (see module docstring).

    Raises
    ------
    InputError
        If the template has more than one channel, or its ``DELTA_T`` differs from the
        drive's sample interval (the controller would refuse or mistime the drive).
    """
    if template is not None:
        header, name = _template_header(template)
        if header.get("CHANNELS", "").strip() != "1":
            raise InputError(
                f"template has {header.get('CHANNELS', '?')} channels; a drive has one", name
            )
        try:
            template_dt = float(header["DELTA_T"])
        except (KeyError, ValueError):
            raise InputError("template has no valid DELTA_T", name) from None
        if not math.isclose(template_dt, drive.dt_s, rel_tol=DT_RTOL):
            raise InputError(
                f"drive sample interval {drive.dt_s:.6E} s differs from the template's"
                f" DELTA_T {template_dt:.6E} s",
                name,
            )
        header["TIME_TYPE"] = "DRIVE"
        if float32:
            header["DATA_TYPE"] = "FLOATING_POINT"
        return header
    if full_scale_V is None:
        text = drive.metadata.get("drive_full_scale_V")
        try:
            full_scale_V = float(text) if text else DEFAULT_DRIVE_FULL_SCALE_V
        except ValueError:
            raise InputError(
                f"metadata drive_full_scale_V = {text!r} is not a number", drive.source
            ) from None
    if not (math.isfinite(full_scale_V) and full_scale_V > 0):
        raise InputError(f"full scale must be a positive number, got {full_scale_V}")
    return build_header(
        1,
        drive.dt_s,
        time_type="DRIVE",
        data_type="FLOATING_POINT" if float32 else "SHORT_INTEGER",
        descriptors=[descriptor],
        units=[units],
        scales=[full_scale_V / DEFAULT_INT_FULL_SCALE],
    )


def drive_file_bytes(drive: DriveSignal, **options: object) -> bytes:
    """The bytes of an RPC III drive file (options as :func:`drive_header`)."""
    header = drive_header(drive, **options)  # type: ignore[arg-type]
    return rpc3_bytes(header, [np.asarray(drive.drive_V, dtype=np.float64)], source=drive.source)


def write_drive(
    path: str | Path,
    drive: DriveSignal,
    *,
    template: str | Path | Rpc3File | dict[str, str] | None = None,
    overwrite: bool = False,
    full_scale_V: float | None = None,
    float32: bool = False,
) -> None:
    """Write a drive atomically, the format chosen by the extension of ``path``.

    Parameters
    ----------
    path
        ``.csv`` or an RPC III extension (``.drv``, ``.rsp``, ``.tim``, ``.rpc``).
    drive
        The drive signal (V). Safety checks are the caller's (learning.safety).
    template
        RPC III only: the previous drive file (or its parsed form or header) whose
        header fixes channel count, points per group, sample rate, full scale,
        descriptor, units, mapping and vendor keys.
    overwrite
        Replace an existing file; otherwise an existing file raises :class:`InputError`.
    full_scale_V, float32
        RPC III only, without template: the int16 full scale (V), or float32 samples.

    Raises
    ------
    InputError
        Unknown extension, existing file, template mismatch.
    UnsafeDriveError
        A sample beyond the RPC III full scale (never clipped silently).
    """
    path = Path(path)
    suffix = _suffix(path, DRIVE_EXTENSIONS)
    if not overwrite and path.exists():
        raise InputError("drive file exists (use --force to overwrite)", path)
    if suffix == ".csv":
        write_drive_csv(path, drive, overwrite=overwrite)
        return
    data = drive_file_bytes(drive, template=template, full_scale_V=full_scale_V, float32=float32)
    atomic_write_bytes(path, data, overwrite=overwrite)


def read_drive(path: str | Path, *, channel: int | str | None = None) -> DriveSignal:
    """Read a drive, the format chosen by extension (``.csv`` or RPC III).

    For an RPC III file with several channels, ``channel`` (1-based number or
    descriptor) picks the drive; with one channel it may be omitted.
    """
    path = Path(path)
    suffix = _suffix(path, DRIVE_EXTENSIONS)
    if suffix == ".csv":
        return read_drive_csv(path)
    parsed = read_rpc3(path)
    if channel is None:
        if len(parsed.channels) != 1:
            raise InputError(
                f"file has {len(parsed.channels)} channels; say which one is the drive", path
            )
        channel = 1
    chosen = parsed.channel(channel)
    metadata = {
        "rpc3_time_type": parsed.header.get("TIME_TYPE", ""),
        "rpc3_channel": chosen.name,
        "rpc3_units": chosen.units,
    }
    unit = chosen.units.strip().lower()
    factor = {"v": 1.0, "volt": 1.0, "volts": 1.0, "": 1.0, "mv": 1e-3}.get(unit)
    if factor is None:
        raise InputError(f"channel {chosen.name!r} is in {chosen.units!r}, not volts", path)
    time_s = np.arange(chosen.values.size) * parsed.dt_s
    return DriveSignal(time_s, chosen.values * factor, metadata, str(path))
