"""The demo project: the virtual machine's datasheet, its records and a starting model.

A newcomer should see every panel working at once, so ``hrt-gui --demo`` (and the first
start) opens a project with the records of the identification procedure of Section 4.3:
calibration runs, a shut-valve test, square-wave tests and specimen tests. They are read
from the ``sample_data/`` folder when it exists, or simulated on the virtual machine
(:func:`hrt_gui.machine.procedures.standard_identification_set`) — the records only, the
simulator's truth stays inside :mod:`hrt_gui.machine`. The model starts from the
physical estimates (step 1 of Section 4.3), so each panel's fit has something to do.
Qt-free: the GUI runs :func:`build_demo` in a worker.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hrt_gui.errors import InputError
from hrt_gui.model.parameters import MachineParameters, load_reference_machine
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import Record
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report

#: Demo iteration case: the paper's Table 1, 5 m/s against a 50 kN specimen.
DEMO_TARGET_VELOCITY_M_S = 5.0
DEMO_BREAKING_FORCE_N = 50e3
ROLE_KEYS = ("calibration", "shut_valve", "square_wave", "specimen")
RECORD_SUFFIXES = (".csv", ".h5", ".hdf5", ".rsp", ".tim", ".tdms")


@dataclass
class DemoProject:
    """What the demo opens: machine, named records by role, model and settings."""

    machine: MachineParameters
    records: dict[str, tuple[str, Record]]
    model: PlantModel | None
    settings: dict[str, Any] = field(default_factory=dict)
    source: str = "simulated"


def sample_data_dir() -> Path | None:
    """``$HRT_SAMPLE_DATA`` or the checkout's ``sample_data/`` folder, if it has records."""
    candidates = []
    if os.environ.get("HRT_SAMPLE_DATA"):
        candidates.append(Path(os.environ["HRT_SAMPLE_DATA"]))
    candidates.append(Path(__file__).resolve().parents[2] / "sample_data")
    for folder in candidates:
        if folder.is_dir() and any(
            p.suffix.lower() in RECORD_SUFFIXES for p in folder.rglob("*") if p.is_file()
        ):
            return folder
    return None


def read_any_record(path: Path, observer: Any = None) -> Record:
    """Read a record file with the IO package's dispatcher (CSV reader as fallback).

    ``observer`` sees the record's channels as they are read
    (:class:`hrt_gui.io.hdf5.ReadObserver`).
    """
    try:
        from hrt_gui.io.records import read_record
    except ImportError:
        if path.suffix.lower() != ".csv":
            raise InputError("only CSV records can be read in this build", path) from None
        from hrt_gui.io.csv_records import read_record_csv

        return read_record_csv(path)  # the observer sees nothing; callers allow for that
    return read_record(path, observer=observer)


def role_of(path: Path, record: Record | None = None) -> str:
    """The identification role of a record file, from its metadata or its name."""
    if record is not None:
        role = record.metadata.get("role") or record.metadata.get("procedure")
        if role in ROLE_KEYS:
            return role
    text = "/".join(path.parts[-2:]).lower().replace("-", "_")
    for key in ("shut_valve", "square_wave", "calibration", "specimen"):
        if key in text or key.replace("_", "") in text:
            return key
    return "specimen" if record is not None and float(record.force_N.max()) > 1e3 else "calibration"


def load_sample_data(
    folder: Path, progress: ProgressCallback | None = None, cancel: CancelToken | None = None
) -> dict[str, tuple[str, Record]]:
    """Every record file below ``folder``, named by file stem, with its role."""
    files = sorted(p for p in folder.rglob("*") if p.suffix.lower() in RECORD_SUFFIXES)
    records: dict[str, tuple[str, Record]] = {}
    for i, path in enumerate(files):
        check(cancel)
        report(progress, i / max(1, len(files)), f"reading {path.name}")
        record = read_any_record(path)
        records[path.stem] = (role_of(path, record), record)
    return records


def simulate_records(
    seed: int = 0, progress: ProgressCallback | None = None, cancel: CancelToken | None = None
) -> dict[str, tuple[str, Record]]:
    """Run the standard identification procedures on the virtual machine."""
    from hrt_gui.machine import procedures
    from hrt_gui.machine.virtual_machine import VirtualMachine

    report(progress, 0.05, "simulating the identification tests on the virtual machine")
    check(cancel)
    sets = procedures.standard_identification_set(VirtualMachine.default(), seed)
    check(cancel)
    records: dict[str, tuple[str, Record]] = {}
    for role in ROLE_KEYS:
        for i, record in enumerate(sets.get(role, [])):
            name = demo_record_name(role, record, i)
            records[name if name not in records else f"{name} ({i + 1})"] = (role, record)
    return records


def demo_record_name(role: str, record: Record, index: int) -> str:
    """A readable name from what the procedure wrote into the record's metadata."""
    meta = record.metadata
    try:
        if role == "calibration" and "drive_level_V" in meta:
            return f"calibration {float(meta['drive_level_V']):+g} V"
        if role == "square_wave" and "mean_velocity_m_s" in meta:
            return f"square wave {float(meta['mean_velocity_m_s']):g} m s⁻¹"
        if role == "specimen" and "target_velocity_m_s" in meta:
            force = float(meta.get("breaking_force_N", "nan")) / 1e3
            return f"specimen {float(meta['target_velocity_m_s']):g} m s⁻¹ {force:g} kN"
    except ValueError:
        pass
    return f"{role.replace('_', ' ')} {index + 1}"


def build_demo(
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
    *,
    seed: int = 0,
    prefer_sample_data: bool = True,
) -> DemoProject:
    """The demo project (records from ``sample_data/`` or simulated, model from eq. 15)."""
    machine = load_reference_machine()
    folder = sample_data_dir() if prefer_sample_data else None
    if folder is not None:
        records = load_sample_data(folder, progress, cancel)
        source = str(folder)
    else:
        records = simulate_records(seed, progress, cancel)
        source = "simulated on the virtual machine"
    check(cancel)
    report(progress, 0.95, "physical estimates of the model (eq. 15)")
    from hrt_gui.gui.backend import initial_model

    model = initial_model(machine)
    settings = {
        "iteration": {
            "target_velocity_m_s": DEMO_TARGET_VELOCITY_M_S,
            "breaking_force_N": DEMO_BREAKING_FORCE_N,
            "method": "model-based",
            "c1": 1.0,
            "p": 0.7,
        },
        "demo": True,
    }
    report(progress, 1.0, "demo ready")
    return DemoProject(machine, records, model, settings, source)
