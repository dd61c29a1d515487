"""Iteration history: every drive, the record measured with it, settings and metrics.

Folder layout (plain files an operator can open with anything)::

    history/
      history.json          index: one entry per drive (see IterationEntry.to_dict),
                            schema 2 (schema 1, without shot logs, still reads)
      drive_000.csv         drive of iteration 0 (time_s,drive_V, exact floats)
      record_000.csv        record measured with drive 0 (once attached)
      drive_001.csv         ...

Each entry remembers its *parent*: the drive it was computed from. Going back to an
older drive (:meth:`IterationHistory.restore`) and iterating from it again simply adds a
new entry whose parent is that older drive, so no iteration is ever lost. Every drive
added passes the safety check against its parent first; files are written atomically.

:meth:`IterationHistory.validate` reads every stored drive and checks the index (run it
before computing anything that will be stored); :meth:`IterationHistory.transaction`
makes a group of additions all-or-nothing: when anything inside it fails (for instance
publishing the drive file after storing it), the index and every file it wrote or
replaced are put back.

``history.json`` is validated on loading (:func:`validate_index`): a JSON object with at
most :data:`MAX_ENTRIES` entries, each an object whose index is its position, whose
parent is an earlier entry, whose file names are plain names inside the folder, and whose
metrics and window are finite numbers in the ranges of :mod:`hrt_gui.validation`.

An entry is the file-backed form of :class:`hrt_gui.io.runs.IterationRun`, the one run
type of projects, history and GUI: :meth:`IterationEntry.to_run` reads its drive and
record into a run, :meth:`IterationHistory.add_run` stores a run (its shot log, window,
parent and error figures included), :meth:`IterationHistory.set_shot` changes a shot log.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_write_bytes, atomic_write_text
from hrt_gui.io.csv_records import read_drive_csv, read_record_csv, write_record_csv
from hrt_gui.io.runs import FORECAST_SETTING, IterationRun, ShotLog, run_forecast
from hrt_gui.learning.history_forecast import (
    checked_forecast,
    read_forecast_csv,
    write_forecast_csv,
)
from hrt_gui.learning.safety.checks import DriveLimits, SafetyReport
from hrt_gui.learning.safety.gate import write_checked_drive
from hrt_gui.learning.settings import IterationResult, IterationSettings, default_limits
from hrt_gui.record import DriveSignal, FloatArray, Record
from hrt_gui.validation import QUANTITY_RANGES, check_number, loads_json

SCHEMA_VERSION = 2
INDEX_FILE = "history.json"

#: Most entries an index may hold (an operator iterates a few to a few hundred times).
MAX_ENTRIES = 100_000

#: Metrics are velocity errors and window times: within ±1e6 in SI units.
_METRIC_RANGE = (-1e6, 1e6, "")


@dataclass
class IterationEntry:
    """One drive of the history and what belongs to it.

    Attributes
    ----------
    index
        Position in the history (0, 1, ...).
    parent
        Index of the drive this one was computed from (``None`` for an initial drive).
    drive_file, record_file
        File names inside the history folder (record: ``None`` until attached).
    settings
        The iteration settings that produced the drive (``None`` for an initial drive).
    metrics
        e_max/e_mean etc. of the record measured with this drive (once attached).
    window
        Profiling window of the iteration that produced the drive.
    method, created_utc, note
        Method name, creation time (ISO 8601, UTC) and a free note.
    shot
        The shot log of the specimen tested with the drive (empty until known).
    forecast_e_max_test_m_s
        e_max over the test the model-based update forecast for this drive, m/s (None for
        other drives): the series' ratio test and forecast plant read it
        (:mod:`hrt_gui.learning.series`).
    forecast_file
        File of the forecast velocity of this drive's shot (:mod:`.history_forecast`;
        None for other drives): the series' change agreement reads it.
    """

    index: int
    parent: int | None
    drive_file: str
    record_file: str | None = None
    settings: IterationSettings | None = None
    metrics: dict[str, float] = field(default_factory=dict)
    window: tuple[float, float] | None = None
    method: str = "initial"
    created_utc: str = ""
    note: str = ""
    shot: ShotLog = field(default_factory=ShotLog)
    forecast_e_max_test_m_s: float | None = None
    forecast_file: str | None = None
    folder: Path | None = field(default=None, compare=False, repr=False)

    @property
    def drive(self) -> DriveSignal:
        """The stored drive (read from the history folder)."""
        if self.folder is None:
            raise InputError(f"iteration {self.index} is not attached to a history folder")
        return read_drive_csv(self.folder / self.drive_file)

    @property
    def record(self) -> Record | None:
        """The record measured with the drive, if attached."""
        if self.folder is None or self.record_file is None:
            return None
        return read_record_csv(self.folder / self.record_file)

    @property
    def forecast_velocity_m_s(self) -> FloatArray | None:
        """The forecast velocity of the drive's shot (m/s on its grid), if stored."""
        if self.folder is None or self.forecast_file is None:
            return None
        return read_forecast_csv(self.folder / self.forecast_file, self.drive)

    def to_dict(self) -> dict[str, Any]:
        """JSON form stored in ``history.json``."""
        return {
            "index": self.index,
            "parent": self.parent,
            "drive_file": self.drive_file,
            "record_file": self.record_file,
            "settings": None if self.settings is None else self.settings.to_dict(),
            "metrics": dict(self.metrics),
            "window": None if self.window is None else list(self.window),
            "method": self.method,
            "created_utc": self.created_utc,
            "note": self.note,
            "shot": self.shot.to_dict(),
            "forecast_e_max_test_m_s": self.forecast_e_max_test_m_s,
            "forecast_file": self.forecast_file,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], folder: Path | None = None) -> IterationEntry:
        """Inverse of :meth:`to_dict` (``folder``: where its files are)."""
        settings = data.get("settings")
        window = data.get("window")
        forecast = data.get("forecast_e_max_test_m_s")
        return cls(
            index=int(data["index"]),
            parent=None if data.get("parent") is None else int(data["parent"]),
            drive_file=str(data["drive_file"]),
            record_file=data.get("record_file"),
            settings=None if settings is None else IterationSettings.from_dict(settings),
            metrics={str(k): float(v) for k, v in dict(data.get("metrics") or {}).items()},
            window=None if window is None else (float(window[0]), float(window[1])),
            method=str(data.get("method", "initial")),
            created_utc=str(data.get("created_utc", "")),
            note=str(data.get("note", "")),
            shot=ShotLog.from_dict(data.get("shot"), folder, "shot"),
            forecast_e_max_test_m_s=(None if forecast is None else float(forecast)),
            forecast_file=data.get("forecast_file"),
            folder=folder,
        )

    def to_run(self) -> IterationRun:
        """This entry as a run, its drive and record read from the folder."""
        settings = {} if self.settings is None else self.settings.to_dict()
        if self.forecast_e_max_test_m_s is not None:
            # Where the iteration panel keeps a run's forecast (its series' ratio test).
            settings[FORECAST_SETTING] = self.forecast_e_max_test_m_s
        try:
            forecast = self.forecast_velocity_m_s
        except InputError:  # advisory: a damaged forecast file leaves the run without one
            forecast = None
        return IterationRun(
            self.index,
            self.drive,
            self.record,
            forecast_velocity_m_s=forecast,
            settings=settings,
            metrics=dict(self.metrics),
            method=self.method,
            parent=self.parent,
            window=self.window,
            created_utc=self.created_utc,
            note=self.note,
            shot=copy.deepcopy(self.shot),
        )


class IterationHistory:
    """A folder of iterations (see the module docstring).

    Parameters
    ----------
    folder
        The history folder; created with the first file stored. An existing
        ``history.json`` is loaded.
    limits
        Drive limits applied to every drive added (default ±10 V and the default slew
        limit; pass the machine's).
    """

    def __init__(self, folder: str | Path, limits: DriveLimits | None = None) -> None:
        self.folder = Path(folder)
        self.limits = limits or default_limits(10.0)
        self.entries: list[IterationEntry] = []
        #: Inside :meth:`transaction`: file name -> its bytes before (None: did not exist).
        self._undo: dict[str, bytes | None] | None = None
        index_path = self.folder / INDEX_FILE
        if index_path.exists():
            self._load(index_path)
        elif self.folder.exists() and not self.folder.is_dir():
            raise InputError("not a folder", self.folder)
        # A missing folder is made with the first file stored in it: a history opened for
        # an iteration that then fails leaves nothing behind.

    def _load(self, path: Path) -> None:
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read iteration history ({exc})", path) from None
        items = validate_index(loads_json(text, path), path)
        entries = []
        for position, item in enumerate(items):
            try:
                entries.append(IterationEntry.from_dict(item, self.folder))
            except InputError as exc:
                raise InputError(
                    exc.reason, path, f"entries[{position}].settings.{exc.location or ''}"
                ) from None
            except (ValueError, KeyError, TypeError) as exc:
                raise InputError(f"invalid entry ({exc})", path, f"entries[{position}]") from None
        self.entries = entries

    def _save(self) -> None:
        data = {"schema_version": SCHEMA_VERSION, "entries": [e.to_dict() for e in self.entries]}
        self._remember(INDEX_FILE)
        atomic_write_text(self.folder / INDEX_FILE, json.dumps(data, indent=2) + "\n")

    def _remember(self, name: str) -> None:
        """Make the folder; inside a transaction keep what ``name`` held before it is written."""
        self.folder.mkdir(parents=True, exist_ok=True)
        if self._undo is None or name in self._undo:
            return
        path = self.folder / name
        self._undo[name] = path.read_bytes() if path.exists() else None

    def validate(self) -> None:
        """Check the index and read every stored drive; a corrupt history raises here.

        Raises
        ------
        InputError
            Naming the file at fault: an entry out of order, a parent that is not an
            earlier entry, a drive file that is missing or unreadable, a record file
            that is missing.
        """
        for position, entry in enumerate(self.entries):
            where = self.folder / INDEX_FILE
            if entry.index != position:
                raise InputError(f"entry {position} has index {entry.index}", where)
            if entry.parent is not None and not 0 <= entry.parent < position:
                raise InputError(
                    f"entry {position} has parent {entry.parent}, not an earlier entry", where
                )
            self.drive(position)  # raises InputError naming the file
            record_path = None if entry.record_file is None else self.folder / entry.record_file
            if record_path is not None and not record_path.is_file():
                raise InputError("record file of the history is missing", record_path)

    @contextmanager
    def transaction(self) -> Iterator[IterationHistory]:
        """All-or-nothing additions (module docstring); nesting is not supported."""
        if self._undo is not None:
            raise RuntimeError("history transactions do not nest")
        entries = copy.deepcopy(self.entries)
        self._undo = {}
        try:
            yield self
        except BaseException:
            for name, content in self._undo.items():
                path = self.folder / name
                if content is None:
                    path.unlink(missing_ok=True)
                else:
                    atomic_write_bytes(path, content, overwrite=True)
            self.entries = entries
            raise
        finally:
            self._undo = None

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, index: int) -> IterationEntry:
        return self.entry(index)

    def entry(self, index: int) -> IterationEntry:
        """The entry with this index (negative counts from the end)."""
        try:
            return self.entries[index]
        except IndexError:
            raise InputError(
                f"no iteration {index} (history has {len(self.entries)})", self.folder
            ) from None

    @property
    def latest(self) -> IterationEntry | None:
        """The most recently added entry, if any."""
        return self.entries[-1] if self.entries else None

    def drive(self, index: int) -> DriveSignal:
        """The drive of an entry, read back exactly as it was stored."""
        return read_drive_csv(self.folder / self.entry(index).drive_file)

    def record(self, index: int) -> Record | None:
        """The record attached to an entry, if any."""
        entry = self.entry(index)
        if entry.record_file is None:
            return None
        return read_record_csv(self.folder / entry.record_file)

    def add_drive(
        self,
        drive: DriveSignal,
        *,
        parent: int | None = None,
        settings: IterationSettings | None = None,
        window: tuple[float, float] | None = None,
        method: str | None = None,
        note: str = "",
        clip: bool = False,
        forecast_e_max_test_m_s: float | None = None,
        forecast_velocity_m_s: FloatArray | None = None,
    ) -> tuple[IterationEntry, SafetyReport]:
        """Add a drive after checking it against its parent (``forecast_e_max_test_m_s``
        and ``forecast_velocity_m_s``: the model-based update's forecast for it, kept for
        the series; the velocity on the drive's grid).

        Raises
        ------
        UnsafeDriveError
            If the drive fails the safety check (nothing is stored).
        """
        if forecast_e_max_test_m_s is not None:
            _, high, unit = QUANTITY_RANGES["velocity"]
            check_number(forecast_e_max_test_m_s, 0.0, high, unit, None, "forecast_e_max_test_m_s")
        if forecast_velocity_m_s is not None:
            checked_forecast(drive, forecast_velocity_m_s, "forecast_velocity_m_s")
        previous = None if parent is None else self.drive(parent)
        index = len(self.entries)
        name = f"drive_{index:03d}.csv"
        self._remember(name)
        _, report = write_checked_drive(
            self.folder / name, drive, previous, window, self.limits, clip=clip, overwrite=True
        )
        forecast_file = None
        if forecast_velocity_m_s is not None:
            forecast_file = f"forecast_{index:03d}.csv"
            self._remember(forecast_file)
            write_forecast_csv(self.folder / forecast_file, drive, forecast_velocity_m_s)
        entry = IterationEntry(
            index=index,
            parent=parent,
            drive_file=name,
            settings=settings,
            window=window,
            method=method or ("initial" if settings is None else settings.method),
            created_utc=datetime.now(UTC).isoformat(timespec="seconds"),
            note=note,
            forecast_e_max_test_m_s=forecast_e_max_test_m_s,
            forecast_file=forecast_file,
            folder=self.folder,
        )
        self.entries.append(entry)
        self._save()
        return entry, report

    def add_result(
        self, result: IterationResult, parent: int, settings: IterationSettings
    ) -> tuple[IterationEntry, SafetyReport]:
        """Add the drive of an iteration computed from entry ``parent``."""
        return self.add_drive(
            result.drive,
            parent=parent,
            settings=settings,
            window=result.window,
            method=result.method,
        )

    def attach_record(
        self, index: int, record: Record, metrics: dict[str, float] | None = None
    ) -> IterationEntry:
        """Store the record measured with drive ``index`` and its metrics."""
        entry = self.entry(index)
        name = f"record_{entry.index:03d}.csv"
        self._remember(name)
        write_record_csv(self.folder / name, record)
        entry.record_file = name
        if metrics is not None:
            entry.metrics = {str(k): float(v) for k, v in metrics.items()}
        self._save()
        return entry

    def set_shot(self, index: int, shot: ShotLog) -> IterationEntry:
        """Replace the shot log of entry ``index``."""
        entry = self.entry(index)
        entry.shot = copy.deepcopy(shot)
        self._save()
        return entry

    def runs(self) -> list[IterationRun]:
        """Every entry as a run (drives and records read from the folder)."""
        return [entry.to_run() for entry in self.entries]

    def add_run(
        self, run: IterationRun, *, clip: bool = False
    ) -> tuple[IterationEntry, SafetyReport]:
        """Store a run: its drive (checked against its parent), record, figures and shot log.

        The run's settings are kept when they are :class:`IterationSettings` in dict
        form, else dropped (a history entry holds the settings the drive was made with).

        Raises
        ------
        UnsafeDriveError
            If the drive fails the safety check (nothing is stored).
        """
        parent = run.parent if run.parent is not None and run.parent < len(self.entries) else None
        settings = None
        if run.settings:
            try:
                settings = IterationSettings.from_dict({"method": run.method, **run.settings})
            except (InputError, TypeError, ValueError, KeyError):
                settings = None
        with self.transaction():
            entry, report = self.add_drive(
                run.drive,
                parent=parent,
                settings=settings,
                window=run.window,
                method=run.method,
                note=run.note,
                clip=clip,
                forecast_e_max_test_m_s=run_forecast(run),
                forecast_velocity_m_s=_run_forecast_velocity(run),
            )
            if run.created_utc:
                entry.created_utc = run.created_utc
            entry.shot = copy.deepcopy(run.shot)
            figures = {k: v for k, v in run.all_metrics().items() if v is not None}
            if run.record is not None:
                self.attach_record(entry.index, run.record, figures)
            else:
                entry.metrics = {str(k): float(v) for k, v in figures.items()}
                self._save()
        return entry, report

    def restore(
        self, index: int, path: str | Path, *, overwrite: bool = False
    ) -> tuple[DriveSignal, SafetyReport]:
        """Go back: write drive ``index`` to ``path`` (checked again, format by extension)."""
        drive = self.drive(index)
        return write_checked_drive(path, drive, None, None, self.limits, overwrite=overwrite)

    def lineage(self, index: int) -> list[int]:
        """Indices from the initial drive to ``index`` following parents."""
        chain = [self.entry(index).index]
        while self.entries[chain[-1]].parent is not None:
            chain.append(int(self.entries[chain[-1]].parent))  # type: ignore[arg-type]
            if len(chain) > len(self.entries):
                raise InputError("iteration history has a parent cycle", self.folder)
        return chain[::-1]


def validate_index(data: Any, path: str | Path | None = None) -> list[dict[str, Any]]:
    """The entries of a parsed ``history.json``, every field checked (see module docstring).

    Raises
    ------
    InputError
        Naming the entry and key of the first problem.
    """
    if not isinstance(data, dict):
        raise InputError(f"must hold a JSON object, not a {type(data).__name__}", path)
    version = data.get("schema_version", 0)
    if isinstance(version, bool) or not isinstance(version, int) or version < 0:
        raise InputError(f"must be an integer, got {version!r}", path, "key 'schema_version'")
    if version > SCHEMA_VERSION:
        raise InputError(
            f"history schema {version} is newer than this program ({SCHEMA_VERSION})", path
        )
    items = data.get("entries")
    if not isinstance(items, list):
        raise InputError("must be a list of entries", path, "key 'entries'")
    if len(items) > MAX_ENTRIES:
        raise InputError(f"more than {MAX_ENTRIES} entries", path, "key 'entries'")
    for position, item in enumerate(items):
        where = f"entries[{position}]"
        if not isinstance(item, dict):
            raise InputError("must be an object", path, where)
        index = item.get("index")
        if isinstance(index, bool) or index != position:
            raise InputError(f"index must be {position}, got {index!r}", path, f"{where}.index")
        parent = item.get("parent")
        if parent is not None and (
            isinstance(parent, bool) or not isinstance(parent, int) or not 0 <= parent < position
        ):
            raise InputError(
                f"parent must be an earlier entry's index, got {parent!r}", path, f"{where}.parent"
            )
        for key, required in (
            ("drive_file", True),
            ("record_file", False),
            ("forecast_file", False),
        ):
            name = item.get(key)
            if name is None and not required:
                continue
            if not isinstance(name, str) or not _plain_file_name(name):
                raise InputError(
                    f"must be a file name inside the history folder, got {name!r}"[:120],
                    path,
                    f"{where}.{key}",
                )
        metrics = item.get("metrics") or {}
        if not isinstance(metrics, dict):
            raise InputError("must be an object of numbers", path, f"{where}.metrics")
        for key, value in metrics.items():
            check_number(value, *_METRIC_RANGE, path, f"{where}.metrics.{key}")
        window = item.get("window")
        if window is not None:
            if not isinstance(window, list) or len(window) != 2:
                raise InputError("must be [start_s, end_s]", path, f"{where}.window")
            low, high, unit = QUANTITY_RANGES["time"]
            start, end = (check_number(v, low, high, unit, path, f"{where}.window") for v in window)
            if not start < end:
                raise InputError("start must be before end", path, f"{where}.window")
        settings = item.get("settings")
        if settings is not None and not isinstance(settings, dict):
            raise InputError("must be an object", path, f"{where}.settings")
        for key in ("method", "created_utc", "note"):
            if key in item and not isinstance(item[key], str):
                raise InputError("must be text", path, f"{where}.{key}")
        ShotLog.from_dict(item.get("shot"), path, f"{where}.shot")
        forecast = item.get("forecast_e_max_test_m_s")
        if forecast is not None:
            low, high, unit = QUANTITY_RANGES["velocity"]
            check_number(forecast, 0.0, high, unit, path, f"{where}.forecast_e_max_test_m_s")
    return items


def _plain_file_name(name: str) -> bool:
    # Entries name files inside the folder; a path could make the history read or
    # overwrite a file anywhere.
    return bool(name) and len(name) <= 255 and Path(name).name == name and name not in (".", "..")


def _run_forecast_velocity(run: IterationRun) -> FloatArray | None:
    """A run's forecast velocity if it is one the history can store (else None)."""
    if run.forecast_velocity_m_s is None or run_forecast(run) is None:
        return None
    try:
        return checked_forecast(run.drive, run.forecast_velocity_m_s, "forecast_velocity_m_s")
    except InputError:
        return None
