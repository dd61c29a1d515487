"""Panel 6: drive-signal iteration (Sections 4–5, Table 1).

The operator's loop: a constant initial drive from the calibration table, a run (on the
virtual machine, or a measured record imported from the real one), the errors of eq. 35,
the next drive from the chosen method with the model's prediction of the next run shown
*before* it is exported, and the export through the safety check. The profiling window is
drawn on the velocity plot (Shift + drag) or dragged; it sets the window's distances
before and after the test (the paper's 10 ms / 5 ms). Before the shot the model checks
the next drive — where the update converges (``|1 − L·G|`` per frequency), the forecast
of the next run, warnings where the drive relies on what the model cannot be trusted for
(:mod:`~hrt_gui.gui.panels.iteration_check`) — and a new specimen can start warm from the
last converged drive (:mod:`~hrt_gui.gui.panels.iteration_warm`).

The panel is a composition, in the manner of glue's state / artist / options split:

* :class:`~hrt_gui.gui.iteration_state.IterationState` — the settings and history
  lookups, Qt-free;
* :class:`~hrt_gui.gui.panels.iteration_controller.IterationController` — every action,
  calling the core through :mod:`hrt_gui.gui.backend` in the panel's worker; it reaches
  the panel only through the :class:`~hrt_gui.gui.panels.iteration_controller.IterationView`
  methods implemented here;
* widgets that show what they are given and signal what the operator does:
  :class:`~hrt_gui.gui.panels.iteration_widgets.SettingsBox`,
  :class:`~hrt_gui.gui.panels.iteration_widgets.ActionButtons`,
  :class:`~hrt_gui.gui.panels.iteration_widgets.StatusLines`,
  :class:`~hrt_gui.gui.panels.iteration_widgets.RunTable` (below a splitter, so four
  runs stay in view at 1366 × 768; the settings scroll on a low screen),
  :class:`~hrt_gui.gui.panels.iteration_consistency.DriveRecordBanner`,
  :class:`~hrt_gui.gui.panels.iteration_plots.IterationPlots` (with the check's banner)
  and the :class:`~hrt_gui.gui.panels.iteration_warm.WarmStartDialog`.

The panel itself only wires them: session events redraw the widgets from the state
(:meth:`IterationPanel.show_history`), widget signals call the controller. Its action
methods (:meth:`~IterationPanel.fit` and the rest) are the controller's, for the main
window's shortcuts and the screenshot script.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QDialog,
    QFileDialog,
    QLabel,
    QMessageBox,
    QSplitter,
    QVBoxLayout,
    QWidget,
)

from hrt_gui.errors import InputError
from hrt_gui.gui.crash import inform, show_error
from hrt_gui.gui.iteration_state import DEFAULTS, SETTINGS_KEY, IterationState
from hrt_gui.gui.panels.base import Panel
from hrt_gui.gui.panels.iteration_consistency import DriveRecordBanner
from hrt_gui.gui.panels.iteration_controller import IterationController
from hrt_gui.gui.panels.iteration_plots import IterationPlots
from hrt_gui.gui.panels.iteration_warm import WarmStartDialog
from hrt_gui.gui.panels.iteration_widgets import (
    ActionButtons,
    RunTable,
    SettingsBox,
    SettingsScroll,
    SettingsTableSplitter,
    StatusLines,
)

__all__ = ["DEFAULTS", "SETTINGS_KEY", "IterationPanel"]


class IterationPanel(Panel):
    """Target, profiling window, method, runs, prediction, Table-1 errors and export.

    Attributes
    ----------
    state
        The :class:`~hrt_gui.gui.iteration_state.IterationState` every part reads.
    controller
        The :class:`~hrt_gui.gui.panels.iteration_controller.IterationController`.
    settings_box, buttons, pair_banner, safety_label, table, plots, plausibility
        The widgets (see the module docstring); ``safety_label`` holds the safety report
        and the facts of the check of the pending drive (folded to its first line in
        ``status_lines``), ``plausibility`` the doubts about the model in use
        (:mod:`hrt_gui.learning.plausibility`).
    left_splitter, settings_scroll
        Settings and buttons above, the run table below; the settings in a scroll area
        for a low screen.
    """

    name = "iteration"
    title = "6 Iteration"
    role = "iteration"

    def __init__(self, session, undo_stack, parent: QWidget | None = None) -> None:
        super().__init__(session, undo_stack, parent)
        self.state = IterationState(session)
        self.controller = IterationController(session, undo_stack, self.state, self)
        layout = self.outer_layout()
        splitter = QSplitter(Qt.Orientation.Horizontal)
        # Settings above, the run table below, a handle between: the table keeps four
        # runs in view (at 1366 × 768 too); on a low screen the settings scroll, the
        # buttons below them stay in view.
        left = SettingsTableSplitter()
        controls = QWidget()
        left_layout = QVBoxLayout(controls)
        left_layout.setContentsMargins(0, 0, 0, 0)
        self.settings_box = SettingsBox()
        self.settings_box.edited.connect(self.controller.set_value)
        self.settings_scroll = SettingsScroll(self.settings_box)
        left_layout.addWidget(self.settings_scroll, 1)
        self.buttons = ActionButtons()
        actions: dict[str, Callable[[], Any]] = {
            "initial": self.make_initial_drive,
            "run": self.run_on_virtual_machine,
            "import": self.import_record_dialog,
            "next": self.fit,
            "export": self.export_dialog,
            "check": self.check_pending,
            "warm": self.warm_start_dialog,
        }
        self.buttons.triggered.connect(lambda action: actions[action]())
        left_layout.addWidget(self.buttons)
        self.pair_banner = DriveRecordBanner()
        left_layout.addWidget(self.pair_banner)
        self.status_lines = StatusLines(
            "Safety check of the newest drive (amplitude, slew, window edges)\n"
            "and the facts of its check before the shot"
        )
        self.safety_label = self.status_lines.label
        left_layout.addWidget(self.status_lines)
        left.addWidget(controls)
        self.table = RunTable()
        left.addWidget(self.table)
        self.left_splitter = left
        splitter.addWidget(left)
        self.plots = IterationPlots()
        self.plots.window_moved.connect(lambda t0, t1, _done: self.controller.set_window(t0, t1))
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
        session.iterations_changed.connect(self.show_history)
        session.settings_changed.connect(lambda key: key == SETTINGS_KEY and self.show_settings())
        self.rebuild()

    # -- the controller's view (IterationView; run_task is the Panel's) ------------------
    def show_error(self, title: str, exc: BaseException) -> None:
        """Show an error dialog."""
        show_error(self, title, exc)

    def inform(self, title: str, text: str) -> None:
        """Show an information dialog."""
        inform(self, title, text)

    def confirm(self, title: str, text: str) -> bool:
        """Ask a yes/no question."""
        return QMessageBox.question(self, title, text) == QMessageBox.StandardButton.Yes

    def set_status(self, text: str) -> None:
        """Show ``text`` in the status line."""
        self.status.setText(text)

    def finished(self, result: Any) -> None:
        """An action's result was applied: ``fit_finished``."""
        self.fit_finished.emit(result)

    def show_doubts(self, doubts: list[str]) -> None:
        """The plausibility warnings of the model in use, yellow; hidden when there are none."""
        self.plausibility.setText("\n".join(f"warning: {doubt}" for doubt in doubts))
        self.plausibility.setVisible(bool(doubts))

    def show_pair_check(self, check: Any, blocked: bool) -> None:
        """Show the drive ↔ record check; a refused pair blocks the export."""
        self.pair_banner.set_check(check)
        self.buttons.set_export_blocked(blocked)

    # -- state to widgets ----------------------------------------------------------------
    def show_settings(self) -> None:
        """Show the settings and the profiling window they set."""
        self.settings_box.show_values(self.state.values(), self.state.c1_in_use())
        self.plots.set_window(self.state.window())

    def show_history(self) -> None:
        """Redraw the runs, the pending drive's prediction and check, and the table."""
        self.controller.check_pair()
        self.plots.set_runs(
            self.state.runs, self.state.velocities(), self.state.target_velocity_m_s()
        )
        self.plots.set_window(self.state.window())
        self.plots.set_prediction(*(self.state.prediction() or (None, None)))
        self.status_lines.set_text(self.state.pending_summary())
        self.plots.show_check(self.state.check_view())
        self.table.show_runs(self.state.runs)

    def rebuild(self) -> None:
        self.show_settings()
        self.show_history()

    def update_overlay(self) -> None:
        """A model edit changes the prediction of the pending drive: recompute it.

        The check before the shot is only marked stale (see
        :meth:`~hrt_gui.gui.panels.iteration_controller.IterationController.refresh_prediction`).
        """
        # The model's c₁(U) may have changed.
        self.settings_box.show_method(self.state.values(), self.state.c1_in_use())
        if self.controller.refresh_prediction():
            self.plots.set_prediction(*(self.state.prediction() or (None, None)))
        self.plots.show_check(self.state.check_view())

    # -- actions (the controller's; file dialogs here) -----------------------------------
    def make_initial_drive(self) -> None:
        """Start a new history with the constant drive of the calibration table."""
        self.controller.make_initial_drive()

    def run_on_virtual_machine(self) -> None:
        """Play the pending drive on the virtual machine in the worker."""
        self.controller.run_on_virtual_machine()

    def fit(self) -> None:
        """Compute the next drive in the worker, with the predicted response."""
        self.controller.fit()

    def check_pending(self) -> None:
        """Redo the check before the shot of the pending drive in the worker."""
        self.controller.check_pending()

    def import_record(self, path: Path, options: Any = None) -> None:
        """Attach a measured record file to the pending drive.

        ``options`` (:class:`~hrt_gui.io.import_options.ImportOptions`, from the import
        dialog) say how to read it; ``None`` auto-detects.
        """
        self.controller.import_record(Path(path), options)

    def export(self, path: Path) -> tuple[Any, Any] | None:
        """Check and write the newest drive; shows the safety summary (or the refusal)."""
        return self.controller.export(Path(path))

    def import_record_dialog(self) -> None:
        """Ask for a measured record file and attach it to the pending drive."""
        path, _ = QFileDialog.getOpenFileName(
            self,
            "Import measured record",
            "",
            "Records (*.csv *.h5 *.hdf5 *.rsp *.tim *.tdms);;All files (*)",
        )
        if path:
            self.import_record(Path(path))

    def export_dialog(self) -> None:
        """Ask where to export the newest drive, then :meth:`export`."""
        runs = self.state.runs
        if not runs:
            self.show_error("Nothing to export", InputError("no drive yet"))
            return
        path, _ = QFileDialog.getSaveFileName(
            self,
            "Export drive",
            f"drive_{runs[-1].index}.csv",
            "CSV (*.csv);;RPC III drive (*.drv *.rsp)",
        )
        if path:
            self.export(Path(path))

    def warm_start_dialog(self) -> None:
        """Ask for the expected breaking force and mode, then warm-start."""
        inputs = self.controller.warm_start_inputs()
        if inputs is None:
            return
        reference, source, default = inputs
        dialog = WarmStartDialog(reference, default, self, source)
        accepted = dialog.exec() == QDialog.DialogCode.Accepted
        values = dialog.values()
        dialog.deleteLater()
        if accepted:
            self.controller.warm_start(*values)
