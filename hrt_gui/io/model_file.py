"""The model file: an identified :class:`~hrt_gui.model.plant_model.PlantModel` as JSON.

Human-readable and schema-versioned; every command that needs a model reads it::

    {
      "schema_version": 1,
      "format": "hrt_gui plant model",
      "units": {"omega1": "rad/s", ...},
      "omega1": 880.0, "zeta1": 0.7, "delay": 0.0013,        # valve, eq. 4 (SI)
      "omega2": 1395.6, "zeta20": 0.0, "zeta21": 0.079,      # actuator, eq. 15
      "c1": 0.5,                                             # load factor, eq. 19
      "calibration": {"drive_V": [...], "velocity_m_s": [...]},
      "c1_by_velocity": {"velocity_m_s": [...], "c1": [...]},
      "machine": {"A1": ..., ...},          # the machine description it started from
      "fits": {"shut_valve": {"fit_percent": ..., ...}, ...},
      "provenance": {"records": {...SHA-256...}, "date": ..., "software": ...}
    }

``format`` is written for the reader's benefit and ignored on reading; ``units``, if
given, must name the parameters in this software's units. An unknown key anywhere
(top level, ``units``, ``calibration``, ``machine``) is refused with the nearest known
one (:func:`hrt_gui.validation.check_known_keys`).

Every number is checked against the plausible ranges of :mod:`hrt_gui.validation`
(``omega2 = 1e-300`` is refused by name, not left to fail in a matrix inversion), the
JSON is parsed with its depth and integer-length limits, and tables are at most
:data:`MAX_TABLE_POINTS` long.
``machine.drive_full_scale`` is the one source of the drive full scale every drive is
checked against; above :data:`MAX_PLAUSIBLE_FULL_SCALE_V` it is refused unless the
operator confirms that very value (``confirmed_full_scale_V``, CLI
``--confirm-full-scale``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_write_text
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.parameters import MachineParameters
from hrt_gui.model.plant_model import MODEL_PARAMETER_UNITS, SPOOL_RATE_UNIT, PlantModel
from hrt_gui.validation import (
    PARAMETER_RANGES,
    QUANTITY_RANGES,
    check_known_keys,
    check_number,
    loads_json,
    loads_toml,
)

SCHEMA_VERSION = 1
FORMAT_NAME = "hrt_gui plant model"
_OPTIONAL = ("spool_rate_per_s", "c1_by_velocity", "fits", "provenance", "format", "units")
#: Units of every scalar the file may hold: the parameters and the optional spool rate.
_UNITS = {**MODEL_PARAMETER_UNITS, "spool_rate_per_s": SPOOL_RATE_UNIT}
#: Largest drive full scale accepted without the operator's confirmation: the usual
#: +-10 V servo-valve command range.
MAX_PLAUSIBLE_FULL_SCALE_V = 10.0
_KNOWN = ("schema_version", *MODEL_PARAMETER_UNITS, "calibration", "machine", *_OPTIONAL)

#: Longest calibration or c1 table accepted (identification writes a few dozen points).
MAX_TABLE_POINTS = 10_000

#: Machine keys whose range another check owns (the drive gate checks the full scale).
_MACHINE_UNCHECKED = {"drive_full_scale"}

#: A machine description is a few dozen lines.
_MAX_MACHINE_BYTES = 1024**2


def model_to_dict(model: PlantModel) -> dict[str, Any]:
    """The model as a JSON-ready dictionary (the model file's content)."""
    speeds = sorted(model.c1_by_velocity)
    data: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "format": FORMAT_NAME,
        "units": dict(MODEL_PARAMETER_UNITS),
        **model.parameters(),
        "calibration": model.calibration.to_dict(),
        "c1_by_velocity": {
            "velocity_m_s": [float(s) for s in speeds],
            "c1": [float(model.c1_by_velocity[s]) for s in speeds],
        },
        "machine": model.machine.to_dict(),
        "fits": model.fits,
        "provenance": model.provenance,
    }
    # JSON has no infinity: a model without a spool rate limit leaves the key out.
    if math.isfinite(model.spool_rate_per_s):
        data["units"]["spool_rate_per_s"] = SPOOL_RATE_UNIT
        data["spool_rate_per_s"] = float(model.spool_rate_per_s)
    return _jsonable(data)


def check_full_scale(
    value: float,
    source: str | Path | None,
    confirmed_full_scale_V: float | None = None,
    location: str | None = "key 'machine.drive_full_scale'",
) -> None:
    """Refuse a drive full scale that is not positive and finite, or implausibly large.

    Raises
    ------
    InputError
        ``value`` is not a positive finite number, or above
        :data:`MAX_PLAUSIBLE_FULL_SCALE_V` and not equal to ``confirmed_full_scale_V``.
    """
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"must be a positive number, got {value!r}", source, location)
    if value > MAX_PLAUSIBLE_FULL_SCALE_V and not (
        confirmed_full_scale_V is not None
        and math.isclose(value, confirmed_full_scale_V, rel_tol=1e-9)
    ):
        raise InputError(
            f"drive full scale {value:g} V is above the plausible {MAX_PLAUSIBLE_FULL_SCALE_V:g} V"
            f" (confirm with --confirm-full-scale {value:g} if the valve amplifier takes it)",
            source,
            location,
        )


def model_from_dict(
    data: Any, source: str | Path | None = None, *, confirmed_full_scale_V: float | None = None
) -> PlantModel:
    """Build a model from a model-file dictionary, validating every key.

    ``confirmed_full_scale_V`` admits a drive full scale above
    :data:`MAX_PLAUSIBLE_FULL_SCALE_V` (see :func:`check_full_scale`).

    Raises
    ------
    InputError
        Naming the key that is missing, unknown, of the wrong type or invalid.
    """
    if not isinstance(data, dict):
        raise InputError("model file must hold a JSON object", source)
    version = data.get("schema_version")
    if version is None:
        raise InputError("missing key", source, "key 'schema_version'")
    if isinstance(version, bool) or not isinstance(version, int):
        raise InputError(f"must be an integer, got {version!r}", source, "key 'schema_version'")
    if version != SCHEMA_VERSION:
        raise InputError(
            f"unsupported schema_version {version} (this software reads {SCHEMA_VERSION})",
            source,
            "key 'schema_version'",
        )
    check_known_keys(data, _KNOWN, "the model file", source)
    _check_units(data.get("units"), source)
    values = {key: _number(data, key, source) for key in MODEL_PARAMETER_UNITS}
    if "spool_rate_per_s" in data:
        values["spool_rate_per_s"] = _number(data, "spool_rate_per_s", source)
    calibration = _table(data, source)
    machine_data = data.get("machine")
    if machine_data is None:
        raise InputError("missing key", source, "key 'machine'")
    if not isinstance(machine_data, dict):
        raise InputError("must be an object of machine parameters", source, "key 'machine'")
    _check_machine_numbers(machine_data, source, "key 'machine.{}'")
    try:
        machine = MachineParameters.from_dict(machine_data, source)
    except InputError as exc:
        if exc.location is None:  # an unknown key: the reason names it
            raise InputError(exc.reason, source, "key 'machine'") from None
        inner = exc.location.removeprefix("key '").removesuffix("'")
        raise InputError(exc.reason, source, f"key 'machine.{inner}'") from None
    check_full_scale(machine.drive_full_scale, source, confirmed_full_scale_V)
    c1_by_velocity = _c1_table(data.get("c1_by_velocity"), source)
    fits = data.get("fits", {})
    provenance = data.get("provenance", {})
    for key, value in (("fits", fits), ("provenance", provenance)):
        if not isinstance(value, dict):
            raise InputError("must be an object", source, f"key '{key}'")
    try:
        return PlantModel(
            **values,
            calibration=calibration,
            machine=machine,
            c1_by_velocity=c1_by_velocity,
            fits=fits,
            provenance=provenance,
        )
    except InputError as exc:
        raise InputError(exc.reason, source, exc.location) from None


def write_model(path: str | Path, model: PlantModel, *, overwrite: bool = True) -> None:
    """Write the model file atomically (indented JSON, UTF-8)."""
    text = json.dumps(model_to_dict(model), indent=2, ensure_ascii=False, allow_nan=False)
    atomic_write_text(path, text + "\n", overwrite=overwrite)


#: Extensions read as a project file (its model) by :func:`read_model`.
PROJECT_SUFFIXES = (".h5", ".hdf5")


def read_model(path: str | Path, *, confirmed_full_scale_V: float | None = None) -> PlantModel:
    """Read and validate a model file, or the model of a project file (``.h5``).

    ``confirmed_full_scale_V``: see :func:`check_full_scale`. Every ``--model`` option and the GUI's
    *Import model…* read through this, so a model moves between the GUI (project or
    exported ``model.json``) and the CLI.

    Raises
    ------
    InputError
        If the file is missing or not JSON (naming the line), or a key is missing,
        unknown or invalid (naming the key); for a project, if it is damaged or holds
        no model.
    """
    path = Path(path)
    if path.suffix.lower() in PROJECT_SUFFIXES:
        return _project_model(path, confirmed_full_scale_V)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read file ({exc})", path) from None
    return model_from_dict(
        loads_json(text, path), path, confirmed_full_scale_V=confirmed_full_scale_V
    )


def read_machine_description(path: str | Path) -> MachineParameters:
    """Read an operator's machine description TOML, every number range-checked.

    The same keys as :meth:`MachineParameters.from_toml`, parsed with the limits of
    :mod:`hrt_gui.validation` (huge integers, nesting) and each parameter checked against
    :data:`~hrt_gui.validation.PARAMETER_RANGES` before the description is built.

    Raises
    ------
    InputError
        Naming the file and the key.
    """
    path = Path(path)
    try:
        if path.stat().st_size > _MAX_MACHINE_BYTES:
            raise InputError(f"file is larger than the {_MAX_MACHINE_BYTES} bytes allowed", path)
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read file ({exc})", path) from None
    data = loads_toml(text, path)
    _check_machine_numbers(data, path, "key '{}'")
    return MachineParameters.from_dict(data, path)


def _check_machine_numbers(data: dict[str, Any], source: str | Path | None, where: str) -> None:
    for key, value in data.items():
        if key in PARAMETER_RANGES and key not in _MACHINE_UNCHECKED:
            low, high, unit = PARAMETER_RANGES[key]
            check_number(value, low, high, unit, source, where.format(key))


def read_project_model(
    handle: Any, source: str, *, confirmed_full_scale_V: float | None = None
) -> PlantModel | None:
    """The model of an open project file (its ``/model`` group), or None if it has none.

    The same reading as :func:`hrt_gui.io.project.load_project`'s, without the
    records, for ``--model project.h5`` (this module cannot import the project module,
    which imports it).

    Raises
    ------
    InputError
        A model group without ``model_json``, or a model that is not valid.
    """
    import h5py

    from hrt_gui.io.hdf5 import _attr_text, child, read_attr

    group = child(handle, "model", source, required=False)
    if group is None:
        return None
    text = read_attr(group, "model_json", None) if isinstance(group, h5py.Group) else None
    if text is None:
        raise InputError("model group has no model_json", source, "/model")
    try:
        data = loads_json(_attr_text(text), source)
    except InputError as exc:
        raise InputError(exc.reason, source, "/model") from None
    try:
        return model_from_dict(data, source, confirmed_full_scale_V=confirmed_full_scale_V)
    except InputError as exc:
        raise InputError(exc.reason, source, exc.location or "model") from None
    except (TypeError, ValueError, KeyError, AttributeError, RecursionError) as exc:
        raise InputError(f"invalid model ({str(exc)[:80]})", source, "model") from None


def _project_model(path: Path, confirmed_full_scale_V: float | None) -> PlantModel:
    # Only the model is read, not the project's records.
    from hrt_gui.io.hdf5 import check_root, open_h5

    with open_h5(path) as (handle, source, _limits):
        check_root(handle, "project", source)
        model = read_project_model(handle, source, confirmed_full_scale_V=confirmed_full_scale_V)
    if model is None:
        raise InputError("project holds no model (identify one first)", path)
    return model


def _number(data: dict[str, Any], key: str, source: str | Path | None) -> float:
    if key not in data:
        raise InputError("missing key", source, f"key '{key}'")
    low, high, unit = PARAMETER_RANGES[key]
    return check_number(data[key], low, high, unit, source, f"key '{key}'")


def _number_list(
    value: Any, source: str | Path | None, location: str, kind: str | None = None
) -> np.ndarray:
    """A list of finite numbers, each in ``QUANTITY_RANGES[kind]`` (or ``PARAMETER_RANGES``)."""
    if not isinstance(value, list):
        raise InputError("must be a list of numbers", source, location)
    if len(value) > MAX_TABLE_POINTS:
        raise InputError(
            f"has {len(value)} values, more than the {MAX_TABLE_POINTS} allowed", source, location
        )
    low, high, unit = {**PARAMETER_RANGES, **QUANTITY_RANGES}.get(
        kind or "", (-math.inf, math.inf, "")
    )
    for position, item in enumerate(value):
        check_number(item, low, high, unit, source, f"{location}, item {position}")
    return np.asarray(value, dtype=np.float64)


def _table(data: dict[str, Any], source: str | Path | None) -> CalibrationTable:
    table = data.get("calibration")
    if table is None:
        raise InputError("missing key", source, "key 'calibration'")
    if not isinstance(table, dict):
        raise InputError(
            "must be an object with drive_V and velocity_m_s lists", source, "key 'calibration'"
        )
    check_known_keys(table, ("drive_V", "velocity_m_s"), "calibration", source)
    arrays = []
    for key in ("drive_V", "velocity_m_s"):
        if key not in table:
            raise InputError("missing key", source, f"key 'calibration.{key}'")
        kind = "drive" if key == "drive_V" else "velocity"
        arrays.append(_number_list(table[key], source, f"key 'calibration.{key}'", kind))
    try:
        return CalibrationTable(arrays[0], arrays[1])
    except InputError as exc:
        raise InputError(exc.reason, source, "key 'calibration'") from None


def _check_units(units: Any, source: str | Path | None) -> None:
    """``units`` may be left out; if given, its keys and units must be this software's.

    A unit other than the one the values are read in (``"omega2": "Hz"``) is refused:
    the file's author meant something this reader would silently take otherwise.
    """
    if units is None:
        return
    if not isinstance(units, dict):
        raise InputError("must be an object of parameter units", source, "key 'units'")
    check_known_keys(units, _UNITS, "units", source)
    for key, unit in units.items():
        if unit != _UNITS[key]:
            raise InputError(
                f"unit {unit!r} of {key} differs from the {_UNITS[key]!r}"
                " this software reads (convert the value and the unit)",
                source,
                f"key 'units.{key}'",
            )


def _c1_table(value: Any, source: str | Path | None) -> dict[float, float]:
    if value is None:
        return {}
    location = "key 'c1_by_velocity'"
    if not isinstance(value, dict) or set(value) != {"velocity_m_s", "c1"}:
        raise InputError("must be an object with velocity_m_s and c1 lists", source, location)
    speeds = _number_list(
        value["velocity_m_s"], source, "key 'c1_by_velocity.velocity_m_s'", "velocity"
    )
    c1 = _number_list(value["c1"], source, "key 'c1_by_velocity.c1'", "c1")
    if speeds.size != c1.size:
        raise InputError(f"{speeds.size} velocities but {c1.size} c1 values", source, location)
    if np.any(c1 < 0) or np.any(speeds < 0):
        raise InputError("velocities and c1 values must not be negative", source, location)
    if np.unique(speeds).size != speeds.size:
        raise InputError("velocities must be distinct", source, location)
    return {float(s): float(c) for s, c in zip(speeds, c1, strict=True)}


def _jsonable(value: Any) -> Any:
    """Plain JSON types: numpy scalars/arrays converted, inf/NaN as null, keys as text."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        value = float(value)
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)
