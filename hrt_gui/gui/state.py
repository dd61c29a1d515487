"""Plain-Python state of the application, free of Qt (glue's "state class" pattern).

:class:`Session` holds what a project file holds (machine, records by role, the plant
model, the iteration history, settings) plus the latest fit result of each
identification step. Panels bind their widgets to it and listen to its :class:`Event`
attributes; undoable commands (:mod:`hrt_gui.gui.commands`) change it only through its
setters so every change is announced once. Nothing here imports Qt, so the state logic is
testable without a display.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from hrt_gui.io.runs import IterationRun, ShotLog
from hrt_gui.model.parameters import MachineParameters
from hrt_gui.model.plant_model import MODEL_PARAMETER_UNITS, PlantModel
from hrt_gui.record import Record

#: The run type of the core (:mod:`hrt_gui.io.runs`), re-exported for the panels.
__all__ = ["MODEL_PARAMETER_LABELS", "ROLES", "Event", "IterationRun", "Session"]

#: Record roles, in the order of the identification steps of Section 4.3.
ROLES = ("calibration", "shut_valve", "square_wave", "specimen", "iteration")

#: Readable model-parameter labels for tables and tooltips.
MODEL_PARAMETER_LABELS: dict[str, str] = {
    "omega1": "ω₁ valve eigenfrequency (eq. 4)",
    "zeta1": "ζ₁ valve damping (eq. 4)",
    "delay": "δ valve dead time (eq. 4)",
    "omega2": "ω₂ actuator eigenfrequency (eq. 15)",
    "zeta20": "ζ₂₀ leakage damping (eq. 15)",
    "zeta21": "ζ₂₁ velocity damping (eq. 15)",
    "c1": "c₁ load influence factor (eq. 19)",
}
assert set(MODEL_PARAMETER_LABELS) == set(MODEL_PARAMETER_UNITS)


class Event:
    """A list of callbacks: ``event.connect(fn)``, ``event.emit(*args)``."""

    def __init__(self) -> None:
        self._callbacks: list[Callable[..., None]] = []

    def connect(self, callback: Callable[..., None]) -> None:
        """Call ``callback(*args)`` on every :meth:`emit`."""
        self._callbacks.append(callback)

    def disconnect(self, callback: Callable[..., None]) -> None:
        """Stop calling ``callback``."""
        self._callbacks.remove(callback)

    def emit(self, *args: Any) -> None:
        """Call every connected callback in connection order."""
        for callback in list(self._callbacks):
            callback(*args)


class Session:
    """Everything the open project holds, with change events.

    Events
    ------
    replaced()
        A different project was loaded (every panel rebuilds).
    model_changed(PlantModel | None)
        A model parameter, the calibration table or the whole model changed.
    machine_changed(MachineParameters)
    records_changed()
    fits_changed(str)
        The fit result of one step (``"calibration"``, ``"shut_valve"``, ...) changed.
    iterations_changed()
    settings_changed(str)
        A settings key changed.
    dirty_changed(bool)
    """

    def __init__(self, machine: MachineParameters) -> None:
        self.machine = machine
        self.model: PlantModel | None = None
        self.records: dict[str, tuple[str, Record]] = {}
        self.iterations: list[IterationRun] = []
        self.settings: dict[str, Any] = {}
        self.fits: dict[str, Any] = {}
        self.path: Path | None = None
        self.dirty = False
        self.replaced = Event()
        self.model_changed = Event()
        self.machine_changed = Event()
        self.records_changed = Event()
        self.fits_changed = Event()
        self.iterations_changed = Event()
        self.settings_changed = Event()
        self.dirty_changed = Event()

    # -- whole project -----------------------------------------------------------------
    def replace(
        self,
        machine: MachineParameters,
        records: dict[str, tuple[str, Record]],
        model: PlantModel | None,
        iterations: list[IterationRun] | None = None,
        settings: dict[str, Any] | None = None,
        path: Path | None = None,
    ) -> None:
        """Load a different project into this session."""
        self.machine = machine
        self.records = dict(records)
        self.model = model
        self.iterations = list(iterations or [])
        self.settings = dict(settings or {})
        self.fits = {}
        self.path = path
        self.replaced.emit()
        self.set_dirty(False)

    def set_dirty(self, dirty: bool = True) -> None:
        """Mark unsaved changes (or their absence)."""
        if dirty != self.dirty:
            self.dirty = dirty
            self.dirty_changed.emit(dirty)

    # -- model -------------------------------------------------------------------------
    def set_model(self, model: PlantModel | None) -> None:
        """Replace the plant model."""
        self.model = model
        self.set_dirty()
        self.model_changed.emit(model)

    def model_parameter(self, key: str) -> float:
        """A scalar model parameter (see :data:`MODEL_PARAMETER_UNITS`)."""
        if self.model is None:
            raise RuntimeError("the project has no model yet")
        return float(getattr(self.model, key))

    def set_model_parameter(self, key: str, value: float) -> None:
        """Set one scalar model parameter (or the spool rate limit, ``inf`` for none);
        validation errors propagate unchanged."""
        if self.model is None:
            raise RuntimeError("the project has no model yet")
        if key not in MODEL_PARAMETER_UNITS and key != "spool_rate_per_s":
            raise KeyError(key)
        self.set_model(self.model.with_updates(**{key: float(value)}))

    def set_machine(self, machine: MachineParameters) -> None:
        """Replace the machine description (the model keeps its own copy until refit)."""
        self.machine = machine
        self.set_dirty()
        self.machine_changed.emit(machine)

    # -- records -----------------------------------------------------------------------
    def add_record(self, name: str, role: str, record: Record) -> str:
        """Add a record under a unique name derived from ``name``; returns the name used."""
        # Project files keep records in HDF5 groups: no '/' in a name.
        name = name.replace("/", "_").strip() or role
        base, unique, n = name, name, 2
        while unique in self.records:
            unique = f"{base} ({n})"
            n += 1
        self.records[unique] = (role, record)
        self.set_dirty()
        self.records_changed.emit()
        return unique

    def remove_record(self, name: str) -> None:
        """Remove a record by name."""
        del self.records[name]
        self.set_dirty()
        self.records_changed.emit()

    def records_by_role(self, role: str) -> list[tuple[str, Record]]:
        """``[(name, record), ...]`` of one role, in insertion order."""
        return [(name, rec) for name, (r, rec) in self.records.items() if r == role]

    def iter_records(self) -> Iterator[tuple[str, str, Record]]:
        """``(name, role, record)`` for every record."""
        for name, (role, record) in self.records.items():
            yield name, role, record

    # -- fits, settings, iterations ----------------------------------------------------
    def set_fit(self, step: str, result: Any) -> None:
        """Store the latest fit result of an identification step."""
        self.fits[step] = result
        self.fits_changed.emit(step)

    def setting(self, key: str, default: Any = None) -> Any:
        """A project setting."""
        return self.settings.get(key, default)

    def set_setting(self, key: str, value: Any) -> None:
        """Change a project setting."""
        self.settings[key] = value
        self.set_dirty()
        self.settings_changed.emit(key)

    def add_iteration(self, run: IterationRun) -> None:
        """Append a run to the iteration history."""
        self.iterations.append(run)
        self.set_dirty()
        self.iterations_changed.emit()

    def update_iteration(self, index: int, run: IterationRun) -> None:
        """Replace a run of the history (e.g. when its record arrives)."""
        self.iterations[index] = run
        self.set_dirty()
        self.iterations_changed.emit()

    def shot_field(self, index: int, key: str) -> Any:
        """One field of run ``index``'s shot log (:data:`ShotLog.EDITABLE`)."""
        if key not in ShotLog.EDITABLE:
            raise KeyError(key)
        return getattr(self.iterations[index].shot, key)

    def set_shot_field(self, index: int, key: str, value: Any) -> None:
        """Change one operator field of run ``index``'s shot log (checked first).

        Raises
        ------
        InputError
            For text that is not text or too long, a strength that is not a number of
            newtons in range.
        """
        from hrt_gui.io.runs import check_strength, check_text

        if key not in ShotLog.EDITABLE:
            raise KeyError(key)
        checked = (
            check_strength(value, None, key)
            if key == "nominal_strength_N"
            else check_text(value, None, key)
        )
        setattr(self.iterations[index].shot, key, checked)
        self.set_dirty()
        self.iterations_changed.emit()

    def truncate_iterations(self, count: int) -> None:
        """Keep only the first ``count`` runs."""
        del self.iterations[count:]
        self.set_dirty()
        self.iterations_changed.emit()
