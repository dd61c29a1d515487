"""Drive signals to and from files, the format chosen by extension.

``.csv``: the project's ``time_s,drive_V`` form (:mod:`hrt_gui.io.csv_records`), exact.
``.drv``, ``.rsp``, ``.tim``, ``.rpc``: RPC III (:mod:`hrt_gui.io.rpc3`), written as
``TIME_TYPE=DRIVE``, int16 counts or float32, channel in V or mV (other units refused).

Reading is :func:`read_drive`. Writing is split so that nothing reaches the disk
unchecked: :func:`drive_encoding` says how a drive will be stored and
:class:`DriveEncoding` turns a drive into the file's exact bytes and decodes such bytes
back to volts; :func:`write_encoded_drive` puts bytes on disk. The only caller of the last
is the writing gate :func:`hrt_gui.learning.safety.gate.write_checked_drive`, which checks the
*decoded* bytes against the limits first (``io`` does not import ``learning``, so the gate
lives there).

Full scale of an RPC III drive: taken from ``template`` (the previous iteration's drive
file, whose header is copied so the controller accepts the new file), else from
``full_scale_V`` (the machine's, from the model), else
:data:`~hrt_gui.io.rpc3.DEFAULT_DRIVE_FULL_SCALE_V` (10 V). It never follows a drive's
metadata (a comment in a CSV is not a machine property) nor the data: a scale computed
from each drive's peak would change between iterations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hrt_gui.errors import InputError, UnsafeDriveError
from hrt_gui.io.atomic import atomic_write_bytes
from hrt_gui.io.csv_records import drive_to_csv_text, parse_csv_columns, read_drive_csv
from hrt_gui.io.rpc3 import (
    DEFAULT_DRIVE_FULL_SCALE_V,
    DEFAULT_INT_FULL_SCALE,
    Rpc3File,
    build_header,
    parse_rpc3,
    read_rpc3,
    rpc3_bytes,
)
from hrt_gui.record import DriveSignal

RPC3_EXTENSIONS = (".drv", ".rsp", ".tim", ".rpc")
DRIVE_EXTENSIONS = (".csv", *RPC3_EXTENSIONS)
#: Relative tolerance between a drive's sample interval and a template's DELTA_T
#: (``%.6E`` keeps seven significant digits, i.e. 5e-7 relative).
DT_RTOL = 2e-6
#: Volts per unit of the channel units a drive file may be in (lower case); an empty unit
#: is read as volts, as nCode leaves it.
VOLTS_PER_UNIT = {"v": 1.0, "volt": 1.0, "volts": 1.0, "": 1.0, "mv": 1e-3}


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
        full_scale_V = DEFAULT_DRIVE_FULL_SCALE_V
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
    """The bytes of an RPC III drive file in volts (options as :func:`drive_header`).

    Encoding only, no safety check: drive files reach the disk through
    :func:`hrt_gui.learning.safety.gate.write_checked_drive` alone.
    """
    header = drive_header(drive, **options)  # type: ignore[arg-type]
    return rpc3_bytes(header, [np.asarray(drive.drive_V, dtype=np.float64)], source=drive.source)


def unit_factor(units: str, source: str | Path | None, what: str = "channel") -> float:
    """Volts per file unit of a drive channel (``V`` or ``mV``); other units are refused."""
    factor = VOLTS_PER_UNIT.get(units.strip().lower())
    if factor is None:
        raise InputError(f"{what} is in {units!r}; a drive must be in V or mV", source)
    return factor


@dataclass(frozen=True)
class DriveEncoding:
    """How a drive is stored in one file: the format, the RPC III header, the units.

    :meth:`encode` gives the exact bytes of the file and :meth:`decode` reads such bytes
    back to volts, so that a check can judge what will be on disk rather than the
    floating-point drive it came from (quantisation, float32 rounding, mV units).

    Attributes
    ----------
    suffix
        ``.csv`` or an RPC III extension.
    header
        RPC III: the header the file is written with (``None`` for CSV).
    volts_per_unit
        RPC III: 1.0 for a channel in V, 1e-3 in mV.
    """

    suffix: str
    header: dict[str, str] | None = None
    volts_per_unit: float = 1.0

    @property
    def data_type(self) -> str:
        """``"CSV"``, ``"SHORT_INTEGER"`` (int16 counts) or ``"FLOATING_POINT"``."""
        if self.header is None:
            return "CSV"
        return self.header.get("DATA_TYPE", "SHORT_INTEGER").upper()

    @property
    def units(self) -> str:
        """The channel's unit as written in the file."""
        return "V" if self.header is None else self.header.get("UNITS.CHAN_1", "")

    @property
    def count_V(self) -> float:
        """One int16 count in volts (0 for CSV and float32)."""
        if self.data_type != "SHORT_INTEGER":
            return 0.0
        assert self.header is not None
        return float(self.header["SCALE.CHAN_1"]) * self.volts_per_unit

    @property
    def full_scale_V(self) -> float | None:
        """Largest magnitude an int16 file can hold, V; ``None`` for CSV and float32."""
        if self.data_type != "SHORT_INTEGER":
            return None
        assert self.header is not None
        counts = min(int(float(self.header.get("INT_FULL_SCALE", "32767"))), 32767)
        return counts * self.count_V

    def resolution_V(self, magnitude_V: float) -> float:
        """Largest rounding error of a value up to ``magnitude_V`` volts, V."""
        if self.data_type == "SHORT_INTEGER":
            return 0.5 * self.count_V
        if self.data_type == "FLOATING_POINT":
            # Half an ulp of float32 (24-bit mantissa), with the unit conversion's rounding.
            return 2.0 * abs(magnitude_V) * 2.0**-24
        return 0.0

    def encode(self, drive: DriveSignal) -> bytes:
        """The file's bytes.

        Raises
        ------
        UnsafeDriveError
            A sample is not finite, beyond float32, or beyond the int16 full scale.
        """
        values = np.asarray(drive.drive_V, dtype=np.float64)
        bad = ~np.isfinite(values)
        if np.any(bad):
            raise UnsafeDriveError(
                f"drive is not finite at sample {int(np.flatnonzero(bad)[0])}", drive.source
            )
        if self.header is None:
            return drive_to_csv_text(drive).encode("utf-8")
        stored = values / self.volts_per_unit
        if self.data_type == "FLOATING_POINT" and stored.size:
            peak = float(np.max(np.abs(stored)))
            if peak > float(np.finfo(np.float32).max):
                raise UnsafeDriveError(
                    f"drive reaches {peak:.4g} {self.units}, beyond float32", drive.source
                )
        return rpc3_bytes(self.header, [stored], source=drive.source)

    def decode(self, data: bytes, source: str | Path | None = None) -> DriveSignal:
        """Read bytes written by :meth:`encode` back to a drive in volts."""
        if self.header is None:
            text = data.decode("utf-8")
            return drive_from_csv_text(text, source)
        return drive_from_rpc3(parse_rpc3(data, source), None, source)


def drive_encoding(
    path: str | Path,
    dt_s: float,
    *,
    template: str | Path | Rpc3File | dict[str, str] | None = None,
    full_scale_V: float = DEFAULT_DRIVE_FULL_SCALE_V,
    float32: bool = False,
) -> DriveEncoding:
    """The encoding a drive written to ``path`` gets (format by extension).

    Parameters
    ----------
    path
        Destination; ``.csv`` or an RPC III extension.
    dt_s
        The drive's sample interval (checked against a template's ``DELTA_T``).
    template
        RPC III: the previous drive file whose header the new file keeps.
    full_scale_V
        RPC III without template: the int16 full scale, V (the machine's, never a
        drive's metadata).
    float32
        RPC III: float32 samples instead of int16 counts.

    Raises
    ------
    InputError
        Unknown extension, a template with several channels, another ``DELTA_T``, or a
        channel unit other than V or mV.
    """
    path = Path(path)
    suffix = _suffix(path, DRIVE_EXTENSIONS)
    if suffix == ".csv":
        return DriveEncoding(suffix)
    probe = DriveSignal(np.arange(2) * dt_s, np.zeros(2))
    header = drive_header(probe, template=template, full_scale_V=full_scale_V, float32=float32)
    name = _template_header(template)[1] if template is not None else str(path)
    factor = unit_factor(header.get("UNITS.CHAN_1", ""), name, "template channel")
    return DriveEncoding(suffix, header, factor)


def template_full_scale_V(template: str | Path | Rpc3File | dict[str, str]) -> float | None:
    """Full scale of an int16 drive template in volts (``None`` for a float32 template).

    ``INT_FULL_SCALE`` counts times ``SCALE.CHAN_1`` in the channel's unit (V or mV).
    """
    header, name = _template_header(template)
    if header.get("DATA_TYPE", "SHORT_INTEGER").upper() != "SHORT_INTEGER":
        return None
    factor = unit_factor(header.get("UNITS.CHAN_1", ""), name, "template channel")
    try:
        scale = float(header["SCALE.CHAN_1"])
        counts = min(int(float(header.get("INT_FULL_SCALE", "32767"))), 32767)
    except (KeyError, ValueError):
        raise InputError("template has no valid SCALE.CHAN_1/INT_FULL_SCALE", name) from None
    if not (math.isfinite(scale) and scale > 0):
        raise InputError(f"template scale {scale} is not positive", name)
    return counts * scale * factor


def write_encoded_drive(path: str | Path, data: bytes, *, overwrite: bool = False) -> None:
    """Put the bytes of a checked drive file on disk atomically.

    Only :func:`hrt_gui.learning.safety.gate.write_checked_drive` calls this, with bytes it has
    decoded and checked; it is the one place a drive file is created.

    Raises
    ------
    InputError
        Unknown extension, or the file exists and ``overwrite`` is false.
    """
    path = Path(path)
    _suffix(path, DRIVE_EXTENSIONS)
    if not overwrite and path.exists():
        raise InputError("drive file exists (use --force to overwrite)", path)
    atomic_write_bytes(path, data, overwrite=overwrite)


def drive_from_csv_text(text: str, source: str | Path | None = None) -> DriveSignal:
    """A drive from the text of a drive CSV (as :func:`read_drive_csv`)."""
    names, data, metadata, _ = parse_csv_columns(text, source)
    for name in ("time_s", "drive_V"):
        if name not in names:
            raise InputError(f"column '{name}' is missing", source)
    return DriveSignal(
        data[:, names.index("time_s")],
        data[:, names.index("drive_V")],
        metadata,
        None if source is None else str(source),
    )


def drive_from_rpc3(
    parsed: Rpc3File, channel: int | str | None, source: str | Path | None
) -> DriveSignal:
    """The drive channel of a parsed RPC III file, in volts (V or mV channels only)."""
    if channel is None:
        if len(parsed.channels) != 1:
            raise InputError(
                f"file has {len(parsed.channels)} channels; say which one is the drive", source
            )
        channel = 1
    chosen = parsed.channel(channel)
    metadata = {
        "rpc3_time_type": parsed.header.get("TIME_TYPE", ""),
        "rpc3_channel": chosen.name,
        "rpc3_units": chosen.units,
    }
    factor = unit_factor(chosen.units, source, f"channel {chosen.name!r}")
    time_s = np.arange(chosen.values.size) * parsed.dt_s
    return DriveSignal(
        time_s, chosen.values * factor, metadata, None if source is None else str(source)
    )


def read_drive(path: str | Path, *, channel: int | str | None = None) -> DriveSignal:
    """Read a drive, the format chosen by extension (``.csv`` or RPC III).

    For an RPC III file with several channels, ``channel`` (1-based number or
    descriptor) picks the drive; with one channel it may be omitted. A channel in mV is
    converted to volts; any other unit is refused.
    """
    path = Path(path)
    suffix = _suffix(path, DRIVE_EXTENSIONS)
    if suffix == ".csv":
        return read_drive_csv(path)
    return drive_from_rpc3(read_rpc3(path), channel, path)
