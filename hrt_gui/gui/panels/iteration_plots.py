"""Plots of the iteration panel: velocity, target, window, prediction, force, drive, errors.

Beside them the check before the shot (:mod:`hrt_gui.gui.panels.iteration_check`): its
banner above the plots, ``|1 − L·G|`` per frequency under the error history and the
check's forecast of the next run on the velocity plot.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QSignalBlocker, Qt, Signal
from PySide6.QtWidgets import QHBoxLayout, QToolButton, QVBoxLayout, QWidget

from hrt_gui.gui.panels.iteration_check import ConvergencePlot, ShotCheckBanner
from hrt_gui.gui.plot_conventions import (
    TestZoom,
    count_axis,
    outside_legend,
    set_axis_quantity,
    show_counts,
)
from hrt_gui.gui.plots import PALETTE, configure_plot
from hrt_gui.gui.state import IterationRun
from hrt_gui.gui.zoom_span import zoom_to_test_s
from hrt_gui.learning.settings import METRIC_VELOCITY_CUTOFF_HZ
from hrt_gui.signals.metrics import metric_label

if TYPE_CHECKING:
    from hrt_gui.gui.iteration_state import CheckView


#: Share of the plots' width the error history and the check take at most: the time
#: plots keep the rest (at 1366 × 768 their legends then fit in one or two rows).
RIGHT_COLUMN_SHARE = 0.4
#: ... but at least this wide (pixels): the check's legend in one column, its axis and
#: its shortest title.
RIGHT_COLUMN_MIN_PX = 180


class WindowDrawingViewBox(pg.ViewBox):
    """A view box on which Shift + drag draws a new profiling window."""

    def __init__(self, on_drawn: Callable[[float, float], None] | None = None) -> None:
        super().__init__()
        self.on_drawn = on_drawn
        self._start: float | None = None

    def mouseDragEvent(self, ev, axis=None) -> None:
        if (
            ev.button() == Qt.MouseButton.LeftButton
            and ev.modifiers() & Qt.KeyboardModifier.ShiftModifier
        ):
            ev.accept()
            x = self.mapSceneToView(ev.scenePos()).x()
            if ev.isStart():
                self._start = self.mapSceneToView(ev.buttonDownScenePos()).x()
            if self._start is not None and self.on_drawn is not None:
                self.on_drawn(min(self._start, x), max(self._start, x))
            if ev.isFinish():
                self._start = None
            return
        super().mouseDragEvent(ev, axis)


class IterationPlots(QWidget):
    """Velocity (target, runs, prediction, profiling window), force, drive and error plots.

    Signals
    -------
    window_moved(float, float, bool)
        The operator drew or dragged the profiling window: its start and end (s) and
        whether the drag finished.

    Attributes
    ----------
    target_curve, predicted_curve
        Target profile and the model's prediction of the next run.
    forecast_curve
        The check before the shot's forecast of the next run, drawn when it differs
        from ``predicted_curve`` (for the model-based update they are the same).
    convergence
        The check's ``|1 − L·G|`` plot (:class:`ConvergencePlot`).
    check_banner
        Whether the newest drive passed the check (:class:`ShotCheckBanner`).
    run_curves
        Measured velocity of each run (``run_curves[i]`` for ``runs[i]``).
    window_region
        The profiling window, draggable; Shift + drag on the plot draws a new one.
    zoom, test_span
        Zoom to the newest measured test (:class:`~hrt_gui.gui.plot_conventions.TestZoom`)
        over the linked velocity, force and drive plots, and that test's time range.
    """

    window_moved = Signal(float, float, bool)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        # The check's banner and the zoom button share a row: the plots get the height.
        bar = QHBoxLayout()
        bar.setContentsMargins(0, 0, 0, 0)
        self.check_banner = ShotCheckBanner()
        bar.addWidget(self.check_banner, 1)
        self.zoom_button = QToolButton()
        bar.addWidget(self.zoom_button, 0, Qt.AlignmentFlag.AlignTop)
        layout.addLayout(bar)
        self.graphics = pg.GraphicsLayoutWidget()
        self.graphics.setToolTip(
            "Drag the grey window or its edges; Shift + drag draws a new profiling window.\n"
            "Right-click: export (PNG/SVG/CSV)"
        )
        layout.addWidget(self.graphics)
        self.velocity_box = WindowDrawingViewBox(lambda a, b: self.window_moved.emit(a, b, False))
        self.velocity_plot: pg.PlotItem = self.graphics.addPlot(
            row=0, col=0, viewBox=self.velocity_box
        )
        self.force_plot: pg.PlotItem = self.graphics.addPlot(row=1, col=0)
        self.drive_plot: pg.PlotItem = self.graphics.addPlot(row=2, col=0)
        configure_plot(self.velocity_plot, "velocity", "m/s")
        configure_plot(self.force_plot, "force", "N")
        configure_plot(self.drive_plot, "drive", "V")
        for plot in (self.force_plot, self.drive_plot):
            plot.setXLink(self.velocity_plot)
        for plot in (self.velocity_plot, self.force_plot, self.drive_plot):
            plot.setAutoVisible(y=True)  # zoomed to the test, y fits what is shown
        self.zoom = TestZoom(
            [self.velocity_plot, self.force_plot, self.drive_plot], self.zoom_button
        )
        self.test_span: tuple[float, float] | None = None
        lay = self.graphics.ci.layout
        lay.setRowStretchFactor(0, 4)  # the velocity plot is the one read first
        lay.setRowStretchFactor(1, 1)
        lay.setRowStretchFactor(2, 1)
        self.error_plot: pg.PlotItem = self.graphics.addPlot(row=0, col=1)
        set_axis_quantity(self.error_plot, "left", "velocity error", "m/s")
        count_axis(self.error_plot, "bottom", "iteration")
        self.error_plot.showGrid(x=True, y=True, alpha=0.25)
        outside_legend(self.error_plot)
        self.convergence = ConvergencePlot(self.graphics.addPlot(row=1, col=1, rowspan=2))
        outside_legend(self.convergence.plot)
        # The right column's share (RIGHT_COLUMN_SHARE), the most resizeEvent allows.
        lay.setColumnStretchFactor(0, 3)
        lay.setColumnStretchFactor(1, 2)
        # The headline over the test (hit to break), eq. 35 as written beside it (dashed).
        self.e_max_curve = self.error_plot.plot(
            pen=pg.mkPen("#d62728", width=2), symbol="o", name="e_max test"
        )
        self.e_mean_curve = self.error_plot.plot(
            pen=pg.mkPen("#1f77b4", width=2), symbol="s", name="e_mean test"
        )
        self.e_max_eq35_curve = self.error_plot.plot(
            pen=pg.mkPen("#d62728", width=1, style=Qt.PenStyle.DashLine),
            symbol="o",
            symbolSize=5,
            name="e_max eq. 35",
        )
        self.error_plot.setToolTip(
            "e_max / e_mean over the test (hit to break) and e_max of eq. 35 as written,"
            f" velocity {metric_label(METRIC_VELOCITY_CUTOFF_HZ)}"
        )

        self.window_region = pg.LinearRegionItem(brush=pg.mkBrush(128, 128, 128, 50))
        self.window_region.setZValue(-10)
        self.window_region.setToolTip("Profiling window: the drive changes only inside it")
        self.window_region.sigRegionChangeFinished.connect(self._region_moved)
        self.window_region.setVisible(False)
        self.velocity_plot.addItem(self.window_region)
        self.target_curve = self.velocity_plot.plot(
            pen=pg.mkPen("#888888", width=2, style=Qt.PenStyle.DashLine), name="target"
        )
        self.predicted_curve = self.velocity_plot.plot(
            pen=pg.mkPen("#ff7f0e", width=2, style=Qt.PenStyle.DotLine), name="predicted next"
        )
        self.forecast_curve = self.velocity_plot.plot(
            pen=pg.mkPen("#8c564b", width=2, style=Qt.PenStyle.DashDotLine),
            name="forecast next (check)",
        )
        self.run_curves: list[pg.PlotDataItem] = []
        self.force_curves: list[pg.PlotDataItem] = []
        self.drive_curves: list[pg.PlotDataItem] = []
        self.set_forecast(None, None)

    def resizeEvent(self, event: Any) -> None:
        super().resizeEvent(event)
        # The time plots get two thirds: the right column's titles and legends would
        # otherwise claim their preferred width first on a small screen.
        width = event.size().width() - 4  # the graphics view fills this widget
        right = max(RIGHT_COLUMN_SHARE * width, RIGHT_COLUMN_MIN_PX)
        # The check's title takes the longest form that fits (pyqtgraph keeps a label's
        # minimum at its text width: a long title would widen the column again).
        # Its title row spans the view box's column only, right of the left axis.
        axis = self.convergence.plot.getAxis("left").width()
        self.convergence.fit_width(right - axis - 6)
        # The right column at exactly that width (the stretch factors of pyqtgraph's
        # grid only approximate it). No minimum on the left: that would feed back into
        # this widget's own minimum size and keep it from ever shrinking again.
        for plot in (self.error_plot, self.convergence.plot):
            plot.setMinimumWidth(right)
            plot.setMaximumWidth(right)
        # The graphics view sized its plots before this, held at the old widths'
        # minimum when shrinking: size them again to the view.
        self.graphics.ci.setGeometry(self.graphics.range)

    def _region_moved(self) -> None:
        t0, t1 = self.window_region.getRegion()
        self.window_moved.emit(float(t0), float(t1), True)

    def set_window(self, window: tuple[float, float] | None) -> None:
        """Show the profiling window (without echoing a change)."""
        self.window_region.setVisible(window is not None)
        if window is not None:
            with QSignalBlocker(self.window_region):
                self.window_region.setRegion(window)

    def set_runs(
        self, runs: list[IterationRun], velocities: list[np.ndarray | None], target: float
    ) -> None:
        """Draw every run (latest emphasised), the target, drives and the error history."""
        for plot, curves in (
            (self.velocity_plot, self.run_curves),
            (self.force_plot, self.force_curves),
            (self.drive_plot, self.drive_curves),
        ):
            for curve in curves:
                plot.removeItem(curve)
        self.run_curves, self.force_curves, self.drive_curves = [], [], []
        t_end = 0.0
        for i, (run, velocity) in enumerate(zip(runs, velocities, strict=True)):
            colour = PALETTE[i % len(PALETTE)]
            latest = i >= len(runs) - 2
            width = 2 if latest else 1
            name = f"run {run.index}" + ("" if run.record is not None else " (not run)")
            drive = self.drive_plot.plot(
                run.drive.time_s, run.drive.drive_V, pen=pg.mkPen(colour, width=width), name=name
            )
            self.drive_curves.append(drive)
            t_end = max(t_end, float(run.drive.time_s[-1]))
            if run.record is None or velocity is None:
                self.run_curves.append(self.velocity_plot.plot(pen=None))
                self.force_curves.append(self.force_plot.plot(pen=None))
                continue
            self.run_curves.append(
                self.velocity_plot.plot(
                    run.record.time_s, velocity, pen=pg.mkPen(colour, width=width), name=name
                )
            )
            self.force_curves.append(
                self.force_plot.plot(
                    run.record.time_s, run.record.force_N, pen=pg.mkPen(colour, width=width)
                )
            )
            t_end = max(t_end, float(run.record.time_s[-1]))
        if runs:
            self.target_curve.setData([0.0, t_end], [target, target])
        else:
            self.target_curve.setData([], [])
        done = [r for r in runs if r.record is not None and np.isfinite(r.e_max_m_s)]
        index = [r.index for r in done]
        self.e_max_curve.setData(index, [r.e_max_to_fracture_m_s for r in done])
        self.e_mean_curve.setData(index, [r.e_mean_to_fracture_m_s for r in done])
        self.e_max_eq35_curve.setData(index, [r.e_max_m_s for r in done])
        show_counts(self.error_plot, [r.index for r in done])
        measured = [r for r in runs if r.record is not None]
        span = (
            None
            if not measured
            else zoom_to_test_s(measured[-1].record.time_s, measured[-1].record.force_N)
        )
        # A new test (or the first) re-zooms; redrawing the same runs keeps the view.
        if span != self.test_span or not runs:
            self.test_span = span
            self.zoom.set_span(span)

    def set_prediction(self, time_s: np.ndarray | None, velocity: np.ndarray | None) -> None:
        """Show the model's prediction of the next run (or nothing)."""
        if time_s is None or velocity is None:
            self.predicted_curve.setData([], [])
        else:
            self.predicted_curve.setData(time_s, velocity)

    def set_forecast(self, time_s: np.ndarray | None, velocity: np.ndarray | None) -> None:
        """Show the check's forecast of the next run (or nothing)."""
        legend = self.velocity_plot.legend
        if time_s is None or velocity is None:
            self.forecast_curve.setData([], [])
            self.forecast_curve.setVisible(False)
            if legend is not None:
                legend.removeItem(self.forecast_curve)  # no legend entry for an empty curve
            return
        self.forecast_curve.setData(time_s, velocity)
        self.forecast_curve.setVisible(True)
        if legend is not None and legend.getLabel(self.forecast_curve) is None:
            legend.addItem(self.forecast_curve, self.forecast_curve.name())

    def set_shot_check(
        self, check: Any, *, lines: list[str] | None = None, stale: bool = False, note: str = ""
    ) -> None:
        """Show a check before the shot in the banner and the convergence plot."""
        self.convergence.set_check(check)
        self.check_banner.set_check(check, lines=lines, stale=stale, note=note)

    def show_check(self, view: CheckView) -> None:
        """Show the check before the shot of the pending drive: banner, curves, forecast."""
        self.set_shot_check(view.check, lines=view.lines, stale=view.stale, note=view.note)
        self.set_forecast(*(view.forecast or (None, None)))
