"""The iteration run: one drive played, the record measured with it, and its shot log.

:class:`IterationRun` is the one type of a learning iteration everywhere: the project
file (:mod:`hrt_gui.io.project`), the history folder (:mod:`hrt_gui.learning.history`
converts its file-backed entries to and from it) and the GUI session
(:mod:`hrt_gui.gui.state`). It lives in ``io`` because the project file stores it and
``io`` may not import ``learning``; everything above imports it from here.

:class:`ShotLog` is what the operator notes about the specimen of a shot (ID, material,
nominal strength, notes, operator, date) plus what the program notes (the model used,
the record's source file, the drive-record check). Both error figures of a shot are
kept: eq. 35 as written (``e_max_m_s``, ``e_mean_m_s``: every sample above the force
threshold) and over the test from hit to break (``e_max_to_fracture_m_s``,
``e_mean_to_fracture_m_s``: the load cell's ringing after the break left out).

:func:`run_meta_to_dict` / :func:`run_meta_from_dict` give the JSON form of everything
but the arrays; the project file stores it in each iteration's ``run_json`` attribute and
the history folder in ``history.json``. :func:`write_shot_log_csv` exports the log of a
list of runs as CSV (one row per run, SI units in the column names).
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_write_text
from hrt_gui.record import DriveSignal, Record
from hrt_gui.validation import QUANTITY_RANGES

#: Error figures of a run kept as attributes (NaN when unknown); see the module docstring.
METRIC_FIELDS = ("e_max_m_s", "e_mean_m_s", "e_max_to_fracture_m_s", "e_mean_to_fracture_m_s")
#: Key of a run's settings holding the model-based forecast e_max over the test (m/s) of
#: its drive: the series' ratio test and forecast plant read it.
FORECAST_SETTING = "forecast_e_max_test_m_s"
#: Key of a run's settings holding how its update foresaw the change its shot measured
#: (the relative residual of :mod:`hrt_gui.learning.model_based.change_agreement`).
CHANGE_RESIDUAL_SETTING = "forecast_change_residual"


def run_forecast(run: Any) -> float | None:
    """The forecast e_max over the test (m/s) a run's settings carry, if a valid one.

    A value the history's index could not read back (not a number, or outside the
    velocity range) counts as none: the history does not store it (the drive it does),
    and the run table shows "—".
    """
    value = run.settings.get(FORECAST_SETTING)
    high = QUANTITY_RANGES["velocity"][1]
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if 0.0 <= value <= high else None


#: Longest text an operator field may hold (a note is a paragraph, not a file).
MAX_TEXT = 4000


def sha256_file(path: str | Path) -> str:
    """SHA-256 hex digest of a file, read in blocks."""
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
    except OSError as exc:
        raise InputError(f"cannot read file ({exc.strerror})", path) from None
    return digest.hexdigest()


@dataclass
class ShotLog:
    """What belongs to the specimen of one shot.

    Attributes
    ----------
    specimen_id, material, notes, operator
        Free text entered by the operator.
    nominal_strength_N
        The specimen's nominal strength (force at break), N; ``None`` when not known.
    date_utc
        When the shot was taken (ISO 8601, UTC); set when its record arrives.
    model_sha256
        SHA-256 of the model JSON the drive was computed with (or another provenance
        text, e.g. ``"none"`` for the initial constant drive).
    record_source
        The file the record was read from.
    check
        The drive-record check of the record against the drive exported
        (:meth:`hrt_gui.learning.drive_record_check.DriveRecordCheck.to_dict`), empty if
        not checked.
    """

    specimen_id: str = ""
    material: str = ""
    nominal_strength_N: float | None = None
    notes: str = ""
    operator: str = ""
    date_utc: str = ""
    model_sha256: str = ""
    record_source: str = ""
    check: dict[str, Any] = field(default_factory=dict)

    #: Fields the operator edits (the GUI's shot-log editor and its undo commands).
    EDITABLE = ("specimen_id", "material", "nominal_strength_N", "notes", "operator")

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: Any, source: str | None = None, where: str = "shot") -> ShotLog:
        """Inverse of :meth:`to_dict`, every field checked.

        Raises
        ------
        InputError
            Naming ``source`` and the field at fault.
        """
        if data is None:
            return cls()
        if not isinstance(data, dict):
            raise InputError("must be an object", source, where)
        values: dict[str, Any] = {}
        for f in fields(cls):
            if f.name not in data:
                continue
            value = data[f.name]
            if f.name == "nominal_strength_N":
                values[f.name] = check_strength(value, source, f"{where}.{f.name}")
            elif f.name == "check":
                if not isinstance(value, dict):
                    raise InputError("must be an object", source, f"{where}.check")
                values[f.name] = dict(value)
            else:
                values[f.name] = check_text(value, source, f"{where}.{f.name}")
        return cls(**values)


def check_text(value: Any, source: str | None = None, where: str | None = None) -> str:
    """``value`` as shot-log text: a string of at most :data:`MAX_TEXT` characters."""
    if not isinstance(value, str):
        raise InputError(f"must be text, got {type(value).__name__}", source, where)
    if len(value) > MAX_TEXT:
        raise InputError(f"longer than {MAX_TEXT} characters", source, where)
    return value


def check_strength(value: Any, source: str | None = None, where: str | None = None) -> float | None:
    """A nominal strength in N: ``None`` or a finite number in [0, 1e7] (100 kN machines)."""
    if value is None or value == "":
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        try:
            value = float(str(value).strip())
        except ValueError:
            raise InputError(
                f"must be a number of newtons, got {value!r}"[:120], source, where
            ) from None
    value = float(value)
    if not math.isfinite(value) or not 0.0 <= value <= 1e7:
        raise InputError(f"must be between 0 and 1e7 N, got {value!r}", source, where)
    return value


@dataclass
class IterationRun:
    """One run of the iteration: the drive played, the record measured, its shot log.

    Attributes
    ----------
    index
        0 for the initial run with a constant drive, then 1, 2, ...
    drive, record
        What was played and what was measured (``None`` before the shot).
    settings
        JSON-compatible settings of the iteration (gains, window, safety summary,
        ``learned_from``). A ``"method"`` key given here moves to :attr:`method`.
    metrics
        Further figures (JSON numbers); the :data:`METRIC_FIELDS` given here move to
        their attributes.
    exports
        ``exported file path -> SHA-256`` of every drive file written for the machine.
    method
        Iteration method that produced ``drive`` ("initial" for the first run).
    e_max_m_s, e_mean_m_s
        Errors of eq. 35 as written (every sample above the force threshold), NaN if the
        record has no loading.
    e_max_to_fracture_m_s, e_mean_to_fracture_m_s
        The same over the test from hit to break, NaN if unknown.
    parent
        Index of the run the drive was learnt from (``None`` for an initial drive).
    window
        Profiling window ``(start_s, end_s)`` of the iteration, if known.
    created_utc, note
        When the drive was made (ISO 8601, UTC) and a free note.
    shot
        The shot log (specimen, operator, date, model, check).
    predicted_velocity_m_s
        The model's prediction made before the run, if any (not stored in files; redone
        after an edit of the model).
    forecast_velocity_m_s
        The model-based update's own forecast of the run's velocity on the drive's grid,
        if any (not stored in files; what the run's change is rated against when its
        record arrives, whatever the model shown since).
    """

    index: int
    drive: DriveSignal
    record: Record | None = None
    settings: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    exports: dict[str, str] = field(default_factory=dict)
    method: str = "initial"
    e_max_m_s: float = math.nan
    e_mean_m_s: float = math.nan
    e_max_to_fracture_m_s: float = math.nan
    e_mean_to_fracture_m_s: float = math.nan
    parent: int | None = None
    window: tuple[float, float] | None = None
    created_utc: str = ""
    note: str = ""
    shot: ShotLog = field(default_factory=ShotLog)
    predicted_velocity_m_s: Any = field(default=None, compare=False)
    forecast_velocity_m_s: Any = field(default=None, compare=False)

    def __post_init__(self) -> None:
        self.settings = dict(self.settings or {})
        self.metrics = dict(self.metrics or {})
        # Older callers and files keep the method among the settings and the error
        # figures among the metrics; one place for each keeps them from disagreeing.
        if "method" in self.settings:
            method = self.settings.pop("method")
            if self.method == "initial":
                self.method = str(method)
        for key in METRIC_FIELDS:
            if key in self.metrics:
                value = self.metrics.pop(key)
                if math.isnan(getattr(self, key)):
                    setattr(self, key, math.nan if value is None else float(value))
        if self.parent is None and isinstance(self.settings.get("learned_from"), int):
            self.parent = int(self.settings["learned_from"])

    def add_export(self, path: str | Path) -> str:
        """Record the SHA-256 of an exported file and return it."""
        digest = sha256_file(path)
        self.exports[str(path)] = digest
        return digest

    def all_metrics(self) -> dict[str, float | None]:
        """:attr:`metrics` and the :data:`METRIC_FIELDS` (``None`` for NaN), for JSON."""
        out: dict[str, float | None] = dict(self.metrics)
        for key in METRIC_FIELDS:
            value = float(getattr(self, key))
            out[key] = value if math.isfinite(value) else None
        return out


def run_meta_to_dict(run: IterationRun) -> dict[str, Any]:
    """The JSON form of a run's context (not its arrays, settings, metrics or exports)."""
    return {
        "method": run.method,
        "parent": run.parent,
        "window": None if run.window is None else [float(run.window[0]), float(run.window[1])],
        "created_utc": run.created_utc,
        "note": run.note,
        "shot": run.shot.to_dict(),
    }


def run_meta_from_dict(data: Any, source: str | None = None, where: str = "run") -> dict[str, Any]:
    """Keyword arguments of :class:`IterationRun` from :func:`run_meta_to_dict`'s form.

    Missing keys (files written before the shot log) take the defaults.

    Raises
    ------
    InputError
        Naming ``source`` and the key at fault.
    """
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise InputError("must be an object", source, where)
    out: dict[str, Any] = {}
    if "method" in data:
        out["method"] = check_text(data["method"], source, f"{where}.method")
    parent = data.get("parent")
    if parent is not None:
        if isinstance(parent, bool) or not isinstance(parent, int) or parent < 0:
            raise InputError(f"must be a run index, got {parent!r}", source, f"{where}.parent")
        out["parent"] = parent
    window = data.get("window")
    if window is not None:
        if (
            not isinstance(window, list)
            or len(window) != 2
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in window)
            or not all(math.isfinite(v) for v in window)
            or not window[0] < window[1]
        ):
            raise InputError("must be [start_s, end_s] with start < end", source, f"{where}.window")
        out["window"] = (float(window[0]), float(window[1]))
    for key in ("created_utc", "note"):
        if key in data:
            out[key] = check_text(data[key], source, f"{where}.{key}")
    if "shot" in data:
        out["shot"] = ShotLog.from_dict(data["shot"], source, f"{where}.shot")
    return out


#: Columns of the shot-log CSV, in order.
CSV_COLUMNS = (
    "run",
    "method",
    "parent",
    "specimen_id",
    "material",
    "nominal_strength_N",
    "operator",
    "date_utc",
    "notes",
    "e_max_m_s",
    "e_mean_m_s",
    "e_max_to_fracture_m_s",
    "e_mean_to_fracture_m_s",
    "model_sha256",
    "record_source",
    "check_status",
    "check_reasons",
    "drive_sha256",
)


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if not math.isfinite(value) else repr(value)
    return str(value)


def shot_log_rows(runs: list[IterationRun]) -> list[list[str]]:
    """One row of :data:`CSV_COLUMNS` per run (empty cells for unknown values)."""
    rows = []
    for run in runs:
        shot = run.shot
        check = shot.check or {}
        rows.append(
            [
                _cell(v)
                for v in (
                    run.index,
                    run.method,
                    run.parent,
                    shot.specimen_id,
                    shot.material,
                    shot.nominal_strength_N,
                    shot.operator,
                    shot.date_utc,
                    shot.notes,
                    run.e_max_m_s,
                    run.e_mean_m_s,
                    run.e_max_to_fracture_m_s,
                    run.e_mean_to_fracture_m_s,
                    shot.model_sha256,
                    shot.record_source,
                    check.get("status", ""),
                    "; ".join(map(str, check.get("reasons") or [])),
                    "; ".join(sorted(set(run.exports.values()))),
                )
            ]
        )
    return rows


def shot_log_csv(runs: list[IterationRun]) -> str:
    """The shot log of ``runs`` as CSV text (header row first)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    writer.writerows(shot_log_rows(runs))
    return buffer.getvalue()


def write_shot_log_csv(path: str | Path, runs: list[IterationRun]) -> Path:
    """Write the shot log of ``runs`` to ``path`` as CSV (atomically, overwriting)."""
    path = Path(path)
    atomic_write_text(path, shot_log_csv(runs), overwrite=True)
    return path
