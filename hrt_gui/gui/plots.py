"""Plot widgets: measured vs model overlays with residual, and plot export.

Every plot uses pyqtgraph's peak downsampling and clip-to-view so that a record of
millions of samples draws in a fraction of a second (only the visible range, reduced to
about two points per pixel column, is sent to the painter). Axes carry units and
pyqtgraph adds SI prefixes (time in ms, velocity in m/s). Time axes of an overlay and its
residual are linked; panels link further plots to the same axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from pyqtgraph import exporters
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QFileDialog, QGraphicsItem, QVBoxLayout, QWidget

from hrt_gui.errors import InputError
from hrt_gui.gui.backend import Overlay

#: Colours of successive overlays (measured, model) — readable on light and dark.
PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b"]
MODEL_COLOUR = "#ff7f0e"
MEASURED_COLOUR = "#1f77b4"


def configure_plot(plot: pg.PlotItem, y_label: str, y_unit: str, x_unit: str = "s") -> None:
    """Standard look: labels with units, grid, downsampling and clip-to-view."""
    plot.setLabel("left", y_label, units=y_unit)
    plot.setLabel("bottom", "time" if x_unit == "s" else "", units=x_unit)
    plot.showGrid(x=True, y=True, alpha=0.25)
    plot.setClipToView(True)
    plot.setDownsampling(auto=True, mode="peak")
    plot.addLegend(offset=(-10, 10), labelTextSize="8pt")
    # Axes (with their grid lines) change only when the range does: draw them from a
    # pixmap cache during live redraws of the curves.
    for name in ("left", "bottom"):
        plot.getAxis(name).setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)


def export_plot(item: pg.GraphicsObject, path: str | Path) -> Path:
    """Export a plot (or a layout of plots) to PNG, SVG or CSV, chosen by the suffix.

    CSV needs a single :class:`pyqtgraph.PlotItem`; for a layout its first plot is used.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        plot = item
        if not isinstance(plot, pg.PlotItem):
            plots = [i for i in item.items if isinstance(i, pg.PlotItem)]  # GraphicsLayout
            if not plots:
                raise InputError("no plot to export as CSV", path)
            plot = plots[0]
        exporter = exporters.CSVExporter(plot)
    elif suffix == ".svg":
        _export_svg(item, path)
        return path
    elif suffix in (".png", ".jpg", ".jpeg", ".tif", ".bmp"):
        exporter = exporters.ImageExporter(item)
    else:
        raise InputError("plot export needs a .png, .svg or .csv file name", path)
    exporter.export(str(path))
    return path


def _export_svg(item: pg.GraphicsObject, path: Path) -> None:
    """Vector export through Qt's own SVG generator.

    pyqtgraph 0.14's ``SVGExporter`` post-processes the SVG text Qt writes and fails on
    the path syntax of Qt 6.12 ("not enough values to unpack"); rendering the item's
    part of the scene into :class:`QSvgGenerator` gives the same vector drawing.
    """
    from PySide6.QtCore import QRectF, QSize
    from PySide6.QtGui import QPainter
    from PySide6.QtSvg import QSvgGenerator

    source = item.sceneBoundingRect()
    generator = QSvgGenerator()
    generator.setFileName(str(path))
    generator.setSize(QSize(int(source.width()), int(source.height())))
    generator.setViewBox(QRectF(0, 0, source.width(), source.height()))
    generator.setTitle(path.stem)
    generator.setDescription("hrt-gui plot")
    painter = QPainter(generator)
    try:
        item.scene().render(painter, QRectF(0, 0, source.width(), source.height()), source)
    finally:
        painter.end()


def export_dialog(parent: QWidget, item: pg.GraphicsObject, name: str) -> Path | None:
    """Ask for a file name and export ``item`` there."""
    path, _ = QFileDialog.getSaveFileName(
        parent,
        "Export plot",
        f"{name}.png",
        "PNG image (*.png);;SVG drawing (*.svg);;CSV data (*.csv)",
    )
    if not path:
        return None
    return export_plot(item, path)


class OverlayPlot(QWidget):
    """Measured vs model signals over time (top) and their residual (bottom).

    Attributes
    ----------
    signal_plot, residual_plot
        The two :class:`pyqtgraph.PlotItem`; their time axes are linked.
    measured_curves, model_curves, residual_curves
        One curve per overlay shown (tests read their data with ``getData()``).
    """

    def __init__(
        self, y_label: str = "velocity", y_unit: str = "m/s", parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.y_label, self.y_unit = y_label, y_unit
        self.graphics = pg.GraphicsLayoutWidget()
        self.graphics.setToolTip(
            "Measured (solid) and model (dashed) signals; residual = measured − model below.\n"
            "Wheel: zoom · drag: pan · right-click: export (PNG/SVG/CSV)"
        )
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.graphics)
        self.signal_plot: pg.PlotItem = self.graphics.addPlot(row=0, col=0)
        self.residual_plot: pg.PlotItem = self.graphics.addPlot(row=1, col=0)
        configure_plot(self.signal_plot, y_label, y_unit)
        configure_plot(self.residual_plot, "residual", y_unit)
        self.graphics.ci.layout.setRowStretchFactor(0, 3)
        self.graphics.ci.layout.setRowStretchFactor(1, 1)
        self.residual_plot.setXLink(self.signal_plot)
        self.fit_label = pg.TextItem(anchor=(0, 0), color=pg.getConfigOption("foreground"))
        font = self.fit_label.textItem.font()
        font.setBold(True)
        self.fit_label.setFont(font)
        self.fit_label.setParentItem(self.signal_plot.getViewBox())
        self.fit_label.setPos(8, 4)
        self.measured_curves: list[pg.PlotDataItem] = []
        self.model_curves: list[pg.PlotDataItem] = []
        self.residual_curves: list[pg.PlotDataItem] = []
        self.overlays: list[Overlay] = []
        self.fit_text = ""

    # -- content -------------------------------------------------------------------------
    def clear(self) -> None:
        """Remove every overlay."""
        for curve in self.measured_curves + self.model_curves:
            self.signal_plot.removeItem(curve)
        for curve in self.residual_curves:
            self.residual_plot.removeItem(curve)
        self.measured_curves, self.model_curves, self.residual_curves = [], [], []
        self.overlays = []
        self.fit_label.setText("")
        self.fit_text = ""

    def set_overlays(self, overlays: Sequence[Overlay]) -> None:
        """Show these overlays, reusing curves when the count is unchanged (fast redraw)."""
        overlays = list(overlays)
        if len(overlays) != len(self.measured_curves):
            self.clear()
            single = len(overlays) == 1
            for i, overlay in enumerate(overlays):
                colour = PALETTE[i % len(PALETTE)] if len(overlays) > 1 else MEASURED_COLOUR
                model_colour = colour if len(overlays) > 1 else MODEL_COLOUR
                measured = self.signal_plot.plot(
                    pen=pg.mkPen(colour, width=1),
                    name=f"{overlay.name} measured" if single else overlay.name,
                )
                # The measurement does not change while a parameter is edited: keep its
                # rendering as a pixmap so a live redraw only strokes the model curves.
                measured.curve.setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)
                self.measured_curves.append(measured)
                self.model_curves.append(
                    self.signal_plot.plot(
                        # Width 1: Qt strokes wider (and dashed wider) lines many times
                        # slower, which a live redraw of 100k samples cannot afford.
                        pen=pg.mkPen(model_colour, width=1, style=Qt.PenStyle.DashLine),
                        # Several overlays: one legend entry explains the dashes.
                        name=f"{overlay.name} model"
                        if single
                        else ("model (dashed)" if i == 0 else None),
                    )
                )
                self.residual_curves.append(self.residual_plot.plot(pen=pg.mkPen(colour, width=1)))
        self.overlays = overlays
        for overlay, m, s, r in zip(
            overlays, self.measured_curves, self.model_curves, self.residual_curves, strict=True
        ):
            m.setData(overlay.time_s, overlay.measured)
            s.setData(overlay.time_s, overlay.model)
            r.setData(overlay.time_s, overlay.residual)
        self._update_label()
        self.fit_view()

    def fit_view(self) -> None:
        """Scale both plots to the data once, then leave the range alone.

        Auto-range would rescan every curve (min/max of all samples) on each live
        redraw and invalidate the cached drawing of the measurement; the range is set
        when new records are shown and by the plot's "A" button.
        """
        for plot in (self.signal_plot, self.residual_plot):
            plot.enableAutoRange()
            plot.getViewBox().updateAutoRange()
            plot.disableAutoRange()

    def set_overlay(self, overlay: Overlay | None) -> None:
        """Show one overlay (or none)."""
        self.set_overlays([] if overlay is None else [overlay])

    def update_models(self, overlays: Sequence[Overlay]) -> None:
        """Replace only the model and residual curves (the live path of a parameter edit)."""
        if len(overlays) != len(self.model_curves):
            self.set_overlays(overlays)
            return
        self.overlays = list(overlays)
        for overlay, s, r in zip(overlays, self.model_curves, self.residual_curves, strict=True):
            s.setData(overlay.time_s, overlay.model)
            r.setData(overlay.time_s, overlay.residual)
        self._update_label()

    def _update_label(self) -> None:
        fits = [o.fit_percent for o in self.overlays if np.isfinite(o.fit_percent)]
        if not fits:
            text = ""
        elif len(fits) == 1:
            text = f"fit {fits[0]:.1f} %"
        else:
            text = f"fit {np.mean(fits):.1f} % mean ({min(fits):.1f}–{max(fits):.1f} %)"
        if text != self.fit_text:
            self.fit_text = text
            self.fit_label.setText(text)

    def export(self, path: str | Path) -> Path:
        """Export both plots (PNG/SVG) or the signal curves (CSV)."""
        return export_plot(
            self.graphics.ci if Path(path).suffix.lower() != ".csv" else self.signal_plot, path
        )
