"""The main window: panels of Figure 5 as tabs, the parameter dock and the menus.

Layout: the model-parameter panel is a dock (left) so its edits are visible next to every
overlay; the identification steps 2–5 of Section 4.3 and the iteration are tabs. The
menus, drag-and-drop of record files and the window's QSettings live here; project files
(new/open/save/save-as, recent files, autosave and recovery) belong to the window's
:class:`~hrt_gui.gui.project_controller.ProjectController` (:attr:`MainWindow.projects`),
and the computations to the panels' workers and the core. A tab's panel is built when the
tab is first shown or asked for (:class:`~hrt_gui.gui.tab_panels.TabPanels`,
:attr:`MainWindow.panels`).
"""

from __future__ import annotations

import logging
from pathlib import Path

from PySide6.QtCore import QSettings, Qt, QTimer, QUrl, Signal
from PySide6.QtGui import QAction, QDesktopServices, QKeySequence, QUndoStack
from PySide6.QtWidgets import (
    QDockWidget,
    QFileDialog,
    QMainWindow,
    QMessageBox,
    QScrollArea,
    QStyle,
    QTabWidget,
    QWidget,
)

from hrt_gui import __version__
from hrt_gui.errors import InputError
from hrt_gui.gui import model_files, project_bridge
from hrt_gui.gui.crash import show_error
from hrt_gui.gui.demo import RECORD_SUFFIXES, read_any_record
from hrt_gui.gui.panels.base import Panel
from hrt_gui.gui.panels.c1 import C1Panel
from hrt_gui.gui.panels.calibration import CalibrationPanel
from hrt_gui.gui.panels.iteration import IterationPanel
from hrt_gui.gui.panels.parameters import ParametersPanel
from hrt_gui.gui.panels.shut_valve import ShutValvePanel
from hrt_gui.gui.panels.square_wave import SquareWavePanel
from hrt_gui.gui.plots import LOD_SAMPLES, cached_envelope
from hrt_gui.gui.project_controller import ProjectController
from hrt_gui.gui.record_import import NO_OVERLAY_ROLES, PrepareWhileReading
from hrt_gui.gui.state import Session
from hrt_gui.gui.tab_panels import TabPanels
from hrt_gui.gui.workers import TaskBar, TaskRunner, start_once
from hrt_gui.io.import_options import ImportOptions, read_imported
from hrt_gui.model.parameters import load_reference_machine

log = logging.getLogger(__name__)
#: File types File → Export report offers (the report's format follows the suffix).
REPORT_FILTERS = ("HTML report (*.html)", "PDF report (*.pdf)")


def _warm_up_overlay_kernels() -> None:
    """Import the overlay kernels and load their machine code (in a worker thread)."""
    from hrt_gui.gui import overlay_kernels

    overlay_kernels.warm_up()


class MainWindow(QMainWindow):
    """The application window.

    Signals
    -------
    project_loaded(str)
        A project (or the demo) was loaded; the argument names it.
    project_failed(object)
        Opening a project failed (the error was shown in a dialog).
    identified(object)
        "Identify all steps" finished; the argument is the pipeline's result.
    record_imported(str)
        A record file was read (in the worker) and added under this name.
    """

    project_loaded = Signal(str)
    project_failed = Signal(object)
    identified = Signal(object)
    record_imported = Signal(str)

    #: Load the compiled overlay kernels in the background once the window is shown
    #: (off for a rendering of the start window, which draws no record).
    warm_up_on_show = True

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("MainWindow")
        self.session = Session(load_reference_machine())
        self.undo_stack = QUndoStack(self)
        self.undo_stack.cleanChanged.connect(lambda clean: None)
        self.project_runner = TaskRunner(self)
        self.statusBar().addPermanentWidget(TaskBar(self.project_runner), 1)
        self.projects = ProjectController(
            self, self.session, self.undo_stack, self.project_runner, self.statusBar().showMessage
        )
        self.projects.loaded.connect(self.project_loaded)
        self.projects.loaded.connect(lambda _name: self._update_title())
        self.projects.failed.connect(self.project_failed)
        self.projects.recent_changed.connect(self._rebuild_recent_menu)

        self.parameters_panel = ParametersPanel(self.session, self.undo_stack)
        scroll = QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setWidget(self.parameters_panel)
        # The dock may be narrowed (or restored narrow) no further than its values stay
        # readable: below the panel's own minimum the fields were cut at the dock's edge.
        scroll_bar = scroll.style().pixelMetric(QStyle.PixelMetric.PM_ScrollBarExtent)
        scroll.setMinimumWidth(
            self.parameters_panel.minimumSizeHint().width() + scroll_bar + 2 * scroll.frameWidth()
        )
        scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.parameters_dock = QDockWidget("1 Parameters", self)
        self.parameters_dock.setObjectName("ParametersDock")
        self.parameters_dock.setWidget(scroll)
        self.addDockWidget(Qt.DockWidgetArea.LeftDockWidgetArea, self.parameters_dock)

        self.tabs = QTabWidget()
        self.tabs.setDocumentMode(True)
        # Each tab's panel (and its plots) is built on the tab's first show, or when code
        # asks for it: the window shows without the plots of the hidden tabs.
        self.panels = TabPanels(self.tabs, {"parameters": self.parameters_panel})
        for cls in (CalibrationPanel, ShutValvePanel, SquareWavePanel, C1Panel, IterationPanel):
            self.panels.add(cls.name, cls.title, lambda cls=cls: cls(self.session, self.undo_stack))
        self.setCentralWidget(self.tabs)
        from hrt_gui.gui.shot_log import ShotLogView

        self.shot_log = ShotLogView(self.session, self.undo_stack)
        self.shot_log_dock = QDockWidget("Shot log", self)
        self.shot_log_dock.setObjectName("ShotLogDock")
        self.shot_log_dock.setWidget(self.shot_log)
        self.addDockWidget(Qt.DockWidgetArea.BottomDockWidgetArea, self.shot_log_dock)
        self.session.dirty_changed.connect(lambda _d: self._update_title())
        self.session.replaced.connect(self._update_title)
        self._build_menus()
        self.setAcceptDrops(True)
        self.resize(1400, 860)
        self._restore_settings()
        self.panels.build_current()
        self._update_title()

    # -- project files (the controller's) ------------------------------------------------
    @property
    def ask_before_close(self) -> bool:
        """Ask before unsaved changes are lost (off in tests and batch use)."""
        return self.projects.ask_before_close

    @ask_before_close.setter
    def ask_before_close(self, value: bool) -> None:
        self.projects.ask_before_close = value

    @property
    def use_recovery(self) -> bool:
        """False for batch use (screenshots): no autosave, no recovery files touched."""
        return self.projects.use_recovery

    @use_recovery.setter
    def use_recovery(self, value: bool) -> None:
        self.projects.use_recovery = value

    def new_project(self) -> None:
        """An empty project (see :meth:`ProjectController.new_project`)."""
        self.projects.new_project()

    def open_demo(self) -> None:
        """Build and open the demo project in the background."""
        self.projects.open_demo()

    def load_demo(self, demo) -> None:
        """Show a built :class:`~hrt_gui.gui.demo.DemoProject`."""
        self.projects.load_demo(demo)

    def open_project(self, path: Path, confirm: bool = True) -> None:
        """Load a project file in the background (see the controller)."""
        self.projects.open_project(path, confirm)

    def offer_recovery(self) -> bool:
        """Offer the autosaves of windows that did not close cleanly."""
        return self.projects.offer_recovery()

    def recent_files(self) -> list[str]:
        """Recently opened or saved projects, newest first."""
        return self.projects.recent_files()

    # -- menus and shortcuts ---------------------------------------------------------------
    def _action(self, menu, text: str, slot, shortcut=None, tip: str = "") -> QAction:
        action = QAction(text, self)
        if shortcut is not None:
            action.setShortcut(QKeySequence(shortcut))
        action.setStatusTip(tip)
        action.setToolTip(tip)
        action.triggered.connect(slot)
        menu.addAction(action)
        return action

    def _build_menus(self) -> None:
        bar = self.menuBar()
        file_menu = bar.addMenu("&File")
        projects = self.projects
        self._action(file_menu, "&New project", projects.new_project, QKeySequence.StandardKey.New)
        self._action(
            file_menu, "&Open project…", projects.open_dialog, QKeySequence.StandardKey.Open
        )
        self.recent_menu = file_menu.addMenu("Open &recent")
        self._action(
            file_menu,
            "Open &demo project",
            projects.open_demo,
            "Ctrl+D",
            "the virtual machine's sample data",
        )
        file_menu.addSeparator()
        self._action(file_menu, "&Save", projects.save, QKeySequence.StandardKey.Save)
        self._action(file_menu, "Save &as…", projects.save_as, QKeySequence.StandardKey.SaveAs)
        file_menu.addSeparator()
        self._action(
            file_menu,
            "&Import record…",
            self.import_dialog,
            "Ctrl+I",
            "add a record to the current step",
        )
        self._action(
            file_menu,
            "Import record &with options…",
            lambda: [self.open_record(Path(p), ask=True) for p in self._ask_records()],
            tip="preview, map columns and units, use or save an import profile",
        )
        self._action(
            file_menu, "&Export plot…", self.export_plot_dialog, "Ctrl+E", "PNG, SVG or CSV"
        )
        self._action(
            file_menu,
            "Export &report…",
            self.export_report_dialog,
            None,
            "HTML or PDF report of machine, model and shots (with the shot log), tables as CSV",
        )
        self._action(
            file_menu, "Export shot &log…", self.shot_log.export_dialog, None, "CSV, a row per run"
        )
        file_menu.addSeparator()
        self._action(
            file_menu,
            "Import &model…",
            lambda: model_files.import_model_dialog(self, self.undo_stack, self.session),
            tip="a model.json (hrt identify) or a project's model",
        )
        self._action(
            file_menu,
            "E&xport model…",
            lambda: model_files.export_model_dialog(self, self.session),
            tip="model.json for hrt iterate / warm-start --model",
        )
        file_menu.addSeparator()
        self._action(file_menu, "&Quit", self.close, QKeySequence.StandardKey.Quit)
        edit_menu = bar.addMenu("&Edit")
        undo = self.undo_stack.createUndoAction(self, "&Undo")
        undo.setShortcut(QKeySequence.StandardKey.Undo)
        redo = self.undo_stack.createRedoAction(self, "&Redo")
        redo_keys = QKeySequence.keyBindings(QKeySequence.StandardKey.Redo)
        if QKeySequence("Ctrl+Y") not in redo_keys:  # the Windows habit, on every platform
            redo_keys.append(QKeySequence("Ctrl+Y"))
        redo.setShortcuts(redo_keys)
        edit_menu.addAction(undo)
        edit_menu.addAction(redo)
        run_menu = bar.addMenu("&Run")
        self._action(run_menu, "&Fit / compute (current panel)", self.fit_current, "Ctrl+F")
        self._action(
            run_menu,
            "Run on &virtual machine",
            lambda: self.panels["iteration"].run_on_virtual_machine(),
            "Ctrl+R",
        )
        self._action(
            run_menu,
            "&Identify all steps (Section 4.3)",
            self.identify_all,
            "Ctrl+Shift+F",
            "run steps 2–5 on the project's records in order",
        )
        self._action(run_menu, "&Cancel", self.cancel_all, "Esc")
        view_menu = bar.addMenu("&View")
        view_menu.addAction(self.parameters_dock.toggleViewAction())
        for i in range(self.tabs.count()):
            self._action(
                view_menu,
                self.tabs.tabText(i),
                lambda _=False, i=i: self.tabs.setCurrentIndex(i),
                f"Ctrl+{i + 2}",
            )
        help_menu = bar.addMenu("&Help")
        self._action(
            help_menu, "&User guide", self.open_user_guide, QKeySequence.StandardKey.HelpContents
        )
        self._action(help_menu, "&About", self.about)
        self._rebuild_recent_menu()

    # -- settings ----------------------------------------------------------------------------
    def showEvent(self, event) -> None:
        super().showEvent(event)
        if not self._shown_once:
            self._shown_once = True
            # The compiled overlay code (and scipy.signal behind it) is imported and loaded
            # in the background once the window is up: the window does not wait for it and
            # shares no interpreter time with it while it builds, and the first record
            # drawn finds it ready.
            if self.warm_up_on_show:
                QTimer.singleShot(
                    0, lambda: start_once("overlay kernels", _warm_up_overlay_kernels)
                )
            if QSettings().value("window/state") is None:
                # Docks get their size from the shown layout; the first time, make the
                # parameter dock wide enough for values, units and uncertainties.
                self.resizeDocks([self.parameters_dock], [460], Qt.Orientation.Horizontal)

    def _restore_settings(self) -> None:
        self._shown_once = False
        settings = QSettings()
        geometry = settings.value("window/geometry")
        if geometry is not None:
            self.restoreGeometry(geometry)
        state = settings.value("window/state")
        if state is not None:
            self.restoreState(state)
        tab = settings.value("window/tab", 0, type=int)
        self.tabs.setCurrentIndex(min(max(0, tab), self.tabs.count() - 1))

    def save_window_settings(self) -> None:
        """Store geometry, dock state and current tab in QSettings."""
        settings = QSettings()
        settings.setValue("window/geometry", self.saveGeometry())
        settings.setValue("window/state", self.saveState())
        settings.setValue("window/tab", self.tabs.currentIndex())

    def _rebuild_recent_menu(self) -> None:
        self.recent_menu.clear()
        files = self.projects.recent_files()
        for path in files:
            action = self.recent_menu.addAction(path)
            action.triggered.connect(lambda _=False, p=path: self.projects.open_project(Path(p)))
        self.recent_menu.setEnabled(bool(files))

    def _update_title(self) -> None:
        name = self.session.path.name if self.session.path else "untitled"
        if self.session.setting("demo"):
            name += " (demo)"
        if self.projects.salvaged_from is not None:
            name = f"{self.projects.salvaged_from.name} (intact parts, read-only)"
        self.setWindowTitle(f"hrt-gui — {name}[*]")
        self.setWindowModified(self.session.dirty)

    # -- project handling --------------------------------------------------------------------
    def current_panel(self) -> Panel:
        return self.tabs.currentWidget()

    # -- records -------------------------------------------------------------------------
    def _ask_records(self) -> list[str]:
        paths, _ = QFileDialog.getOpenFileNames(
            self,
            "Import records",
            "",
            "Records (*.csv *.h5 *.hdf5 *.rsp *.tim *.tdms);;All files (*)",
        )
        return paths

    def import_dialog(self) -> None:
        for path in self._ask_records():
            self.open_record(Path(path))

    def open_record(self, path: Path, *, ask: bool | None = None) -> None:
        """Import a record, through the import dialog when the file needs choices.

        A CSV file not in the project's own form opens :class:`ImportDialog` (its
        profile preselected when one was saved from a file with the same names row);
        other files are read directly. ``ask=True`` always shows the dialog.
        """
        from hrt_gui.gui.import_dialog import ImportDialog
        from hrt_gui.io.import_options import ProfileStore, needs_import_choices

        if not (ask or (ask is None and needs_import_choices(path))):
            self.import_record(path)
            return
        try:
            store = ProfileStore(project=self.session.setting("import_profiles", {}))
        except InputError as exc:
            show_error(self, "Cannot read the import profiles", exc)
            store = ProfileStore()
        dialog = ImportDialog(path, store, parent=self)
        try:
            if dialog.exec() != ImportDialog.DialogCode.Accepted:
                return
            options = dialog.options()
        finally:
            dialog.deleteLater()
        profiles = store.project_settings()
        if profiles != self.session.setting("import_profiles", {}):
            self.session.set_setting("import_profiles", profiles)
        self.import_record(path, options)

    def import_record(self, path: Path, options: ImportOptions | None = None) -> None:
        """Add a record file to the current panel's step (the iteration: the pending run).

        The file is read in the background with ``options`` (default: auto-detection);
        :attr:`record_imported` announces the name.
        """
        panel = self.current_panel()
        if isinstance(panel, IterationPanel):
            panel.import_record(path, options)
            return None
        from hrt_gui.gui import backend

        role, model = panel.role, self.session.model

        def envelopes(overlay) -> None:
            if overlay.time_s.size > LOD_SAMPLES:
                for values in (overlay.measured, overlay.model, overlay.residual):
                    cached_envelope(overlay.time_s, values)

        def work(progress, cancel):
            # Reading, differentiating the LVDT, simulating the model and reducing the
            # curves for the screen take seconds for a long record: all of it happens
            # off the GUI thread, and all but the read in a helper thread that starts as
            # soon as the channels it needs are read (record_import).
            progress(0.0, f"reading {path.name}")
            prep = PrepareWhileReading(role, path.stem, model, display=envelopes)
            try:
                record = (
                    read_any_record(path, observer=prep)
                    if options is None
                    else read_imported(path, options, observer=prep)
                )
                cancel.check()
                progress(0.5, "velocity and model overlay")
                prepared = prep.attach(record)
            finally:
                prep.close()
            cancel.check()
            backend.measured_velocity(record)
            if not prepared and model is not None and role not in NO_OVERLAY_ROLES:
                progress(0.7, "model overlay")
                envelopes(backend.step_overlay(role, path.stem, model, record))
            return record

        def done(record) -> None:
            name = self.session.add_record(path.stem, role, record)
            self.statusBar().showMessage(f"imported {path.name} as '{name}' ({role})", 5000)
            self.record_imported.emit(name)

        self.project_runner.start(
            work,
            f"Importing {path.name}",
            on_result=done,
            on_error=lambda exc: show_error(self, "Cannot import the record", exc),
        )
        return None

    def dragEnterEvent(self, event) -> None:
        if event.mimeData().hasUrls():
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:
        for url in event.mimeData().urls():
            self.open_path(Path(url.toLocalFile()))
        event.acceptProposedAction()

    def open_path(self, path: Path) -> None:
        """A dropped or command-line file: a project opens, a record is imported."""
        if project_bridge.is_project_file(path):
            self.open_project(path)
        elif path.suffix.lower() in RECORD_SUFFIXES:
            self.open_record(path)
        else:
            show_error(self, "Unknown file", InputError("not a project or record file", path))

    # -- misc ----------------------------------------------------------------------------
    def fit_current(self) -> None:
        fit = getattr(self.current_panel(), "fit", None)
        if fit is not None:
            fit()

    def identify_all(self) -> None:
        """Run the whole identification of Section 4.3 in the background (undoable result)."""
        from hrt_gui.identification.pipeline import identify

        session = self.session
        windows = session.setting("calibration_windows") or {}
        calibration = session.records_by_role("calibration")
        shut = session.records_by_role("shut_valve")
        square = [r for _n, r in session.records_by_role("square_wave")]
        specimen = [r for _n, r in session.records_by_role("specimen")]
        if not calibration or not shut or not square:
            show_error(
                self,
                "Cannot identify",
                InputError("needs calibration, shut-valve and square-wave records"),
            )
            return
        shut_times = session.setting("shut_times") or {}
        kwargs = {
            "calibration_windows": [
                tuple(windows[n]) if n in windows else None for n, _r in calibration
            ],
            "shut_time_s": shut_times.get(shut[0][0]),
        }
        machine = session.machine

        def work(progress, cancel):
            return identify(
                machine,
                [r for _n, r in calibration],
                shut[0][1],
                square,
                specimen,
                progress=progress,
                cancel=cancel,
                **kwargs,
            )

        self.project_runner.start(
            work,
            "Identifying the model (Section 4.3)",
            on_result=self._identified,
            on_error=lambda exc: show_error(self, "Identification failed", exc),
        )

    def _identified(self, identification) -> None:
        from hrt_gui.gui.commands import set_model

        steps = {"specimen": "c1"}
        for step, fit in identification.fits.items():
            self.session.set_fit(steps.get(step, step), fit)
        set_model(self.undo_stack, self.session, identification.model, "identify all steps")
        self.identified.emit(identification)
        self.statusBar().showMessage("model identified (Section 4.3 steps 1–5)", 8000)

    def cancel_all(self) -> None:
        self.project_runner.cancel()
        for panel in self.panels.built_panels():
            panel.runner.cancel()

    def export_plot_dialog(self) -> None:
        from hrt_gui.gui.plots import export_dialog

        panel = self.current_panel()
        graphics = getattr(getattr(panel, "overlay", None), "graphics", None) or getattr(
            getattr(panel, "plots", None), "graphics", None
        )
        if graphics is None:
            return
        try:
            export_dialog(self, graphics.ci, panel.name)
        except InputError as exc:
            show_error(self, "Plot not exported", exc)

    def export_report_dialog(self) -> None:
        """Ask for an HTML or PDF file and write the report of the open project there."""
        path, chosen = QFileDialog.getSaveFileName(
            self, "Export report", "", ";;".join(REPORT_FILTERS)
        )
        if path:
            path = Path(path)
            if path.suffix.lower() not in (".html", ".htm", ".pdf"):
                path = path.with_suffix(".pdf" if chosen == REPORT_FILTERS[1] else ".html")
            self.export_report(path)

    def export_report(self, path: Path, csv_dir: Path | None = None) -> list[Path]:
        """Write the report of the session (:mod:`hrt_gui.report`) to ``path``.

        Returns the files written (none when it failed; the error is shown).
        """
        from hrt_gui.errors import WriteError
        from hrt_gui.report import build_report, write_report

        if path.suffix.lower() not in (".html", ".htm", ".pdf"):
            path = path.with_suffix(".html")
        name = self.session.path.stem if self.session.path is not None else "unsaved project"
        content = build_report(
            project_bridge.session_to_project(self.session), title=f"hrt_gui report: {name}"
        )
        try:
            written = write_report(content, path, csv_dir=csv_dir, overwrite=True)
        except (InputError, WriteError) as exc:
            show_error(self, "Report not written", exc)
            return []
        self.statusBar().showMessage(f"report written to {written[0]}", 5000)
        return [Path(p) for p in written]

    def open_user_guide(self) -> None:
        from hrt_gui.gui.help import system_environment, user_guide_path

        with system_environment():  # the desktop's browser, not the bundle's libraries
            QDesktopServices.openUrl(QUrl.fromLocalFile(str(user_guide_path())))

    def about(self) -> None:
        QMessageBox.about(
            self,
            "About hrt-gui",
            f"hrt-gui {__version__}\nModel identification and learning control for hydraulic"
            " high-rate testing machines (Section 4.3, Figure 5 of the paper).",
        )

    def closeEvent(self, event) -> None:
        if not self.projects.confirm_discard():
            event.ignore()
            return
        self.cancel_all()
        self.project_runner.wait(10000)
        self.save_window_settings()
        self.projects.shutdown()  # a clean exit leaves nothing to recover
        super().closeEvent(event)
