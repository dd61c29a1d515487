"""Shot intake: records a controller drops into a folder go into the project's shot log.

:class:`ShotIntake` polls a :class:`~hrt_gui.io.watch.FolderWatcher` and, for each new
complete record file:

1. reads it with the project's import profile (``settings["import_profiles"]``,
   :mod:`hrt_gui.io.import_options`): the one made from a file with the same names row,
   else the project's only profile, else auto-detection;
2. checks it against the drive just exported (:func:`check_drive_record`): the drive file
   given, else the drive of the run still waiting for its record;
3. when the pair is not refused, attaches the record to the waiting run (or appends a run
   with the exported drive) with both error figures (eq. 35 as written and hit → break,
   :func:`hrt_gui.signals.metrics.trial_errors`) and a shot log: date (UTC), the record's
   file, the check, the SHA-256 of the model in the project, and the operator fields of
   ``settings["shot_defaults"]`` (specimen, material, operator ... of the current batch);
4. saves the project (atomically).

A refused record is never attached to a drive it was not made with: it is kept among the
project's records under the role ``"refused"`` and reported, and the run stays waiting;
so is a record that arrives with no drive to check it against.
Nothing here sleeps or uses threads; the CLI loops with a sleep, the GUI with a QTimer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from hrt_gui.errors import InputError, RecordContentError
from hrt_gui.io.drives import read_drive
from hrt_gui.io.import_options import (
    PROJECT_SETTINGS_KEY,
    ImportOptions,
    ProfileStore,
    file_header,
    read_imported,
)
from hrt_gui.io.project import Project, load_project, model_to_dict, save_project, to_json
from hrt_gui.io.runs import IterationRun, ShotLog
from hrt_gui.io.watch import FolderWatcher
from hrt_gui.learning.drive_record_check import check_drive_record
from hrt_gui.record import DriveSignal, Record
from hrt_gui.signals.filters import DEFAULT_VELOCITY_CUTOFF_HZ, record_velocity
from hrt_gui.signals.metrics import trial_errors


@dataclass(frozen=True)
class IntakeResult:
    """What became of one record file.

    Attributes
    ----------
    path
        The record file.
    status
        ``"ok"``, ``"warning"`` or ``"refused"`` (the drive-record check), ``"unchecked"``
        (no drive to check against), ``"error"`` (the file could not be read) or
        ``"known"`` (the file is in the log already, or was refused before).
    run_index
        The run the record was attached to (``None`` when refused or unreadable).
    message
        One line for the operator.
    """

    path: Path
    status: str
    run_index: int | None
    message: str


def model_sha256(project: Project) -> str:
    """SHA-256 of the project model's JSON text (``"none"`` without a model)."""
    import hashlib

    if project.model is None:
        return "none"
    text = to_json(model_to_dict(project.model), "model")
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _target(project: Project, drive: DriveSignal | None, record: Record) -> float | None:
    sources: list[dict[str, Any]] = [project.settings or {}]
    if drive is not None:
        sources.append(drive.metadata)
    sources.append(record.metadata)
    for source in sources:
        value = source.get("target_velocity_m_s")
        if value not in (None, ""):
            try:
                return float(value)
            except (TypeError, ValueError):
                continue
    return None


def shot_figures(record: Record, target_m_s: float | None) -> dict[str, float]:
    """Both error figures of a record (empty without a target or a test in it)."""
    if target_m_s is None:
        return {}
    velocity = record_velocity(record, DEFAULT_VELOCITY_CUTOFF_HZ)
    try:
        errors = trial_errors(record.time_s, velocity, target_m_s, record.force_N)
    except RecordContentError:
        return {}
    return {
        "e_max_m_s": errors.eq35.e_max_m_s,
        "e_mean_m_s": errors.eq35.e_mean_m_s,
        "e_max_to_fracture_m_s": errors.hit_to_break.e_max_m_s,
        "e_mean_to_fracture_m_s": errors.hit_to_break.e_mean_m_s,
    }


def project_import_options(project: Project, path: str | Path) -> ImportOptions | None:
    """The options of the project's import profile for ``path`` (module docstring).

    Only the project's own profiles are used, so a shot is read the same way on every
    computer the project is opened on.

    Raises
    ------
    InputError
        For a malformed profile in the project settings.
    """
    profiles = (project.settings or {}).get(PROJECT_SETTINGS_KEY) or {}
    if not profiles:
        return None
    store = ProfileStore(project=profiles)
    for profile in store.project.values():
        try:
            if profile.header and file_header(path, profile.options) == profile.header:
                return profile.options
        except InputError:
            continue  # this profile's layout does not fit the file: try the next
    if len(store.project) == 1:
        return next(iter(store.project.values())).options
    return None


def _unique(project: Project, name: str) -> str:
    name = name.replace("/", "_").strip() or "record"
    unique, n = name, 2
    while unique in project.records:
        unique, n = f"{name} ({n})", n + 1
    return unique


@dataclass
class ShotIntake:
    """Import each new record of a watched folder into a project's shot log.

    Parameters
    ----------
    project_path
        The project file (read at every record, so edits made meanwhile are kept).
    folder
        The controller's export folder.
    drive_path
        The drive file just exported to the controller; default: the drive of the
        project's run still waiting for its record.
    settle_polls
        Polls a file must stay unchanged before it is taken (:class:`FolderWatcher`).
    """

    project_path: Path
    folder: Path
    drive_path: Path | None = None
    settle_polls: int = 2
    watcher: FolderWatcher = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.project_path = Path(self.project_path)
        if not self.project_path.is_file():
            raise InputError("project file does not exist", self.project_path)
        self.drive_path = None if self.drive_path is None else Path(self.drive_path)
        if self.drive_path is not None:
            read_drive(self.drive_path)  # a bad drive file fails before any record arrives
        self.watcher = FolderWatcher(Path(self.folder), settle_polls=self.settle_polls)

    def poll(self) -> list[IntakeResult]:
        """Look at the folder once; take every record that became complete."""
        return [self.take(path) for path in self.watcher.poll()]

    def take(self, path: str | Path) -> IntakeResult:
        """Import one record file into the project file (see the module docstring)."""
        project = load_project(self.project_path)
        result = take_record(project, path, self.drive_path, str(self.project_path))
        if result.status not in ("error", "known"):
            save_project(self.project_path, project)
        return result


def take_record(
    project: Project,
    path: str | Path,
    drive_path: str | Path | None = None,
    source: str | None = None,
) -> IntakeResult:
    """Import one record file into ``project`` in memory (see the module docstring).

    Parameters
    ----------
    project
        Changed in place: the waiting run gets the record, figures and shot log (or a
        run is appended); a refused record joins :attr:`Project.records`.
    path
        The record file.
    drive_path
        The drive file just exported (default: the waiting run's drive).
    source
        The project's name for messages.
    """
    path = Path(path)
    drive_path = None if drive_path is None else Path(drive_path)
    for run in project.iterations:
        if run.shot.record_source == str(path):
            return IntakeResult(path, "known", run.index, f"{path.name}: already in the log")
    if project.records.get(path.stem, ("",))[0] == "refused":
        return IntakeResult(path, "known", None, f"{path.name}: refused before")
    try:
        record = read_imported(path, project_import_options(project, path))
    except InputError as exc:
        return IntakeResult(path, "error", None, str(exc))
    # Only the newest run can still be waiting for its shot.
    newest = project.iterations[-1] if project.iterations else None
    waiting = newest if newest is not None and newest.record is None else None
    drive = read_drive(drive_path) if drive_path is not None else None
    drive_name = str(drive_path) if drive_path is not None else None
    if drive is None and waiting is not None:
        drive, drive_name = waiting.drive, f"of run {waiting.index}"
    if drive is None:
        message = f"{path.name}: no exported drive to check against and no run waiting"
        _refuse(project, path, record)
        return IntakeResult(path, "unchecked", None, message)
    result = check_drive_record(drive, record, drive_name=drive_name, record_name=path.name)
    check = result.to_dict()
    if result.refused:
        _refuse(project, path, record)
        return IntakeResult(path, "refused", None, result.message())
    run = waiting
    if run is None:
        index = project.iterations[-1].index + 1 if project.iterations else 0
        run = IterationRun(index, drive, method="external")
        project.iterations.append(run)
    if drive_path is not None and str(drive_path) not in run.exports:
        run.add_export(drive_path)
    run.record = record
    figures = shot_figures(record, _target(project, drive, record))
    for key in figures:
        value = float(figures[key])
        setattr(run, key, value if math.isfinite(value) else math.nan)
    run.shot = _shot(project, path, check, run.shot, source)
    return IntakeResult(path, result.status, run.index, result.message())


def _shot(
    project: Project, path: Path, check: dict[str, Any], old: ShotLog, source: str | None
) -> ShotLog:
    defaults = (project.settings or {}).get("shot_defaults")
    fields = ShotLog.from_dict(
        {k: v for k, v in (defaults or {}).items() if k in ShotLog.EDITABLE},
        source,
        "settings.shot_defaults",
    )
    # What the operator already typed for this run wins over the batch defaults.
    for key in ShotLog.EDITABLE:
        if getattr(old, key) not in ("", None):
            setattr(fields, key, getattr(old, key))
    fields.date_utc = datetime.now(UTC).isoformat(timespec="seconds")
    fields.record_source = str(path)
    fields.model_sha256 = model_sha256(project)
    fields.check = {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in check.items()
    }
    return fields


def _refuse(project: Project, path: Path, record: Record) -> None:
    project.records[_unique(project, path.stem)] = ("refused", record)
