"""Channel mapping and unit conversion shared by the CSV, RPC III and TDMS importers.

Controllers name and scale channels their own way ("Load [kN]", "Stroke" in mm, a
command in mV). An importer collects the file's columns as ``name -> (values, unit)``;
:func:`build_record` maps them onto the record's channels (``time_s``, ``drive_V``,
``position_m``, ``force_N``, ``velocity_m_s``, ``acceleration_m_s2``), converts units to
SI, applies sign flips and builds the validated :class:`~hrt_gui.record.Record`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.record import FloatArray, Record

#: SI unit of every record channel.
CHANNEL_UNITS: dict[str, str] = {
    "time_s": "s",
    "drive_V": "V",
    "position_m": "m",
    "force_N": "N",
    "velocity_m_s": "m/s",
    "acceleration_m_s2": "m/s^2",
}
REQUIRED = ("drive_V", "position_m", "force_N")

_G = 9.80665
#: Unit text (lower case, spaces removed) -> (SI unit, factor to SI).
UNIT_FACTORS: dict[str, tuple[str, float]] = {
    "s": ("s", 1.0), "sec": ("s", 1.0), "ms": ("s", 1e-3), "us": ("s", 1e-6),
    "µs": ("s", 1e-6), "μs": ("s", 1e-6), "min": ("s", 60.0),
    "v": ("V", 1.0), "mv": ("V", 1e-3), "volt": ("V", 1.0), "volts": ("V", 1.0),
    "m": ("m", 1.0), "mm": ("m", 1e-3), "cm": ("m", 1e-2), "um": ("m", 1e-6),
    "µm": ("m", 1e-6), "μm": ("m", 1e-6), "in": ("m", 0.0254), "inch": ("m", 0.0254),
    "n": ("N", 1.0), "kn": ("N", 1e3), "mn": ("N", 1e6), "dan": ("N", 10.0),
    "lbf": ("N", 4.4482216152605), "kgf": ("N", _G), "kip": ("N", 4448.2216152605),
    "m/s": ("m/s", 1.0), "mm/s": ("m/s", 1e-3), "mm/ms": ("m/s", 1.0), "cm/s": ("m/s", 1e-2),
    "m/min": ("m/s", 1 / 60), "in/s": ("m/s", 0.0254), "km/h": ("m/s", 1 / 3.6),
    "m/s^2": ("m/s^2", 1.0), "m/s2": ("m/s^2", 1.0), "m/s²": ("m/s^2", 1.0),
    "mm/s^2": ("m/s^2", 1e-3), "mm/s2": ("m/s^2", 1e-3), "g": ("m/s^2", _G),
}  # fmt: skip

#: Lower-case column names recognised for each channel when no mapping is given.
#: German names are those of common controller exports (Zeit, Weg, Kraft, Sollwert).
ALIASES: dict[str, tuple[str, ...]] = {
    "time_s": ("time_s", "time", "t", "zeit"),
    "drive_V": (
        "drive_v", "drive", "command", "cmd", "drive signal", "servo", "valve", "w",
        "sollwert", "soll", "stellsignal", "ventil",
    ),
    "position_m": (
        "position_m", "position", "displacement", "disp", "stroke", "lvdt", "y",
        "weg", "hub", "kolbenweg",
    ),
    "force_N": ("force_n", "force", "load", "kraft", "f"),
    "velocity_m_s": ("velocity_m_s", "velocity", "speed", "vel", "u", "geschwindigkeit"),
    "acceleration_m_s2": ("acceleration_m_s2", "acceleration", "accel", "acc", "beschleunigung"),
}  # fmt: skip

_UNIT_IN_NAME = re.compile(r"^(.*?)\s*[\[(]\s*([^\])]*?)\s*[\])]\s*$")


def split_name_unit(name: str) -> tuple[str, str]:
    """``"Load [kN]"`` -> ``("Load", "kN")``; ``"Load"`` -> ``("Load", "")``."""
    match = _UNIT_IN_NAME.match(name.strip())
    if match:
        return match.group(1).strip(), match.group(2).strip()
    return name.strip(), ""


def si_factor(
    unit: str, channel: str, source: str | None = None, where: str | None = None
) -> float:
    """Factor that converts ``unit`` to the SI unit of ``channel``.

    An empty unit means the column is already SI. Raises :class:`InputError` for an
    unknown unit or one of the wrong kind (``mm`` for a force).
    """
    text = unit.strip().replace(" ", "")
    if not text:
        return 1.0
    # "mN" (millinewton) and "MN" (meganewton) differ only in case.
    entry = ("N", 1e-3) if text == "mN" else UNIT_FACTORS.get(text.lower())
    if entry is None:
        raise InputError(f"unknown unit {unit!r}", source, where)
    si, factor = entry
    if si != CHANNEL_UNITS[channel]:
        raise InputError(
            f"unit {unit!r} is {si}, but {channel} needs {CHANNEL_UNITS[channel]}", source, where
        )
    return factor


@dataclass
class Column:
    """One imported column: its name in the file, values and unit as the file states it."""

    name: str
    values: FloatArray
    unit: str = ""


def _find(columns: Sequence[Column], key: str | int, source: str | None) -> Column:
    if isinstance(key, int) or (
        isinstance(key, str) and key.strip().isdigit() and not any(c.name == key for c in columns)
    ):
        index = int(key)
        if not 0 <= index < len(columns):
            raise InputError(f"no column {index} (file has {len(columns)})", source)
        return columns[index]
    for column in columns:
        if column.name == key:
            return column
    lowered = [c for c in columns if split_name_unit(c.name)[0].lower() == str(key).strip().lower()]
    if lowered:
        return lowered[0]
    names = ", ".join(repr(c.name) for c in columns[:20])
    raise InputError(f"no column named {key!r} (columns: {names})", source)


def auto_mapping(columns: Sequence[Column]) -> dict[str, str]:
    """Guess ``channel -> column name`` from the column names (see :data:`ALIASES`)."""
    found: dict[str, str] = {}
    used: set[str] = set()
    for channel, aliases in ALIASES.items():
        for alias in aliases:
            for column in columns:
                base = split_name_unit(column.name)[0].lower()
                if column.name not in used and (base == alias or column.name.lower() == alias):
                    found[channel] = column.name
                    used.add(column.name)
                    break
            if channel in found:
                break
    return found


def build_record(
    columns: Sequence[Column],
    *,
    mapping: Mapping[str, str | int] | None = None,
    units: Mapping[str, str] | None = None,
    flip: Sequence[str] = (),
    time_column: str | int | None = None,
    sample_rate_Hz: float | None = None,
    metadata: Mapping[str, str] | None = None,
    source: str | None = None,
) -> Record:
    """Map, convert and validate imported columns into a :class:`Record`.

    Parameters
    ----------
    columns
        The file's columns.
    mapping
        ``channel -> column name or 0-based index``; channels not given are guessed
        from the names (:func:`auto_mapping`).
    units
        ``column name -> unit`` overriding the units the file states (or lacks).
    flip
        Channels whose sign is inverted (after unit conversion), for controllers with
        another sign convention.
    time_column, sample_rate_Hz
        Either the time column (default: mapped ``time_s`` or guessed) or a stated
        sample rate (time then starts at 0). Giving a sample rate ignores any time column.

    Raises
    ------
    InputError
        Unknown channel, missing column, unknown or mismatched unit, non-finite value,
        bad time axis or a missing required channel.
    """
    units = dict(units or {})
    chosen: dict[str, Column] = {}
    for channel, key in (mapping or {}).items():
        if channel not in CHANNEL_UNITS:
            raise InputError(
                f"unknown channel {channel!r} (use one of {', '.join(CHANNEL_UNITS)})", source
            )
        chosen[channel] = _find(columns, key, source)
    if time_column is not None:
        chosen["time_s"] = _find(columns, time_column, source)
    guessed = auto_mapping([c for c in columns if c not in chosen.values()])
    for channel, name in guessed.items():
        chosen.setdefault(channel, _find(columns, name, source))
    for channel in flip:
        if channel not in CHANNEL_UNITS or channel == "time_s":
            raise InputError(f"cannot flip {channel!r}", source)
    values: dict[str, FloatArray] = {}
    for channel, column in chosen.items():
        if channel == "time_s" and sample_rate_Hz is not None:
            continue
        unit = units.get(column.name, column.unit or split_name_unit(column.name)[1])
        factor = si_factor(unit, channel, source, f"column {column.name!r}")
        data = np.asarray(column.values, dtype=np.float64) * factor
        if channel in flip:
            data = -data
        values[channel] = data
    missing = [c for c in REQUIRED if c not in values]
    if missing:
        names = ", ".join(repr(c.name) for c in columns[:20])
        raise InputError(
            f"no column for {missing[0]} (columns: {names}); map one explicitly"
            f" (import dialog, or --map {missing[0]}=COLUMN on the command line)",
            source,
        )
    n = values["drive_V"].size
    if sample_rate_Hz is not None:
        if not (math.isfinite(sample_rate_Hz) and sample_rate_Hz > 0):
            raise InputError(f"sample rate must be positive, got {sample_rate_Hz}", source)
        values["time_s"] = np.arange(n, dtype=np.float64) / sample_rate_Hz
    elif "time_s" not in values:
        raise InputError("no time column; give one or a sample rate", source)
    return Record(
        time_s=values["time_s"],
        drive_V=values["drive_V"],
        position_m=values["position_m"],
        force_N=values["force_N"],
        velocity_m_s=values.get("velocity_m_s"),
        acceleration_m_s2=values.get("acceleration_m_s2"),
        metadata=dict(metadata or {}),
        source=source,
    )
