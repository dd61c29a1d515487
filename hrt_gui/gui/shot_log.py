"""The shot log view: every run of the iteration with its specimen, browsable and comparable.

A table lists the runs of the session (:class:`hrt_gui.io.runs.IterationRun`): run,
method, specimen ID, material, nominal strength, operator, date (UTC), both error
figures (eq. 35 as written and over the test from hit to break) and the drive-record
check. Selecting any runs overlays their drives and measured velocities in the two plots
beside it, one colour per run; with none selected the plots show the newest run that has
a record, so that the previews are never blank while the log has a shot. The operator
fields are edited in the table; each edit is an undoable command
(:func:`hrt_gui.gui.commands.set_shot_field`).

"Watch folder" polls a controller's export folder with a QTimer: each new complete
record goes through :func:`hrt_gui.learning.intake.take_record` (checked against the
drive just exported) into the session's shot log. "Export CSV…" writes the log
(:func:`hrt_gui.io.runs.write_shot_log_csv`). The view computes nothing itself.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QSignalBlocker, QSize, Qt, QTimer, Signal
from PySide6.QtGui import QUndoStack
from PySide6.QtWidgets import (
    QAbstractItemView,
    QCheckBox,
    QFileDialog,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from hrt_gui.errors import InputError, WriteError
from hrt_gui.gui.commands import set_shot_field
from hrt_gui.gui.crash import show_error
from hrt_gui.gui.plots import configure_plot, set_curve
from hrt_gui.gui.state import Session
from hrt_gui.io.runs import IterationRun

#: Table columns: (header, what it shows, the shot-log field it edits or None).
COLUMNS: tuple[tuple[str, str | None], ...] = (
    ("run", None),
    ("method", None),
    ("specimen", "specimen_id"),
    ("material", "material"),
    ("strength (kN)", "nominal_strength_N"),
    ("operator", "operator"),
    ("notes", "notes"),
    ("date (UTC)", None),
    ("e_max test (m/s)", None),
    ("e_max eq. 35 (m/s)", None),
    ("check", None),
)

#: Colours of overlaid runs (repeating).
RUN_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf")


def _figure(value: float) -> str:
    return "" if not math.isfinite(value) else f"{value:.4f}"


class ShotLogView(QWidget):
    """The shot log of the session (module docstring).

    Signals
    -------
    taken(object)
        A watched record was handled; the argument is its
        :class:`~hrt_gui.learning.intake.IntakeResult`.
    """

    taken = Signal(object)

    def __init__(
        self, session: Session, undo_stack: QUndoStack, parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.setObjectName("ShotLogView")
        self.session = session
        self.undo_stack = undo_stack
        self.intake = None
        self.watch_drive: Path | None = None
        self.timer = QTimer(self)
        self.timer.setInterval(1000)
        self.timer.timeout.connect(self.poll_folder)

        self.table = QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels([name for name, _ in COLUMNS])
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.ExtendedSelection)
        self.table.verticalHeader().setVisible(False)
        self.table.itemSelectionChanged.connect(self._show_selected)
        self.table.itemChanged.connect(self._edited)

        self.graphics = pg.GraphicsLayoutWidget()
        # Low enough that the window, with this dock open, fits a 768 px high screen.
        self.graphics.setMinimumHeight(120)
        self.drive_plot = self.graphics.addPlot(row=0, col=0)
        configure_plot(self.drive_plot, "drive", "V")
        # Side by side, time axes linked: drives left, measured velocities right.
        self.velocity_plot = self.graphics.addPlot(row=0, col=1)
        configure_plot(self.velocity_plot, "velocity", "m/s")
        self.velocity_plot.setXLink(self.drive_plot)
        self.drive_curves: dict[int, pg.PlotDataItem] = {}
        self.velocity_curves: dict[int, pg.PlotDataItem] = {}

        self.watch_box = QCheckBox("Watch folder…")
        self.watch_box.setToolTip(
            "take each record the controller writes into a folder into the shot log,"
            " checked against the drive just exported"
        )
        self.watch_box.toggled.connect(self._watch_toggled)
        export = QPushButton("Export CSV…")
        export.clicked.connect(self.export_dialog)
        self.status = QLabel("")
        self.status.setWordWrap(True)
        buttons = QHBoxLayout()
        buttons.addWidget(self.watch_box)
        buttons.addWidget(export)
        buttons.addWidget(self.status, 1)

        self.preview_note = QLabel("")
        self.preview_note.setObjectName("ShotLogPreviewNote")
        right = QWidget()
        right_layout = QVBoxLayout(right)
        right_layout.setContentsMargins(0, 0, 0, 0)
        right_layout.addWidget(self.preview_note)
        right_layout.addWidget(self.graphics, 1)

        left = QWidget()
        left_layout = QVBoxLayout(left)
        left_layout.setContentsMargins(0, 0, 0, 0)
        left_layout.addWidget(self.table)
        left_layout.addLayout(buttons)
        splitter = QSplitter(Qt.Orientation.Horizontal)
        splitter.addWidget(left)
        splitter.addWidget(right)
        splitter.setSizes([600, 800])
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(splitter)

        session.iterations_changed.connect(self.refresh)
        session.replaced.connect(self.refresh)
        self.refresh()

    def sizeHint(self) -> QSize:
        """Compact: the dock opens low and leaves the height to the panels above it."""
        hint = super().sizeHint()
        return QSize(hint.width(), self.minimumSizeHint().height() + 24)

    # -- table -------------------------------------------------------------------------
    def _cells(self, run: IterationRun) -> list[str]:
        shot = run.shot
        strength = "" if shot.nominal_strength_N is None else f"{shot.nominal_strength_N / 1e3:g}"
        return [
            str(run.index),
            run.method,
            shot.specimen_id,
            shot.material,
            strength,
            shot.operator,
            shot.notes,
            shot.date_utc,
            _figure(run.e_max_to_fracture_m_s),
            _figure(run.e_max_m_s),
            str((shot.check or {}).get("status", "")),
        ]

    def refresh(self) -> None:
        """Rebuild the table from the session, keeping the selected runs."""
        selected = self.selected_runs()
        with QSignalBlocker(self.table):
            runs = self.session.iterations
            self.table.setRowCount(len(runs))
            for row, run in enumerate(runs):
                for column, text in enumerate(self._cells(run)):
                    item = QTableWidgetItem(text)
                    if COLUMNS[column][1] is None:
                        item.setFlags(item.flags() & ~Qt.ItemFlag.ItemIsEditable)
                    self.table.setItem(row, column, item)
            self.table.clearSelection()
            for row in (r for r in selected if r < len(runs)):
                self.table.selectRow(row)
        self.table.resizeColumnsToContents()
        self._show_selected()

    def selected_runs(self) -> list[int]:
        """Rows (positions in the session's runs) selected, in order."""
        return sorted({index.row() for index in self.table.selectionModel().selectedRows()})

    def select_runs(self, rows: list[int]) -> None:
        """Select these runs (others are deselected) and overlay them."""
        with QSignalBlocker(self.table):
            self.table.clearSelection()
            mode = self.table.selectionMode()
            self.table.setSelectionMode(QAbstractItemView.SelectionMode.MultiSelection)
            for row in rows:
                self.table.selectRow(row)
            self.table.setSelectionMode(mode)
        self._show_selected()

    def _edited(self, item: QTableWidgetItem) -> None:
        key = COLUMNS[item.column()][1]
        if key is None:
            return
        text = item.text().strip()
        value: object = text
        if key == "nominal_strength_N":
            try:
                value = None if not text else float(text) * 1e3  # the column shows kN
            except ValueError:
                value = text  # the shot log's check names what is wrong
        try:
            set_shot_field(self.undo_stack, self.session, item.row(), key, value)
        except InputError as exc:
            show_error(self, "Shot log not changed", exc)
            self.refresh()

    # -- plots -------------------------------------------------------------------------
    def _show_selected(self) -> None:
        for curves, plot in (
            (self.drive_curves, self.drive_plot),
            (self.velocity_curves, self.velocity_plot),
        ):
            for curve in curves.values():
                plot.removeItem(curve)
            curves.clear()
        from hrt_gui.gui.backend import measured_velocity

        rows = self.selected_runs()
        note = ""
        if not rows:
            rows = self._newest_recorded_run()
            if rows:
                run = self.session.iterations[rows[0]]
                note = f"run {run.index} (newest with a record); select runs to compare"
        self.preview_note.setText(note)
        for number, row in enumerate(rows):
            run = self.session.iterations[row]
            pen = pg.mkPen(RUN_COLOURS[number % len(RUN_COLOURS)], width=1.5)
            # Data first, then into the plot: an empty item has no bounds to auto-range on.
            curve = pg.PlotDataItem(pen=pen, name=f"run {run.index}")
            set_curve(curve, run.drive.time_s, np.asarray(run.drive.drive_V), follow_view=False)
            self.drive_plot.addItem(curve)
            self.drive_curves[run.index] = curve
            if run.record is not None:
                curve = pg.PlotDataItem(pen=pen, name=f"run {run.index}")
                velocity = np.asarray(measured_velocity(run.record))
                set_curve(curve, run.record.time_s, velocity, follow_view=False)
                self.velocity_plot.addItem(curve)
                self.velocity_curves[run.index] = curve

    def _newest_recorded_run(self) -> list[int]:
        runs = self.session.iterations
        recorded = [row for row, run in enumerate(runs) if run.record is not None]
        return recorded[-1:]

    # -- watch folder and export -------------------------------------------------------
    def _watch_toggled(self, on: bool) -> None:
        if not on:
            self.stop_watching()
            return
        folder = QFileDialog.getExistingDirectory(self, "Controller's export folder")
        if not folder:
            with QSignalBlocker(self.watch_box):
                self.watch_box.setChecked(False)
            return
        drive, _ = QFileDialog.getOpenFileName(
            self, "Drive just exported (cancel: the newest run's drive)"
        )
        self.start_watching(Path(folder), Path(drive) if drive else None)

    def start_watching(
        self, folder: Path, drive: Path | None = None, interval_s: float = 1.0
    ) -> None:
        """Poll ``folder`` every ``interval_s`` (records checked against ``drive``)."""
        from hrt_gui.io.watch import FolderWatcher

        try:
            watcher = FolderWatcher(folder)
            watcher.poll()  # what is there now is earlier shots; only new records count
        except InputError as exc:
            show_error(self, "Folder not watched", exc)
            with QSignalBlocker(self.watch_box):
                self.watch_box.setChecked(False)
            return
        self.intake, self.watch_drive = watcher, drive
        self.timer.setInterval(max(50, int(interval_s * 1000)))
        self.timer.start()
        with QSignalBlocker(self.watch_box):
            self.watch_box.setChecked(True)
        self.status.setText(f"watching {folder}")

    def stop_watching(self) -> None:
        """Stop polling."""
        self.timer.stop()
        self.intake = None
        with QSignalBlocker(self.watch_box):
            self.watch_box.setChecked(False)
        self.status.setText("")

    def poll_folder(self) -> None:
        """One poll: take each new complete record into the session's shot log."""
        from hrt_gui.gui.project_bridge import session_to_project
        from hrt_gui.learning.intake import IntakeResult, take_record

        if self.intake is None:
            return
        try:
            paths = self.intake.poll()
        except InputError as exc:
            self.stop_watching()
            show_error(self, "Folder no longer watched", exc)
            return
        for path in paths:
            project = session_to_project(self.session)  # shares the session's run objects
            known = set(project.records)
            count = len(project.iterations)
            try:
                result = take_record(project, path, self.watch_drive)
            except InputError as exc:
                result = IntakeResult(path, "error", None, str(exc))
                self.status.setText(result.message)
                self.taken.emit(result)
                continue
            for name in set(project.records) - known:
                self.session.add_record(name, *project.records[name])
            for run in project.iterations[count:]:
                self.session.add_iteration(run)
            if result.run_index is not None and result.status not in ("known", "error"):
                row = next(
                    i for i, r in enumerate(self.session.iterations) if r.index == result.run_index
                )
                self.session.update_iteration(row, self.session.iterations[row])
            self.status.setText(result.message)
            self.taken.emit(result)

    def export_dialog(self) -> None:
        """Ask for a CSV file and write the shot log there."""
        path, _ = QFileDialog.getSaveFileName(self, "Export shot log", "", "CSV (*.csv)")
        if path:
            self.export_csv(Path(path))

    def export_csv(self, path: Path) -> None:
        """Write the shot log of every run to ``path``."""
        from hrt_gui.io.runs import write_shot_log_csv

        try:
            write_shot_log_csv(path, self.session.iterations)
        except (InputError, WriteError) as exc:
            show_error(self, "Shot log not exported", exc)
            return
        self.status.setText(f"shot log written to {path}")
