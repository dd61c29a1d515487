"""Project files: machine description, model, records and iterations in one HDF5 file.

Layout (``file_kind = "project"``, see ``docs/file-formats.md``)::

    /                       format_version, file_kind, creator, NX_class=NXroot
    /machine                NXcollection: one scalar dataset per MachineParameters key (units)
    /model                  attrs model_json (the model file's JSON, authoritative),
                            schema_version; scalar datasets omega1 ... c1 (units);
                            calibration/drive_V, calibration/velocity_m_s
    /records/<name>         NXentry (record layout of hrt_gui.io.hdf5), attr role
    /iterations/<NNNN>      attrs index, settings_json, metrics_json, exports_json,
                            run_json (method, parent, window, shot log; optional);
                            drive (NXentry), record (NXentry, optional)
    /settings               attr settings_json

Settings, metrics and model are JSON text (data only: never pickle, never eval).
:func:`save_project` builds the file in memory, writes it to a temporary file beside the
target and renames it over the old one, so a crash or a full disk leaves the previous
project intact (:mod:`hrt_gui.io.atomic`).

Every object is protected by a checksum: HDF5 1.10 object headers (groups, attributes,
links) carry one, record channels are chunked with Fletcher-32, and the scalar datasets
use the compact layout so their values live inside the checksummed header. Reading
treats an object whose link exists but cannot be opened as damage and names it
(:func:`hrt_gui.io.hdf5.child`), so a damaged model is an error, never "no model" that
the next save would drop for good.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.io import model_file
from hrt_gui.io.atomic import atomic_write_bytes, check_target
from hrt_gui.io.hdf5 import (
    _attr_text,
    _group,
    _Limits,
    check_root,
    child,
    child_names,
    h5_bytes,
    open_h5,
    read_attr,
    read_drive_group,
    read_record_group,
    set_root_attributes,
    set_text,
    write_drive_group,
    write_record_group,
)
from hrt_gui.io.runs import IterationRun, run_meta_from_dict, run_meta_to_dict, sha256_file
from hrt_gui.model.parameters import PARAMETER_UNITS, MachineParameters
from hrt_gui.model.plant_model import MODEL_PARAMETER_UNITS, PlantModel
from hrt_gui.record import Record

__all__ = [
    "IterationEntry",
    "IterationRun",
    "Project",
    "load_project",
    "project_bytes",
    "salvage_project",
    "save_project",
    "sha256_file",
]

MODEL_SCHEMA_VERSION = model_file.SCHEMA_VERSION


#: The iteration type of earlier versions; one run type serves projects, history and GUI.
IterationEntry = IterationRun


@dataclass
class Project:
    """Everything an operator works on for one machine.

    Attributes
    ----------
    machine
        The machine description (datasheet), or ``None`` before one is chosen.
    records
        ``name -> (role, Record)``; roles such as ``"calibration"``, ``"shut_valve"``,
        ``"square_wave"``, ``"specimen"``, ``"test"``.
    model
        The identified plant model, if any.
    iterations
        Learning iterations in order (:class:`hrt_gui.io.runs.IterationRun`, each with
        its shot log).
    settings
        Free JSON-compatible settings (GUI state, defaults).
    """

    machine: MachineParameters | None = None
    records: dict[str, tuple[str, Record]] = field(default_factory=dict)
    model: PlantModel | None = None
    iterations: list[IterationRun] = field(default_factory=list)
    settings: dict[str, Any] = field(default_factory=dict)


# ------------------------------------------------------------------ JSON and model dicts
def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "to_dict"):
        return value.to_dict()
    return str(value)


def to_json(value: Any, what: str) -> str:
    """JSON text of settings/metrics; NaN and infinity are refused (not valid JSON)."""
    try:
        return json.dumps(value, default=_jsonable, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{what} cannot be stored as JSON ({exc})") from None


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not allowed")


def from_json(text: str, what: str, source: str) -> Any:
    """Parse stored JSON text, naming the part of the project on failure."""
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except (ValueError, RecursionError) as exc:
        raise InputError(f"malformed JSON ({str(exc)[:80]})", source, what) from None


def model_to_dict(model: PlantModel) -> dict[str, Any]:
    """The model as the model file's JSON dictionary (:mod:`hrt_gui.io.model_file`)."""
    return model_file.model_to_dict(model)


def model_from_dict(data: Any, source: str | None = None) -> PlantModel:
    """Build a :class:`PlantModel` from a model-file dictionary, validating it.

    Any failure, including an unexpected exception on hostile content, is an
    :class:`InputError` naming the project file and ``model``.
    """
    try:
        return model_file.model_from_dict(data, source)
    except InputError as exc:
        raise InputError(exc.reason, source, exc.location or "model") from None
    except (TypeError, ValueError, KeyError, AttributeError, RecursionError) as exc:
        raise InputError(f"invalid model ({str(exc)[:80]})", source, "model") from None


# ------------------------------------------------------------------------- writing
def _scalar(group: h5py.Group, name: str, value: float, unit: str) -> None:
    # Compact layout: the value sits in the object header, under its checksum (a
    # contiguous scalar has none, and a flipped bit would silently change A1 or Ps0).
    # h5py's create_dataset ignores a compact layout request, hence the low-level call.
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_layout(h5py.h5d.COMPACT)
    space = h5py.h5s.create(h5py.h5s.SCALAR)
    dataset_id = h5py.h5d.create(
        group.id, name.encode("utf-8"), h5py.h5t.IEEE_F64LE, space, dcpl=dcpl
    )
    dataset = h5py.Dataset(dataset_id)
    dataset[()] = np.float64(value)
    set_text(dataset, "units", unit)


def _write(handle: h5py.File, project: Project) -> None:
    set_root_attributes(handle, "project")
    if project.machine is not None:
        machine = handle.create_group("machine")
        set_text(machine, "NX_class", "NXcollection")
        for key, value in project.machine.to_dict().items():
            _scalar(machine, key, value, PARAMETER_UNITS[key])
    if project.model is not None:
        model = handle.create_group("model")
        set_text(model, "NX_class", "NXcollection")
        set_text(model, "model_json", to_json(model_to_dict(project.model), "model"))
        model.attrs["schema_version"] = np.int32(MODEL_SCHEMA_VERSION)
        for key, value in project.model.parameters().items():
            _scalar(model, key, value, MODEL_PARAMETER_UNITS[key])
        calibration = model.create_group("calibration")
        for key, unit in (("drive_V", "V"), ("velocity_m_s", "m/s")):
            dataset = calibration.create_dataset(key, data=getattr(project.model.calibration, key))
            set_text(dataset, "units", unit)
    records = handle.create_group("records")
    for name, (role, record) in project.records.items():
        _check_name(name)
        entry = write_record_group(records, name, record)
        set_text(entry, "role", str(role))
    if project.records:
        set_text(handle, "default", f"records/{next(iter(project.records))}")
    iterations = handle.create_group("iterations")
    for entry in project.iterations:
        group = iterations.create_group(f"{int(entry.index):04d}")
        group.attrs["index"] = np.int64(entry.index)
        # The method stays among the settings and the error figures among the metrics, so
        # files read by earlier versions keep their meaning.
        settings = {"method": entry.method, **entry.settings}
        set_text(group, "settings_json", to_json(settings, "iteration settings"))
        set_text(group, "metrics_json", to_json(entry.all_metrics(), "iteration metrics"))
        set_text(group, "run_json", to_json(run_meta_to_dict(entry), "iteration run"))
        set_text(group, "exports_json", to_json(entry.exports, "iteration exports"))
        write_drive_group(group, "drive", entry.drive)
        if entry.record is not None:
            write_record_group(group, "record", entry.record)
    settings = handle.create_group("settings")
    set_text(settings, "settings_json", to_json(project.settings, "project settings"))


def _check_name(name: str) -> None:
    if not isinstance(name, str) or not name.strip() or "/" in name or name in (".", ".."):
        raise InputError(f"record name {name!r} is not allowed (no '/', not empty)")


def save_project(path: str | Path, project: Project) -> None:
    """Save a project atomically (built in memory, temp file beside ``path``, rename).

    Raises
    ------
    InputError
        For a record name with ``/``, settings that are not JSON-compatible, a target
        that is not a regular file or a missing folder; the old file is then untouched.
    WriteError
        For a full disk, a quota, a read-only or unwritable folder; the old file is then
        untouched and no temp file is left.
    """
    names = [f"{int(e.index):04d}" for e in project.iterations]
    if len(set(names)) != len(names):
        raise InputError("iteration indices must be unique")
    for name in project.records:
        _check_name(name)

    check_target(path, overwrite=True)  # a FIFO or folder fails before the work
    atomic_write_bytes(path, project_bytes(project))


def project_bytes(project: Project) -> bytes:
    """The bytes of a project file, built in memory."""
    return h5_bytes(lambda handle: _write(handle, project))


# ------------------------------------------------------------------------- reading
def _read_machine(handle: h5py.File, src: str, limits: _Limits) -> MachineParameters | None:
    group = child(handle, "machine", src, required=False)
    if group is None:
        return None
    if not isinstance(group, h5py.Group):
        raise InputError("is not a group", src, "/machine")
    values: dict[str, Any] = {}
    for key in child_names(group, src):
        item = child(group, key, src)
        if not isinstance(item, h5py.Dataset) or item.shape != () or item.dtype.kind not in "fiu":
            raise InputError("must be a scalar number", src, f"/machine/{key}")
        values[key] = float(item[()])
    return MachineParameters.from_dict(values, src)


def _read_model(handle: h5py.File, src: str) -> PlantModel | None:
    group = child(handle, "model", src, required=False)
    if group is None:
        return None
    text = read_attr(group, "model_json", None) if isinstance(group, h5py.Group) else None
    if text is None:
        raise InputError("model group has no model_json", src, "/model")
    return model_from_dict(from_json(_attr_text(text), "/model", src), src)


def _json_attr(group: h5py.Group, key: str, src: str, kind: type) -> Any:
    where = f"{group.name}@{key}"
    value = from_json(_attr_text(read_attr(group, key, "{}")), where, src)
    if not isinstance(value, kind):
        raise InputError(f"must be a JSON {kind.__name__}", src, where)
    return value


class _Parts:
    """Reads the parts of a project: strictly (first error raised) or salvaging.

    Salvaging keeps every part that reads completely and lists the others as problems,
    each an :class:`InputError` text naming the file and the object.
    """

    def __init__(self, src: str, salvage: bool) -> None:
        self.src = src
        self.salvage = salvage
        self.problems: list[str] = []

    def read(self, what: str, read: Any) -> Any:
        if not self.salvage:
            return read()
        try:
            return read()
        except InputError as exc:
            self.problems.append(str(exc))
        except Exception as exc:  # a damaged file can fail anywhere inside h5py
            self.problems.append(str(InputError(f"damaged ({type(exc).__name__})", self.src, what)))
        return None


def _read_iteration(iterations: h5py.Group, name: str, src: str, limits: _Limits) -> Any:
    where = f"/iterations/{name}"
    group = child(iterations, name, src)
    if not isinstance(group, h5py.Group):
        raise InputError("is not a group", src, where)
    index = read_attr(group, "index", None)
    if not isinstance(index, int | np.integer) or isinstance(index, bool):
        raise InputError("iteration index is missing or not an integer", src, where)
    exports = _json_attr(group, "exports_json", src, dict)
    if not all(isinstance(v, str) for v in exports.values()):
        raise InputError("exports must map paths to SHA-256 text", src, where)
    drive = read_drive_group(_group(group, "drive", src), f"{src}:{where}/drive", limits)
    record = None
    if child(group, "record", src, required=False) is not None:
        record = read_record_group(_group(group, "record", src), f"{src}:{where}/record", limits)
    # run_json (shot log, parent, window) came with the shot log; files without it read
    # with the defaults.
    meta = _json_attr(group, "run_json", src, dict)
    return IterationRun(
        int(index),
        drive,
        record,
        _json_attr(group, "settings_json", src, dict),
        _json_attr(group, "metrics_json", src, dict),
        exports,
        **run_meta_from_dict(meta, src, f"{where}@run_json"),
    )


def _read_record(records: h5py.Group, name: str, src: str, limits: _Limits) -> Any:
    entry = child(records, name, src)
    if not isinstance(entry, h5py.Group):
        raise InputError("is not a group", src, f"/records/{name}")
    role = _attr_text(read_attr(entry, "role", ""))
    return role, read_record_group(entry, f"{src}:/records/{name}", limits)


def _read(handle: h5py.File, src: str, limits: _Limits, parts: _Parts | None = None) -> Project:
    parts = parts or _Parts(src, salvage=False)
    check_root(handle, "project", src)  # not even salvage reads a foreign file
    project = Project(
        machine=parts.read("/machine", lambda: _read_machine(handle, src, limits)),
        model=parts.read("/model", lambda: _read_model(handle, src)),
    )
    records = parts.read("/records", lambda: child(handle, "records", src, required=False))
    if records is not None:
        names = parts.read("/records", lambda: child_names(_group(handle, "records", src), src))
        for name in names or []:
            found = parts.read(
                f"/records/{name}", lambda n=name: _read_record(records, n, src, limits)
            )
            if found is not None:
                project.records[name] = found
    iterations = parts.read("/iterations", lambda: child(handle, "iterations", src, required=False))
    if iterations is not None:
        names = parts.read(
            "/iterations", lambda: child_names(_group(handle, "iterations", src), src)
        )
        for name in names or []:
            entry = parts.read(
                f"/iterations/{name}", lambda n=name: _read_iteration(iterations, n, src, limits)
            )
            if entry is not None:
                project.iterations.append(entry)
        project.iterations.sort(key=lambda e: e.index)

    def settings() -> dict[str, Any] | None:
        if child(handle, "settings", src, required=False) is None:
            return None
        return _json_attr(_group(handle, "settings", src), "settings_json", src, dict)

    project.settings = parts.read("/settings", settings) or {}
    return project


def load_project(path: str | Path | bytes, *, source: str | None = None) -> Project:
    """Load a project file (or its bytes).

    Raises
    ------
    InputError
        For a missing, foreign, newer-version or malformed file, naming the file and
        the part (group or attribute) at fault.
    """
    with open_h5(path, source) as (handle, src, limits):
        return _read(handle, src, limits)


def salvage_project(
    path: str | Path | bytes, *, source: str | None = None
) -> tuple[Project, list[str]]:
    """What of a damaged project file reads completely, and what does not.

    Each part (machine, model, every record, every iteration, settings) is read on its
    own; a part that fails is left out and its error text listed. For a file whose
    parts all read, the list is empty and the project equals :func:`load_project`'s.

    Raises
    ------
    InputError
        If the file cannot be opened as an HDF5 project at all (nothing to salvage).
    """
    with open_h5(path, source) as (handle, src, limits):
        parts = _Parts(src, salvage=True)
        return _read(handle, src, limits, parts), parts.problems
