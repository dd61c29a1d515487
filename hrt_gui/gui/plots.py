"""Plot widgets: measured vs model overlays with residual, and plot export.

Every plot uses pyqtgraph's peak downsampling and clip-to-view so that a record of
millions of samples draws in a fraction of a second (only the visible range, reduced to
about two points per pixel column, is sent to the painter). Axes, legends, the zoom to
the test and the crosshair follow :mod:`hrt_gui.gui.plot_conventions`. Time axes of an
overlay and its residual are linked; panels link further plots to the same axis.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from pyqtgraph import exporters
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import (
    QFileDialog,
    QGraphicsItem,
    QHBoxLayout,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from hrt_gui.errors import InputError
from hrt_gui.gui.backend import Overlay
from hrt_gui.gui.plot_conventions import (
    Crosshair,
    TestZoom,
    outside_legend,
    set_axis_quantity,
)

#: Colours of successive overlays (measured, model) — readable on light and dark.
PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b"]
MODEL_COLOUR = "#ff7f0e"
MEASURED_COLOUR = "#1f77b4"


def configure_plot(plot: pg.PlotItem, y_label: str, y_unit: str, x_unit: str = "s") -> None:
    """Standard look (:mod:`~hrt_gui.gui.plot_conventions`): operator units, legend
    outside the data, crosshair readout, grid, downsampling and clip-to-view.

    ``y_unit`` and ``x_unit`` are the SI units of the data; the axes show them in the
    display units of :mod:`hrt_gui.gui.units` (time in ms, force in kN).
    """
    set_axis_quantity(plot, "left", y_label, y_unit)
    set_axis_quantity(plot, "bottom", "time" if x_unit == "s" else "", x_unit)
    plot.showGrid(x=True, y=True, alpha=0.25)
    plot.setClipToView(True)
    plot.setDownsampling(auto=True, mode="peak")
    outside_legend(plot)
    plot.crosshair = Crosshair(plot, y_label, y_unit)
    # Equal left-axis widths keep linked time axes aligned above each other.
    plot.getAxis("left").setWidth(64)
    # Axes (with their grid lines) change only when the range does: draw them from a
    # pixmap cache during live redraws of the curves.
    for name in ("left", "bottom"):
        plot.getAxis(name).setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)


#: Above this many samples a curve is handed to pyqtgraph as a min/max envelope (level of
#: detail), refined to full resolution once the view shows few enough samples.
LOD_SAMPLES = 250_000


def envelope(
    x: np.ndarray, y: np.ndarray, points: int, *, compiled: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Peak-preserving reduction to about ``points`` samples: min and max of each block.

    Every extreme of the signal survives (the plot looks the same at any zoom coarser
    than one block), and pyqtgraph's own clip/downsample work then runs on a tenth of
    the data. ``y`` may be an on-demand residual
    (:class:`~hrt_gui.gui.overlay_kernels.Difference`). ``compiled=False`` forces the
    NumPy version (the reference the compiled one is tested against).
    """
    n = x.size
    factor = max(1, int(np.ceil(2 * n / points)))
    if factor == 1:
        return x, np.asarray(y)
    from hrt_gui.gui import overlay_kernels

    if compiled and overlay_kernels.AVAILABLE:  # the same numbers in one pass
        return overlay_kernels.envelope_fast(x, y, factor)
    m = n // factor
    blocks = np.asarray(y[: m * factor]).reshape(m, factor)
    xs = np.repeat(x[: m * factor : factor], 2)
    ys = np.empty(2 * m)
    ys[0::2] = blocks.min(axis=1)
    ys[1::2] = blocks.max(axis=1)
    return np.concatenate([xs, x[m * factor :]]), np.concatenate([ys, y[m * factor :]])


_ENVELOPES: dict[int, tuple[weakref.ref, weakref.ref, tuple[np.ndarray, np.ndarray]]] = {}


def cached_envelope(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`envelope` at :data:`LOD_SAMPLES`, computed once per pair of arrays.

    Pure NumPy, so a worker can prepare it (the record import does) and the GUI thread
    only looks it up. Entries go away with their arrays.
    """
    key = id(y)
    hit = _ENVELOPES.get(key)
    if hit is not None and hit[0]() is x and hit[1]() is y:
        return hit[2]
    result = envelope(x, y, LOD_SAMPLES)
    _ENVELOPES[key] = (weakref.ref(x), weakref.ref(y), result)
    weakref.finalize(y, _ENVELOPES.pop, key, None)
    return result


def set_curve(
    curve: pg.PlotDataItem, x: np.ndarray, y: np.ndarray, follow_view: bool = True
) -> None:
    """Give a curve its data; long data are kept in full and shown at a suitable detail.

    ``curve.full_data`` holds the full arrays (tests and CSV export read them there);
    :func:`refine_curves` re-selects the detail when the visible range changes.
    """
    curve.full_data = (x, y)
    if x.size <= LOD_SAMPLES:
        curve.setData(x, np.asarray(y), skipFiniteCheck=True)
        return
    view = curve.getViewBox() if follow_view else None
    _show_detail(curve, None if view is None else tuple(view.viewRange()[0]))


def _show_detail(curve: pg.PlotDataItem, x_range: tuple[float, float] | None) -> None:
    x, y = curve.full_data
    if x_range is not None:
        start = max(0, int(np.searchsorted(x, x_range[0])) - 1)
        stop = min(x.size, int(np.searchsorted(x, x_range[1])) + 1)
        if stop - start <= LOD_SAMPLES:
            # Few samples in view: full resolution there, the envelope elsewhere.
            curve.setData(x[start:stop], y[start:stop], skipFiniteCheck=True)
            return
    curve.setData(*cached_envelope(x, y), skipFiniteCheck=True)


def refine_curves(plot: pg.PlotItem) -> None:
    """After a zoom or pan: full resolution where few samples are visible, else envelope."""
    x_range = tuple(plot.getViewBox().viewRange()[0])
    for curve in plot.listDataItems():
        data = getattr(curve, "full_data", None)
        if data is not None and data[0].size > LOD_SAMPLES:
            _show_detail(curve, x_range)


def export_plot(item: pg.GraphicsObject, path: str | Path) -> Path:
    """Export a plot (or a layout of plots) to PNG, SVG or CSV, chosen by the suffix.

    CSV needs a single :class:`pyqtgraph.PlotItem` (for a layout its first plot is used)
    and holds the curves' full data, not the downsampled drawing.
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
        _export_csv(plot, path)
        return path
    elif suffix == ".svg":
        _export_svg(item, path)
        return path
    elif suffix in (".png", ".jpg", ".jpeg", ".tif", ".bmp"):
        exporter = exporters.ImageExporter(item)
    else:
        raise InputError("plot export needs a .png, .svg or .csv file name", path)
    exporter.export(str(path))
    return path


def _export_csv(plot: pg.PlotItem, path: Path) -> None:
    """Every named curve's full data (not the on-screen reduction) as CSV columns.

    Columns come in pairs ``<name> time_s, <name> <unit>``; shorter curves leave their
    cells empty below their end, as pyqtgraph's exporter does.
    """
    from hrt_gui.io.atomic import atomic_write_text

    # The data are SI whatever unit the axis shows.
    unit = getattr(plot, "si_units", {}).get("left") or plot.getAxis("left").labelUnits or "value"
    columns: list[np.ndarray] = []
    header: list[str] = []
    for curve in plot.listDataItems():
        x, y = getattr(curve, "full_data", (curve.xData, curve.yData))
        if x is None or len(x) == 0:
            continue
        name = (curve.name() or f"curve {len(columns) // 2 + 1}").replace(",", ";")
        header += [f"{name} time_s", f"{name} {unit}"]
        columns += [np.asarray(x, dtype=float), np.asarray(y, dtype=float)]
    if not columns:
        raise InputError("the plot has no data to export", path)
    rows = max(c.size for c in columns)
    text = [",".join(header)]
    cells = [[repr(v) for v in c.tolist()] + [""] * (rows - c.size) for c in columns]
    text += [",".join(row) for row in zip(*cells, strict=True)]
    atomic_write_text(path, "\n".join(text) + "\n")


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
    zoom, zoom_button
        :class:`~hrt_gui.gui.plot_conventions.TestZoom` of the two plots and its button.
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
        # Level of detail of long records follows the view, once a zoom or pan settles.
        self._refine_timer = QTimer(self)
        self._refine_timer.setSingleShot(True)
        self._refine_timer.setInterval(120)
        self._refine_timer.timeout.connect(self._refine)
        self.signal_plot.sigXRangeChanged.connect(lambda *_: self._refine_timer.start())
        self.fit_label = pg.TextItem(anchor=(0, 0), color=pg.getConfigOption("foreground"))
        font = self.fit_label.textItem.font()
        font.setBold(True)
        self.fit_label.setFont(font)
        # Above the data, left of the legend (the plot's readout strip).
        self.signal_plot.legend.add_readout(self.fit_label, first=True)
        self.zoom_button = QToolButton()
        self.zoom = TestZoom([self.signal_plot, self.residual_plot], self.zoom_button)
        self.zoom.changed.connect(lambda _zoomed: self._refine_timer.start())
        bar = QHBoxLayout()
        bar.setContentsMargins(0, 0, 0, 0)
        bar.addStretch(1)
        bar.addWidget(self.zoom_button)
        layout.insertLayout(0, bar)
        self.measured_curves: list[pg.PlotDataItem] = []
        self.model_curves: list[pg.PlotDataItem] = []
        self.residual_curves: list[pg.PlotDataItem] = []
        self.overlays: list[Overlay] = []
        self.fit_text = ""
        self._extent: tuple = ()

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
        """Show these overlays, reusing curves when the count is unchanged (fast redraw).

        The data are finite by construction (records are validated on reading, the
        models produce finite output), so pyqtgraph's per-sample finite check is skipped.
        """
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
        # Rescale only when different records are shown: a parameter edit must not undo
        # the operator's zoom.
        extent = tuple(
            (o.name, o.time_s.size, float(o.time_s[0])) for o in overlays if o.time_s.size
        )
        rescale = extent != self._extent
        for overlay, m, s, r in zip(
            overlays, self.measured_curves, self.model_curves, self.residual_curves, strict=True
        ):
            set_curve(m, overlay.time_s, overlay.measured, not rescale)
            set_curve(s, overlay.time_s, overlay.model, not rescale)
            set_curve(r, overlay.time_s, overlay.residual, not rescale)
        self._update_label()
        if rescale:
            self._extent = extent
            self.fit_view()

    def fit_view(self) -> None:
        """Scale both plots to their data once, then leave the range alone.

        Auto-range would rescan every curve (min/max of all samples, with NaN handling)
        on each live redraw and invalidate the cached drawing of the measurement. The
        range is computed here from the curves' data directly — one pass over the
        samples instead of pyqtgraph's repeated bounds and display-set computations,
        which matters for records of millions of samples. The "A" button rescales.
        """
        # The time axes are linked: one x range over both plots' data, y per plot.
        x_low, x_high, y_ranges = [], [], []
        for plot in (self.signal_plot, self.residual_plot):
            y_low, y_high = [], []
            for item in plot.listDataItems():
                x, y = item.xData, item.yData
                if x is None or y is None or len(x) == 0:
                    continue
                x_low.append(float(x[0]))
                x_high.append(float(x[-1]))
                y_low.append(float(np.min(y)))
                y_high.append(float(np.max(y)))
            y_ranges.append((min(y_low), max(y_high)) if y_low else None)
        for plot, y_range in zip((self.signal_plot, self.residual_plot), y_ranges, strict=True):
            plot.disableAutoRange()
            if y_range is None:
                continue
            bottom, top = y_range
            if top == bottom:
                bottom, top = bottom - 1e-3, top + 1e-3
            plot.setRange(xRange=(min(x_low), max(x_high)), yRange=(bottom, top), padding=0.02)
        if self.zoom.zoomed and self.zoom.span is not None:
            self.zoom.apply()

    def set_test_span(self, span: tuple[float, float] | None) -> None:
        """The specimen test's time range of the records shown (None: no test).

        Applied at the next rescale (new records), so a parameter edit keeps the zoom.
        """
        self.zoom.set_span(span, apply=False)

    def _refine(self) -> None:
        for plot in (self.signal_plot, self.residual_plot):
            refine_curves(plot)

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
            set_curve(s, overlay.time_s, overlay.model)
            set_curve(r, overlay.time_s, overlay.residual)
        self._update_label()

    def _update_label(self) -> None:
        fits = [o.fit_percent for o in self.overlays if np.isfinite(o.fit_percent)]
        if not fits:
            text = ""
        elif len(fits) == 1:
            text = f"fit as plotted {fits[0]:.1f} %"
        else:
            text = f"fit as plotted {np.mean(fits):.1f} % mean ({min(fits):.1f}–{max(fits):.1f} %)"
        if text != self.fit_text:
            self.fit_text = text
            self.fit_label.setText(text)

    def export(self, path: str | Path) -> Path:
        """Export both plots (PNG/SVG) or the signal curves (CSV)."""
        return export_plot(
            self.graphics.ci if Path(path).suffix.lower() != ".csv" else self.signal_plot, path
        )
