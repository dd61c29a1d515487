"""Panel 6: drive-signal iteration (Sections 4–5, Table 1).

The operator's loop: a constant initial drive from the calibration table, a run (on the
virtual machine, or a measured record imported from the real one), the errors of eq. 35,
the next drive from the chosen method with the model's prediction of the next run shown
*before* it is exported, and the export through the safety check. The profiling window is
drawn on the velocity plot (Shift + drag) or dragged; it sets the window's distances
before and after the test (the paper's 10 ms / 5 ms).

Issue 8 adds the check before the shot — where the update converges (``|1 − L·G|`` per
frequency), the forecast of the next run and a warning when the drive relies on what the
model cannot be trusted for (:mod:`~hrt_gui.gui.panels.iteration_check`) — and the warm
start of a new specimen from the last converged drive
(:mod:`~hrt_gui.gui.panels.iteration_warm`). Both run in the panel's worker.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from PySide6.QtCore import QSignalBlocker, Qt
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFileDialog,
    QFormLayout,
    QGridLayout,
    QGroupBox,
    QLabel,
    QMessageBox,
    QPushButton,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from hrt_gui.errors import InputError
from hrt_gui.gui import backend, units
from hrt_gui.gui.commands import set_setting
from hrt_gui.gui.crash import inform, show_error
from hrt_gui.gui.panels.base import Panel
from hrt_gui.gui.panels.iteration_actions import NextShotActions
from hrt_gui.gui.panels.iteration_check import shot_check
from hrt_gui.gui.panels.iteration_consistency import DriveRecordGuard
from hrt_gui.gui.panels.iteration_method import c1_in_use, ignored_settings
from hrt_gui.gui.panels.iteration_plots import IterationPlots
from hrt_gui.gui.panels.iteration_runs import RunLookups
from hrt_gui.gui.state import IterationRun
from hrt_gui.gui.units import UnitSpinBox
from hrt_gui.learning.base_run import POLICIES as BASE_POLICIES
from hrt_gui.learning.methods import METHODS
from hrt_gui.learning.settings import METRIC_VELOCITY_CUTOFF_HZ, IterationSettings
from hrt_gui.signals.metrics import metric_label

SETTINGS_KEY = "iteration"
#: The learning defaults are the API's (one source for CLI, GUI and API).
_LEARNING = IterationSettings()
#: The one reported e_max: eq. 35 on the 500 Hz velocity, as ``hrt metrics`` prints it.
METRIC = metric_label(METRIC_VELOCITY_CUTOFF_HZ)
DEFAULTS: dict[str, Any] = {
    "target_velocity_m_s": 5.0,
    "breaking_force_N": 50e3,
    "duration_s": 0.075,
    "rate_Hz": 10e3,
    "method": _LEARNING.method,
    "c1": 1.0,
    "use_model_c1": False,
    "p": _LEARNING.p,
    "window_before_s": _LEARNING.window_before_s,
    "window_after_s": _LEARNING.window_after_s,
    # Learn from the latest run (the paper) or the best so far (hrt_gui.learning.base_run).
    "learn_from": "latest",
}
#: (key, label, quantity of :mod:`hrt_gui.gui.units`, SI min, SI max, decimals, tooltip)
_SPINS: list[tuple[str, str, str, float, float, int | None, str]] = [
    ("target_velocity_m_s", "target velocity", "velocity", -20.0, 20.0, 3, "constant target"),
    (
        "breaking_force_N",
        "specimen (virtual)",
        "force",
        0.0,
        500e3,
        1,
        "breaking force of the virtual machine's specimen",
    ),
    ("duration_s", "drive length", "time", 5e-3, 2.0, 1, "length of the initial drive"),
    ("rate_Hz", "drive rate", "sample_rate", 1e3, 200e3, 2, "drive sample rate"),
    (
        "c1",
        "c₁",
        "dimensionless",
        0.0,
        2.0,
        3,
        "load influence factor of the linear method (eq. 19)",
    ),
    (
        "p",
        "p of L",
        "dimensionless",
        0.0,
        0.99,
        3,
        "pole of the phase-compensated low-pass L (eq. 28)",
    ),
    (
        "window_before_s",
        "window before test",
        "time",
        0.0,
        0.2,
        2,
        "profiling window start before the loading",
    ),
    (
        "window_after_s",
        "window after test",
        "time",
        0.0,
        0.2,
        2,
        "profiling window end after the loading",
    ),
]


class IterationPanel(RunLookups, NextShotActions, Panel):
    """Target, profiling window, method, runs, prediction, Table-1 errors and export."""

    name = "iteration"
    title = "6 Iteration"
    role = "iteration"

    def __init__(self, session, undo_stack, parent: QWidget | None = None) -> None:
        super().__init__(session, undo_stack, parent)
        self.prediction: tuple[np.ndarray, np.ndarray] | None = None
        #: (drive object, model, ShotCheck or None) of the newest check before the shot:
        #: shown while that drive is the pending one.
        self.shot: tuple[Any, Any, Any] | None = None
        layout = self.outer_layout()
        splitter = QSplitter(Qt.Orientation.Horizontal)
        left = QWidget()
        left_layout = QVBoxLayout(left)
        left_layout.setContentsMargins(0, 0, 0, 0)
        box = QGroupBox("Target, method and settings")
        form = QFormLayout(box)
        self.method_combo = QComboBox()
        self.method_combo.addItems(METHODS)
        self.method_combo.setToolTip("linear: eq. 26–28 (Figure 4); nonlinear: eq. 32–34 inverse")
        self.method_combo.currentTextChanged.connect(lambda text: self._set("method", text))
        form.addRow("method", self.method_combo)
        self.base_combo = QComboBox()
        self.base_combo.addItems(BASE_POLICIES)
        self.base_combo.setToolTip(
            "latest: learn from the newest run (the paper's iteration);\n"
            "best: learn from the measured run with the smallest e_max so far\n"
            "(after a worse shot this replays the drive learnt from the best run)"
        )
        self.base_combo.currentTextChanged.connect(lambda text: self._set("learn_from", text))
        form.addRow("learn from", self.base_combo)
        self.spins: dict[str, UnitSpinBox] = {}
        self.spin_labels: dict[str, QLabel] = {}
        for key, label, quantity, low, high, decimals, tip in _SPINS:
            spin = UnitSpinBox(quantity, (low, high), decimals=decimals, tooltip=tip)
            spin.si_value_changed.connect(lambda v, k=key: self._set(k, v))
            self.spins[key] = spin
            self.spin_labels[key] = QLabel(label)
            form.addRow(self.spin_labels[key], spin)
        self.model_c1 = QCheckBox("use the model's c₁(U)")
        self.model_c1.toggled.connect(lambda on: self._set("use_model_c1", bool(on)))
        form.addRow(self.model_c1)
        self.c1_used = QLabel("")
        self.c1_used.setWordWrap(True)
        form.addRow("c₁ in use", self.c1_used)
        left_layout.addWidget(box)
        buttons = QGridLayout()
        self.initial_button = QPushButton("Initial drive")
        self.initial_button.setToolTip(
            "Constant drive from the calibration table (starts a new history)"
        )
        self.run_button = QPushButton("Run on virtual machine")
        self.run_button.setToolTip("Play the newest drive on the virtual machine (Ctrl+R)")
        self.import_button = QPushButton("Import measured record…")
        self.import_button.setToolTip(
            "Attach the record measured on the real machine with the newest drive"
        )
        self.next_button = QPushButton("Compute next drive")
        self.next_button.setToolTip(
            "Learn from the run chosen under 'learn from'; shows the predicted response (Ctrl+F)"
        )
        self.export_button = QPushButton("Export drive…")
        self.export_button.setToolTip(
            "Safety-check and write the newest drive (CSV, RPC III .drv/.rsp)"
        )
        self.check_button = QPushButton("Check before the shot")
        self.check_button.setToolTip(
            "Redo the model's check of the newest drive: |1 − L·G| per frequency,\n"
            "the forecast of the next run and warnings (after a model edit)"
        )
        self.warm_button = QPushButton("Warm start for a new specimen…")
        self.warm_button.setToolTip(
            "The next drive for a specimen of another expected breaking force [kN],\n"
            "from the last converged drive (safety-checked)"
        )
        for i, button in enumerate(
            (
                self.initial_button,
                self.run_button,
                self.import_button,
                self.next_button,
                self.export_button,
                self.check_button,
                self.warm_button,
            )
        ):
            buttons.addWidget(button, i // 2, i % 2, 1, 2 if i == 6 else 1)
        self.initial_button.clicked.connect(self.make_initial_drive)
        self.run_button.clicked.connect(self.run_on_virtual_machine)
        self.import_button.clicked.connect(self.import_record_dialog)
        self.next_button.clicked.connect(self.fit)
        self.export_button.clicked.connect(self.export_dialog)
        self.check_button.clicked.connect(self.check_pending)
        self.warm_button.clicked.connect(self.warm_start_dialog)
        left_layout.addLayout(buttons)
        self.pair_guard = DriveRecordGuard()
        left_layout.addWidget(self.pair_guard.banner)
        self.safety_label = QLabel("")
        self.safety_label.setWordWrap(True)
        self.safety_label.setToolTip(
            "Safety check of the newest drive (amplitude, slew, window edges)"
        )
        left_layout.addWidget(self.safety_label)
        self.table = QTableWidget(0, 7)
        self.table.setHorizontalHeaderLabels(
            # Two-line headers: every column fits beside the plots at 1366 × 768.
            # e_max names its metric: the reported figure, as hrt metrics prints it.
            [
                "run",
                "method",
                f"e_max (m/s)\n{METRIC}",
                "(%)",
                "e_mean\n(m/s)",
                "(%)",
                "to break\n(m/s)",
            ]
        )
        for col in (3, 5):
            self.table.horizontalHeaderItem(col).setToolTip("percent of the first measured run")
        self.table.horizontalHeaderItem(6).setToolTip(
            "e_max (m/s) over the test up to the fracture: the load cell's ringing\n"
            "after the break (counted by eq. 35 while above 1 kN) left out"
        )
        self.table.setToolTip(
            "Velocity errors of eq. 35 over the loading (F > 1 kN), as in Table 1"
        )
        self.table.verticalHeader().setVisible(False)
        left_layout.addWidget(self.table, 1)
        splitter.addWidget(left)
        self.plots = IterationPlots(self._on_window)
        splitter.addWidget(self.plots)
        splitter.setStretchFactor(1, 3)
        splitter.setSizes([340, 960])
        layout.addWidget(splitter, 1)
        # The plausibility doubts of the initial drive's model (yellow, hidden when none).
        self.plausibility = QLabel("")
        self.plausibility.setWordWrap(True)
        self.plausibility.setStyleSheet("background: #fff3cd; color: #664d03; padding: 3px;")
        self.plausibility.setVisible(False)
        layout.addWidget(self.plausibility)
        self.finish_layout(layout)
        session.iterations_changed.connect(self._on_history)
        session.settings_changed.connect(lambda key: key == SETTINGS_KEY and self._sync_settings())
        self.rebuild()

    # -- settings --------------------------------------------------------------------------
    def values(self) -> dict[str, Any]:
        """The panel's settings (defaults filled in)."""
        return {**DEFAULTS, **(self.session.setting(SETTINGS_KEY) or {})}

    def c1_setting(self) -> float | None:
        """c₁ of the settings, None when the model's c₁(U) is to be used."""
        v = self.values()
        return None if v["use_model_c1"] else float(v["c1"])

    def _set(self, key: str, value: Any) -> None:
        values = self.values()
        if values.get(key) == value or (
            isinstance(value, float)
            and math.isclose(values.get(key, math.nan), value, rel_tol=1e-12)
        ):
            return
        values[key] = value
        set_setting(self.undo_stack, self.session, SETTINGS_KEY, values, f"set iteration {key}")

    def _sync_settings(self) -> None:
        values = self.values()
        with QSignalBlocker(self.method_combo):
            self.method_combo.setCurrentText(values["method"])
        with QSignalBlocker(self.base_combo):
            self.base_combo.setCurrentText(values["learn_from"])
        with QSignalBlocker(self.model_c1):
            self.model_c1.setChecked(bool(values["use_model_c1"]))
        for key, *_ in _SPINS:
            self.spins[key].show_si_value(float(values[key]))
        self.show_method_settings()
        self.plots.set_window(self.window())

    def show_method_settings(self) -> None:
        """Disable what the chosen method ignores (tooltip: why); show the c₁ it uses."""
        values = self.values()
        method = str(values["method"])
        ignored = ignored_settings(method)
        widgets = {"c1": self.spins["c1"], "p": self.spins["p"], "use_model_c1": self.model_c1}
        tips = {key: spin.base_tooltip for key, spin in self.spins.items()}
        for key, widget in widgets.items():
            reason = ignored.get(key)
            enabled = reason is None and not (key == "c1" and values["use_model_c1"])
            widget.setEnabled(enabled)
            if key in self.spin_labels:
                self.spin_labels[key].setEnabled(enabled)
            lines = [tips.get(key, "Use the c₁ fitted for the target velocity instead")]
            if key in self.spins:
                lines.append(units.tooltip_note("dimensionless"))
            if reason is not None:
                lines.append(f"Not used by {method}: {reason}")
            elif key == "c1" and values["use_model_c1"]:
                lines.append("Not used: the model's c₁(U) is ticked below")
            widget.setToolTip("\n".join(lines))
        c1, source = c1_in_use(method, self.session.model, values)
        self.c1_used.setText(f"{c1:.3f} ({source})" if c1 is not None else source)
        self.c1_used.setToolTip(
            "The c₁ of eq. 19 the chosen method uses for the next drive"
            + (
                "\n(the starting value: the update refines it against the measured run)"
                if method == "model-based"
                else ""
            )
        )

    def learning_settings(self) -> Any:
        """:class:`IterationSettings` from the panel."""
        v = self.values()
        return backend.iteration_settings(
            {
                "method": v["method"],
                "c1": self.c1_setting(),
                "p": float(v["p"]),
                "window_before_s": float(v["window_before_s"]),
                "window_after_s": float(v["window_after_s"]),
            }
        )

    def settings_or_report(self) -> Any:
        """:meth:`learning_settings`, or None after showing why they are invalid."""
        try:
            return self.learning_settings()
        except InputError as exc:
            show_error(self, "Invalid settings", exc)
            return None

    # -- history ---------------------------------------------------------------------------
    def window(self) -> tuple[float, float] | None:
        """Profiling window on the record learnt from: the loading widened by before/after."""
        run = self.base_run()
        span = None if run is None else backend.loading_span(run.record)
        if span is None:
            return None
        v = self.values()
        return span[0] - float(v["window_before_s"]), span[1] + float(v["window_after_s"])

    def _on_window(self, t0: float, t1: float, finished: bool) -> None:
        run = self.base_run()
        span = None if run is None else backend.loading_span(run.record)
        if span is None:
            self.status.setText("the profiling window needs a run with loading (force > 1 kN)")
            return
        values = self.values()
        values["window_before_s"] = max(0.0, span[0] - t0)
        values["window_after_s"] = max(0.0, t1 - span[1])
        set_setting(self.undo_stack, self.session, SETTINGS_KEY, values, "move profiling window")

    def rebuild(self) -> None:
        self._sync_settings()
        self._on_history()

    def _on_history(self) -> None:
        runs = self.session.iterations
        self.check_pair()
        target = float(self.values()["target_velocity_m_s"])
        velocities = [
            None if r.record is None else backend.measured_velocity(r.record) for r in runs
        ]
        self.plots.set_runs(runs, velocities, target)
        self.plots.set_window(self.window())
        pending = self.pending()
        if pending is None or pending.predicted_velocity_m_s is None:
            self.plots.set_prediction(None, None)
        else:
            self.plots.set_prediction(pending.drive.time_s, pending.predicted_velocity_m_s)
        if pending is None:
            self.safety_label.setText("")
        else:
            lines = [
                f"newest drive {pending.index}: {pending.settings.get('safety', 'not checked')}"
            ]
            # The facts of the check here; its warnings stand out in the banner.
            check = [
                line
                for line in pending.settings.get("check_before_shot") or []
                if not line.startswith("WARNING")
            ]
            if check:
                lines += ["check before the shot:", *check]
            self.safety_label.setText("\n".join(lines))
        self._show_check(pending)
        base = next((r for r in runs if r.record is not None and np.isfinite(r.e_max_m_s)), None)
        self.table.setRowCount(len(runs))
        for row, run in enumerate(runs):
            cells = [str(run.index), run.method]
            for value, ref in (
                (run.e_max_m_s, base and base.e_max_m_s),
                (run.e_mean_m_s, base and base.e_mean_m_s),
            ):
                ok = np.isfinite(value)
                cells.append(f"{value:.3f}" if ok else "—")
                cells.append(f"{100 * value / ref:.1f}" if ok and ref else "—")
            to_fracture = run.e_max_to_fracture_m_s
            cells.append(f"{to_fracture:.3f}" if np.isfinite(to_fracture) else "—")
            for col, text in enumerate(cells):
                item = QTableWidgetItem(text)
                item.setFlags(item.flags() & ~Qt.ItemFlag.ItemIsEditable)
                self.table.setItem(row, col, item)
        self.table.resizeColumnsToContents()
        # Every column in view (the splitter cannot make the left side narrower).
        header = self.table.horizontalHeader()
        width = header.length() + 2 * self.table.frameWidth()
        width += self.table.verticalScrollBar().sizeHint().width()
        self.table.setMinimumWidth(width)

    def update_overlay(self) -> None:
        """A model edit changes the prediction of the pending drive: recompute it.

        The check before the shot is not redone here (it takes a worker task, which
        would cancel a running one); it is marked stale until *Check before the shot*.
        """
        self.show_method_settings()  # the model's c₁(U) may have changed
        pending = self.pending()
        measured = self.source_run(pending)
        if pending is None or measured is None or self.session.model is None or pending.index == 0:
            self._show_check(pending)
            return
        target = float(self.values()["target_velocity_m_s"])
        c1 = self.c1_setting()
        pending.predicted_velocity_m_s = backend.predicted_velocity(
            self.session.model, pending.drive, measured.record, target, c1
        )
        self.plots.set_prediction(pending.drive.time_s, pending.predicted_velocity_m_s)
        self._show_check(pending)

    # -- actions ---------------------------------------------------------------------------
    def make_initial_drive(self) -> None:
        """Start a new history with the constant drive of the calibration table."""
        model = self.session.model
        if model is None:
            show_error(self, "No model", InputError("identify or load a model first"))
            return
        v = self.values()
        try:
            doubts = backend.initial_drive_checks(
                model, float(v["target_velocity_m_s"]), float(v["duration_s"])
            )
            drive = backend.initial_drive(
                model, float(v["target_velocity_m_s"]), float(v["duration_s"]), float(v["rate_Hz"])
            )
        except InputError as exc:
            show_error(self, "No initial drive", exc)
            return
        if self.session.iterations and (
            QMessageBox.question(
                self,
                "Start a new iteration history?",
                f"The {len(self.session.iterations)} runs of the current history are removed"
                " from the project (save it first to keep them).",
            )
            != QMessageBox.StandardButton.Yes
        ):
            return
        self.session.truncate_iterations(0)
        self.session.add_iteration(
            IterationRun(0, drive, method="initial", settings={"safety": "initial drive"})
        )
        self.status.setText(
            f"initial drive {float(drive.drive_V[0]):.3f} V for {v['target_velocity_m_s']:g} m/s"
        )
        self.show_doubts(doubts)

    def show_doubts(self, doubts: list[str]) -> None:
        """The plausibility warnings of the model in use, yellow; hidden when there are none."""
        self.plausibility.setText("\n".join(f"warning: {doubt}" for doubt in doubts))
        self.plausibility.setVisible(bool(doubts))

    def run_on_virtual_machine(self) -> None:
        """Play the pending drive on the virtual machine in the worker."""
        pending = self.pending()
        if pending is None:
            show_error(
                self,
                "Nothing to run",
                InputError("make an initial drive or compute the next one first"),
            )
            return
        force = float(self.values()["breaking_force_N"])
        first = self.session.iterations[0].settings.get("slack_m")
        slack = None if first is None or pending.index == 0 else float(first)

        def work(progress, cancel):
            progress(0.1, "simulating the test")
            return backend.run_virtual_test(pending.drive, force, seed=pending.index, slack_m=slack)

        def done(out: tuple[Any, float | None]) -> None:
            record, slack_used = out
            if slack_used is not None:
                pending.settings["slack_m"] = float(slack_used)
            self.attach_record(record)

        self.run_task(work, "Running on the virtual machine", done)

    def attach_record(self, record: Any) -> None:
        """The pending drive was played: store its record and errors."""
        pending = self.pending()
        if pending is None:
            show_error(
                self, "No pending drive", InputError("there is no drive waiting for a record")
            )
            return
        target = float(self.values()["target_velocity_m_s"])
        e_max, e_mean, to_fracture = backend.errors(record, target)
        pending.record, pending.e_max_m_s, pending.e_mean_m_s = record, e_max, e_mean
        pending.e_max_to_fracture_m_s = to_fracture
        self.session.update_iteration(len(self.session.iterations) - 1, pending)
        self.status.setText(
            f"run {pending.index}: e_max {METRIC} {e_max:.3f} m/s, e_mean {e_mean:.3f} m/s"
        )
        self.fit_finished.emit(pending)

    def import_record_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(
            self,
            "Import measured record",
            "",
            "Records (*.csv *.h5 *.hdf5 *.rsp *.tim *.tdms);;All files (*)",
        )
        if path:
            self.import_record(Path(path))

    def import_record(self, path: Path, options: Any = None) -> None:
        """Attach a measured record file to the pending drive.

        ``options`` (:class:`~hrt_gui.io.import_options.ImportOptions`, from the import
        dialog) say how to read it; ``None`` auto-detects.
        """
        from hrt_gui.gui.demo import read_any_record
        from hrt_gui.io.import_options import read_imported

        try:
            record = (
                read_any_record(Path(path)) if options is None else read_imported(path, options)
            )
        except InputError as exc:
            show_error(self, "Cannot read the record", exc)
            return
        self.attach_record(record)

    def fit(self) -> None:
        """Compute the next drive in the worker, with the predicted response."""
        run, model = self.base_run(), self.session.model
        if run is None or model is None or self.pending() is not None:
            show_error(
                self,
                "Nothing to learn from",
                InputError("run the newest drive (or import its record) before computing the next"),
            )
            return
        settings = self.settings_or_report()
        if settings is None or self.pair_refused("Next drive not computed"):
            return
        v = self.values()
        target = float(v["target_velocity_m_s"])
        try:
            self.show_doubts(backend.learning_checks(model, target))
        except InputError as exc:
            show_error(self, "Next drive not computed", exc)
            return
        method = str(v["method"])
        c1 = self.c1_setting()
        full_scale = model.machine.drive_full_scale
        drive = run.drive.__class__(
            run.drive.time_s, run.drive.drive_V, {**run.drive.metadata, "iteration": str(run.index)}
        )

        def work(progress, cancel):
            progress(0.1, f"{method} iteration")
            result = backend.iterate(method, model, drive, run.record, target, settings)
            cancel.check()
            progress(0.8, "predicting the next run")
            predicted = result.predicted_velocity
            if predicted is None or np.shape(predicted) != np.shape(result.drive.time_s):
                predicted = backend.predicted_velocity(model, result.drive, run.record, target, c1)
            report = result.safety or backend.check_drive(
                result.drive, run.drive, result.window, full_scale
            )
            cancel.check()
            progress(0.9, "check before the shot")
            check = shot_check(
                model, drive, run.record, result.drive, target, settings, str(result.method)
            )
            return result, predicted, report, check

        self.run_task(
            work, "Computing the next drive", lambda out: self._apply(run, *out, model=model)
        )

    def _apply(
        self,
        run: IterationRun,
        result: Any,
        predicted: np.ndarray,
        report: Any,
        check: Any,
        model: Any = None,
    ) -> None:
        new_drive = result.drive
        index = self.next_index()
        new_drive.metadata["iteration"] = str(index)
        self.shot = (new_drive, model, check)
        self.session.add_iteration(
            IterationRun(
                index,
                new_drive,
                method=str(result.method),
                predicted_velocity_m_s=np.asarray(predicted),
                settings={
                    "learned_from": run.index,
                    "safety": report.summary(),
                    "window_s": list(map(float, result.window)),
                    "check_before_shot": [] if check is None else check.summary_lines(),
                },
            )
        )
        self.status.setText(
            f"drive {index} ({result.method}, learnt from run {run.index}) ready:"
            f" {report.summary()}"
        )
        self.fit_finished.emit(result)

    def export_dialog(self) -> None:
        runs = self.session.iterations
        if not runs:
            show_error(self, "Nothing to export", InputError("no drive yet"))
            return
        path, _ = QFileDialog.getSaveFileName(
            self,
            "Export drive",
            f"drive_{runs[-1].index}.csv",
            "CSV (*.csv);;RPC III drive (*.drv *.rsp)",
        )
        if path:
            self.export(Path(path))

    def export(self, path: Path) -> tuple[Any, Any] | None:
        """Check and write the newest drive; shows the safety summary (or the refusal)."""
        runs = self.session.iterations
        if not runs or self.session.model is None:
            return None
        if self.pair_refused("Drive not exported"):
            return None
        newest = runs[-1]
        parent = self.source_run(newest) if "learned_from" in newest.settings else None
        previous = parent.drive if parent is not None else runs[-2].drive if len(runs) > 1 else None
        window = tuple(newest.settings["window_s"]) if "window_s" in newest.settings else None
        try:
            written, report = backend.export_drive(
                path, newest.drive, previous, window, self.session.model.machine.drive_full_scale
            )
        except InputError as exc:  # UnsafeDriveError included: nothing was written
            show_error(self, "Drive not exported", exc)
            return None
        inform(self, "Drive exported", f"{path}\n\nsafety check: {report.summary()}")
        self.status.setText(f"exported drive {newest.index} to {path}: {report.summary()}")
        return written, report
