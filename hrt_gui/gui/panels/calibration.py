"""Panel 2: velocity calibration table (Section 4.3 step 2).

Constant-drive runs without specimen; each run's steady-state window is detected by
:func:`hrt_gui.identification.calibration.fit_calibration` and shown as a draggable
region; dragging it changes the window used by the next fit (undoable). The table is
plotted as drive (V) against velocity (m/s) with the measured points and the deadband
shaded, and its points are editable in the table beside it.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QSignalBlocker
from PySide6.QtWidgets import (
    QListWidget,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from hrt_gui.errors import InputError
from hrt_gui.gui import backend
from hrt_gui.gui.commands import set_model, set_setting
from hrt_gui.gui.crash import show_error
from hrt_gui.gui.panels.base import Panel
from hrt_gui.gui.plots import OverlayPlot, configure_plot
from hrt_gui.model.calibration import CalibrationTable

WINDOWS_KEY = "calibration_windows"


class CalibrationPanel(Panel):
    """Calibration records, their steady-state windows, the table and its plot."""

    name = "calibration"
    title = "2 Calibration"
    role = "calibration"

    def __init__(self, session, undo_stack, parent: QWidget | None = None) -> None:
        super().__init__(session, undo_stack, parent)
        layout = self.outer_layout()
        splitter, left_layout = self.split_layout()
        self.record_list = QListWidget()
        self.record_list.setToolTip("Constant-drive runs without specimen (drop record files here)")
        self.record_list.currentRowChanged.connect(lambda _row: self.refresh_model_overlay())
        left_layout.addWidget(self.record_list, 1)
        self.fit_button = QPushButton("Fit calibration table")
        self.fit_button.setToolTip(
            "Detect steady states (or use the windows shown) and fit the table (Ctrl+F)"
        )
        self.fit_button.clicked.connect(self.fit)
        left_layout.addWidget(self.fit_button)
        self.table = QTableWidget(0, 2)
        self.table.setHorizontalHeaderLabels(["drive (V)", "velocity (m/s)"])
        self.table.setToolTip("Calibration points: edit a value to change the table (undoable)")
        self.table.itemChanged.connect(self._on_table_item)
        left_layout.addWidget(self.table, 2)

        plots = QWidget()
        plots_layout = QVBoxLayout(plots)
        plots_layout.setContentsMargins(0, 0, 0, 0)
        self.overlay = OverlayPlot("velocity", "m/s")
        self.region = pg.LinearRegionItem(brush=pg.mkBrush(80, 160, 80, 50))
        self.region.setZValue(-10)
        self.region.setToolTip("Steady-state window: drag it or its edges")
        self.region.sigRegionChangeFinished.connect(self._on_region_moved)
        self.region.setVisible(False)
        self.overlay.signal_plot.addItem(self.region)
        plots_layout.addWidget(self.overlay, 3)
        self.table_plot_widget = pg.PlotWidget()
        self.table_plot: pg.PlotItem = self.table_plot_widget.getPlotItem()
        configure_plot(self.table_plot, "velocity", "m/s", x_unit="V")
        self.table_plot.setLabel("bottom", "drive", units="V")
        self.table_curve = self.table_plot.plot(
            pen=pg.mkPen("#ff7f0e", width=2), symbol="o", symbolSize=6, name="table"
        )
        self.points_scatter = pg.ScatterPlotItem(
            pen=pg.mkPen("#1f77b4"), brush=pg.mkBrush("#1f77b4"), size=8, name="measured"
        )
        self.table_plot.addItem(self.points_scatter)
        self.points_errors = pg.ErrorBarItem(pen=pg.mkPen("#1f77b4"))
        self.table_plot.addItem(self.points_errors)
        self.deadband = pg.LinearRegionItem(movable=False, brush=pg.mkBrush(200, 80, 80, 60))
        self.deadband.setToolTip("Deadband: drive range with no steady motion (spool overlap)")
        self.deadband.setVisible(False)
        self.table_plot.addItem(self.deadband)
        plots_layout.addWidget(self.table_plot_widget, 2)
        splitter.addWidget(plots)
        splitter.setStretchFactor(1, 3)
        splitter.setSizes([300, 900])
        layout.addWidget(splitter, 1)
        self.finish_layout(layout)
        session.settings_changed.connect(self._on_setting)
        session.fits_changed.connect(lambda step: step == "calibration" and self._show_points())
        self.rebuild()

    # -- session -> widgets --------------------------------------------------------------
    def records(self) -> list[tuple[str, object]]:
        return self.session.records_by_role(self.role)

    def current_name(self) -> str | None:
        item = self.record_list.currentItem()
        return None if item is None else item.text()

    def rebuild(self) -> None:
        current = self.current_name()
        with QSignalBlocker(self.record_list):
            self.record_list.clear()
            names = [name for name, _ in self.records()]
            self.record_list.addItems(names)
            if names:
                self.record_list.setCurrentRow(names.index(current) if current in names else 0)
        self._show_points()

    def windows(self) -> dict[str, list[float]]:
        """The steady-state window per record name (from the last fit or a drag)."""
        return dict(self.session.setting(WINDOWS_KEY) or {})

    def update_overlay(self) -> None:
        name = self.current_name()
        model = self.session.model
        self._show_table()
        record = dict(self.records()).get(name) if name else None
        if record is None or model is None:
            self.overlay.set_overlay(None)
            self.region.setVisible(False)
            return
        overlay = backend.step_overlay(self.role, name, model, record)
        self.overlay.set_overlays([overlay])
        window = self.windows().get(name)
        self.region.setVisible(window is not None)
        if window is not None:
            with QSignalBlocker(self.region):
                self.region.setRegion(window)

    def _show_table(self) -> None:
        model = self.session.model
        with QSignalBlocker(self.table):
            if model is None:
                self.table.setRowCount(0)
                self.table_curve.setData([], [])
                return
            table = model.calibration
            self.table.setRowCount(table.drive_V.size)
            for row, (d, v) in enumerate(zip(table.drive_V, table.velocity_m_s, strict=True)):
                self.table.setItem(row, 0, QTableWidgetItem(f"{d:.6g}"))
                self.table.setItem(row, 1, QTableWidgetItem(f"{v:.6g}"))
        self.table_curve.setData(table.drive_V, table.velocity_m_s)
        flat = np.flatnonzero(np.diff(table.velocity_m_s) == 0)
        self.deadband.setVisible(flat.size > 0)
        if flat.size:
            self.deadband.setRegion((table.drive_V[flat[0]], table.drive_V[flat[-1] + 1]))

    def _show_points(self) -> None:
        fit = self.session.fits.get("calibration")
        points = getattr(fit, "points", ()) or ()
        drive = np.array([p.drive_V for p in points], dtype=float)
        velocity = np.array([p.velocity_m_s for p in points], dtype=float)
        sigma = np.array([p.uncertainty_m_s for p in points], dtype=float)
        self.points_scatter.setData(drive, velocity)
        if points:
            self.points_errors.setData(x=drive, y=velocity, height=2 * np.nan_to_num(sigma))
        else:
            self.points_errors.setData(x=np.zeros(0), y=np.zeros(0), height=np.zeros(0))

    def _on_setting(self, key: str) -> None:
        if key == WINDOWS_KEY and self.isVisible():
            self.refresh_model_overlay()

    # -- widgets -> session ----------------------------------------------------------------
    def _on_region_moved(self) -> None:
        name = self.current_name()
        if name is None:
            return
        windows = self.windows()
        t0, t1 = (float(x) for x in self.region.getRegion())
        windows[name] = [t0, t1]
        set_setting(self.undo_stack, self.session, WINDOWS_KEY, windows, "move steady-state window")

    def _on_table_item(self, item: QTableWidgetItem) -> None:
        model = self.session.model
        if model is None:
            return
        drive = model.calibration.drive_V.copy()
        velocity = model.calibration.velocity_m_s.copy()
        try:
            value = float(item.text())
            (drive if item.column() == 0 else velocity)[item.row()] = value
            table = CalibrationTable(drive, velocity)
        except (ValueError, InputError) as exc:
            show_error(
                self,
                "Invalid calibration point",
                InputError(str(exc), location=f"row {item.row() + 1}"),
            )
            self._show_table()
            return
        set_model(
            self.undo_stack,
            self.session,
            model.with_updates(calibration=table),
            "edit calibration point",
        )

    def fit(self) -> None:
        """Fit the table in the worker; the result replaces the model's table (undoable)."""
        records = self.records()
        if not records:
            show_error(self, "Nothing to fit", InputError("no calibration records in the project"))
            return
        from hrt_gui.identification.calibration import fit_calibration
        from hrt_gui.identification.plausibility import check_calibration_record

        saved = self.windows()
        names = [n for n, _ in records]
        windows = [tuple(saved[n]) if n in saved else None for n in names]
        recs = [r for _, r in records]
        machine = self.session.machine

        def work(progress, cancel):
            # A record that is no constant-drive run is refused with the reason first.
            for name, record, window in zip(names, recs, windows, strict=True):
                check_calibration_record(record, machine, name, check_plateau=window is None)
            return fit_calibration(recs, windows, machine=machine, progress=progress, cancel=cancel)

        self.run_task(work, "Fitting the calibration table", lambda fit: self._apply(fit, names))

    def _apply(self, fit, names: list[str]) -> None:
        self.session.set_fit("calibration", fit)
        windows = self.windows()
        for name, window in zip(names, fit.windows, strict=False):
            windows[name] = [float(window[0]), float(window[1])]
        self.undo_stack.beginMacro("fit calibration table")
        set_setting(self.undo_stack, self.session, WINDOWS_KEY, windows, "steady-state windows")
        if fit.table is not None and self.session.model is not None:
            set_model(
                self.undo_stack,
                self.session,
                backend.with_fit(self.session.model, "calibration", fit, calibration=fit.table),
                "fit calibration table",
            )
        self.undo_stack.endMacro()
        self.status.setText(
            f"calibration table from {len(fit.points)} runs, fit {fit.fit_percent:.1f} %"
        )
        self.refresh_model_overlay()
        self.fit_finished.emit(fit)
