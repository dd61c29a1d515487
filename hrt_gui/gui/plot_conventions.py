"""Plot conventions every panel shares: read at a glance, in operator units.

* **Legend outside the data.** :class:`OutsideLegend` sits in a strip above the view
  box, right-aligned; the strip's left end holds readouts (the crosshair value, a fit
  figure). Wide legends wrap into more rows; the strip grows with them, so no entry ever
  covers a curve.
* **Operator units on the axes.** :func:`set_axis_quantity` draws an axis of SI data in
  the unit of :data:`hrt_gui.gui.units.QUANTITIES` (time in ms, force in kN) with a fixed
  scale: no SI prefix that changes with the zoom (residuals in m/s beside velocities in
  m/s). :func:`count_axis` gives an iteration axis integer ticks and no prefix at all.
* **Zoom to the test.** :class:`TestZoom` shows hit − 5 ms … break + 5 ms
  (:func:`hrt_gui.gui.zoom_span.zoom_to_test_s`) by default; one button (key Z) toggles
  to the whole record and back. Panels link their time axes to the plot it zooms.
* **Crosshair readout.** :class:`Crosshair` follows the mouse with a vertical line and
  writes time and value in the strip above the plot.
* **Nothing clipped on a small screen.** :func:`fit_title` shows the longest form of a
  title that fits the plot's width (the full text in its tooltip), and
  :func:`keep_label_inside` puts a marker line's label on the side of the line, and in
  the form (long or short), that stays inside the view box.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QObject, QPointF, Qt, Signal
from PySide6.QtWidgets import QToolButton

from hrt_gui.gui import units

#: SI unit of an axis → display quantity of :mod:`hrt_gui.gui.units`.
AXIS_QUANTITIES = {
    "s": "time",
    "m/s": "velocity",
    "N": "force",
    "V": "drive",
    "m": "length",
    "Pa": "pressure",
}

#: Height of the strip above a plot without a legend (the readout's line).
STRIP_PX = 18

#: Distance in pixels a marker label keeps from the line it names and the view's edge.
LABEL_GAP_PX = 4


def set_axis_quantity(plot: pg.PlotItem, side: str, label: str, si_unit: str) -> None:
    """Label an axis of SI data in the display unit of its quantity, at a fixed scale.

    The SI unit is kept on the plot (``plot.si_units[side]``) for the CSV export, which
    writes the data as stored.
    """
    axis = plot.getAxis(side)
    axis.enableAutoSIPrefix(False)
    quantity = AXIS_QUANTITIES.get(si_unit)
    if not hasattr(plot, "si_units"):
        plot.si_units = {}
    plot.si_units[side] = si_unit
    if quantity is None:
        axis.setScale(1.0)
        axis.setLabel(label, units=si_unit or None)
        return
    shown = units.unit(quantity)
    axis.setScale(shown.scale)
    axis.setLabel(label, units=shown.label or None)


def count_axis(plot: pg.PlotItem, side: str, label: str) -> None:
    """An axis of counts (iterations): integer ticks, never an SI prefix or a factor."""
    axis = plot.getAxis(side)
    axis.enableAutoSIPrefix(False)
    axis.setScale(1.0)
    axis.setLabel(label)
    axis.setTickSpacing(1, 1)


def show_counts(plot: pg.PlotItem, counts: Sequence[int], side: str = "bottom") -> None:
    """Range of a count axis: whole numbers with half a step either side, ≤ 10 ticks."""
    axis = plot.getAxis(side)
    if len(counts) == 0:
        return
    low, high = min(counts), max(counts)
    step = max(1, int(np.ceil((high - low + 1) / 10)))
    axis.setTickSpacing(step, step)
    if side == "bottom":
        plot.setXRange(low - 0.5, high + 0.5, padding=0)


class OutsideLegend(pg.LegendItem):
    """A legend in a strip above the view box, so it never covers plotted data.

    The strip is the plot layout's top-axis row (hidden on these plots); its height
    follows the legend, which takes as many columns as the plot's width allows. Items
    placed with :meth:`add_readout` sit at the strip's left.
    """

    def __init__(self, plot: pg.PlotItem, columns: int = 4) -> None:
        self.plot: pg.PlotItem | None = None
        self.readouts: list[pg.GraphicsObject] = []
        self._fitting = False
        self._fitted: tuple = ()
        super().__init__(offset=None, labelTextSize="8pt", colCount=columns, horSpacing=5)
        # Tight entries: two columns of the iteration plots' names fit 200 px.
        self.layout.setContentsMargins(2, 0, 2, 0)
        self.plot = plot
        plot.legend = self  # PlotItem.addItem registers named curves here
        self.setParentItem(plot)
        self.setZValue(10)
        plot.vb.sigResized.connect(self.reposition)
        self.reposition()

    def add_readout(self, item: pg.GraphicsObject, first: bool = False) -> None:
        """Place a text item at the strip's left (after those already there, or first)."""
        item.setParentItem(self.plot)
        self.readouts.insert(0 if first else len(self.readouts), item)
        self.reposition()

    def addItem(self, item: pg.GraphicsObject, name: str) -> None:
        super().addItem(item, name)
        label = self.items[-1][1]
        label.item.document().setDocumentMargin(1)  # Qt's 4 px each side, per entry
        label.updateMin()
        self.updateSize()

    def updateSize(self) -> None:
        # The layout's own preferred size: pyqtgraph sums the entries' current widths,
        # which a previous, wider arrangement has stretched.
        hint = self.layout.effectiveSizeHint(Qt.SizeHint.PreferredSize)
        self.setGeometry(0, 0, hint.width(), hint.height())
        self.reposition()

    def row_width(self, columns: int) -> float:
        """Width in pixels of the legend laid out in ``columns`` columns.

        Measured on the legend's own grid layout (each column as wide as its widest
        entry, spacing and margins included), so short entries share a row with long
        ones. Leaves the legend in ``columns`` columns.
        """
        self._fitting = True
        try:
            self.setColumnCount(columns)
        finally:
            self._fitting = False
        return self.layout.effectiveSizeHint(Qt.SizeHint.PreferredSize).width()

    def _fit_columns(self, room: float) -> None:
        """As many columns as fit the view box's width (fewer rows, a lower strip)."""
        if self._fitting or not self.items or room <= 0:
            return
        key = (round(room), tuple(label.text for _s, label in self.items))
        if key == self._fitted:
            return
        wanted = next((c for c in range(len(self.items), 1, -1) if self.row_width(c) <= room), 1)
        self._fitted = key
        self._fitting = True
        try:
            self.setColumnCount(wanted)
        finally:
            self._fitting = False

    def reposition(self) -> None:
        """Keep the strip as tall as the legend and the legend at its right end."""
        plot = self.plot
        if plot is None or self._fitting:
            return
        box = plot.vb.geometry()  # in the plot's coordinates
        readout_width = sum(item.boundingRect().width() + 12 for item in self.readouts)
        self._fit_columns(box.width() - 8)
        shown = bool(self.items)
        self.setVisible(shown)
        # Beside the readouts when there is room, else on its own line below them.
        below = shown and self.readouts and self.width() + readout_width > box.width()
        legend_height = int(np.ceil(self.height())) + 2 if shown else 0
        height = max(legend_height + (STRIP_PX if below else 0), STRIP_PX)
        plot.layout.setRowFixedHeight(1, height)
        if shown:
            # Right-aligned over the view box; a legend wider than the box (one column
            # of long names on a narrow plot) starts at the plot's left edge instead of
            # reaching over the plot beside it.
            left = max(box.right() - self.width(), 0.0)
            self.setPos(QPointF(left, box.top() - self.height() - 1))
        x = box.left()
        for item in self.readouts:
            item.setPos(QPointF(x, box.top() - height - 1))
            x += item.boundingRect().width() + 12


def outside_legend(plot: pg.PlotItem, columns: int = 4) -> OutsideLegend:
    """Give a plot an :class:`OutsideLegend`, moving the entries of a legend it has."""
    old = plot.legend
    entries = [] if old is None else [(s.item, label.text) for s, label in old.items]
    if old is not None and old.scene() is not None:
        # Not setParentItem(None): pyqtgraph's legend re-anchors to its parent there.
        old.scene().removeItem(old)
    legend = OutsideLegend(plot, columns)
    for item, name in entries:
        legend.addItem(item, name)
    return legend


def fit_title(plot: pg.PlotItem, forms: Sequence[str], room_px: float, size: str = "9pt") -> str:
    """Title a plot with the first of ``forms`` (longest first) that fits ``room_px``.

    pyqtgraph keeps a title's minimum width at its text width, so a long title would
    widen its column (or be cut off at the widget's edge) on a small screen. The full
    text (``forms[0]``, HTML line breaks as spaces) stays in the title's tooltip. The
    last form is used when none fits. Returns the form shown.
    """
    label = plot.titleLabel
    chosen = forms[-1]
    for form in forms:
        plot.setTitle(form, size=size)
        if label.item.boundingRect().width() <= room_px:
            chosen = form
            break
    if label.text != chosen:
        plot.setTitle(chosen, size=size)
    # setTitle fixes the title row at one line's height; a wrapped form needs more.
    height = max(30.0, float(np.ceil(label.item.boundingRect().height())) + 4)
    label.setMaximumHeight(height)
    plot.layout.setRowFixedHeight(0, height)
    label.setToolTip(forms[0].replace("<br>", " "))
    return chosen


def keep_label_inside(
    line: pg.InfiniteLine, forms: Sequence[str] = (), prefer: str = "right"
) -> str:
    """Label a vertical line on the side, and in the form, that stays inside the view.

    ``forms`` are the label's texts, longest first (none: keep its text). The first
    form that fits between the line and the ``prefer`` edge ("right" or "left") of the
    view box is put there, else the first that fits on the other side, else the last
    form on the side with more room. The label keeps its height (its ``position``
    along the line). Returns the text shown.
    """
    label = getattr(line, "label", None)
    box = line.getViewBox()
    if label is None or box is None or not line.isVisible():
        return "" if label is None else label.toPlainText()
    view = box.sceneBoundingRect()
    x = box.mapViewToScene(QPointF(line.value(), 0.0)).x()
    room = {"right": view.right() - x, "left": x - view.left()}
    other = "left" if prefer == "right" else "right"
    texts = list(forms) or [label.toPlainText()]

    def width(text: str) -> float:
        label.setText(text)
        return label.boundingRect().width() + LABEL_GAP_PX

    choice = next(
        ((text, side) for side in (prefer, other) for text in texts if width(text) <= room[side]),
        (texts[-1], max(room, key=room.__getitem__)),
    )
    text, side = choice
    label.format = text  # what pyqtgraph's label redraws on a move of the line
    label.setText(text)
    anchor = (0.0, 0.5) if side == "right" else (1.0, 0.5)
    label.anchors = [anchor, anchor]
    label.updatePosition()
    return text


class Crosshair:
    """A vertical line under the mouse and the time and value there, above the plot."""

    def __init__(self, plot: pg.PlotItem, y_label: str, y_unit: str) -> None:
        self.plot = plot
        self.y_label = y_label
        self.y_quantity = AXIS_QUANTITIES.get(y_unit)
        self.y_unit = y_unit
        self.line = pg.InfiniteLine(
            angle=90, movable=False, pen=pg.mkPen((128, 128, 128, 140), style=Qt.PenStyle.DotLine)
        )
        self.line.setVisible(False)
        plot.addItem(self.line, ignoreBounds=True)
        self.label = pg.TextItem("", anchor=(0, 0), color=pg.getConfigOption("foreground"))
        self.text = ""
        legend = plot.legend
        if isinstance(legend, OutsideLegend):
            legend.add_readout(self.label)
        scene = plot.scene()
        if scene is not None:
            scene.sigMouseMoved.connect(self.follow)

    def follow(self, scene_pos: QPointF) -> None:
        """Show the readout at a scene position (inside the view box only)."""
        box = self.plot.vb
        if not box.sceneBoundingRect().contains(scene_pos):
            self.line.setVisible(False)
            return
        point = box.mapSceneToView(scene_pos)
        self.show_at(point.x(), point.y())

    def show_at(self, t_s: float, value: float) -> None:
        """Write ``t`` and the value at view coordinates (tests call this directly)."""
        self.line.setVisible(True)
        self.line.setPos(t_s)
        shown = (
            units.format_value(self.y_quantity, value)
            if self.y_quantity is not None
            else f"{value:.4g} {self.y_unit}".strip()
        )
        self.text = f"t {units.format_value('time', t_s)}   {self.y_label} {shown}"
        self.label.setText(self.text)
        if isinstance(self.plot.legend, OutsideLegend):
            self.plot.legend.reposition()


def data_x_extent(plots: Sequence[pg.PlotItem]) -> tuple[float, float] | None:
    """First and last time of every curve on these plots (full data, not the reduction)."""
    low, high = [], []
    for plot in plots:
        for item in plot.listDataItems():
            x = getattr(item, "full_data", (getattr(item, "xData", None), None))[0]
            if x is None or len(x) == 0:
                continue
            low.append(float(x[0]))
            high.append(float(x[-1]))
    return (min(low), max(high)) if low else None


class TestZoom(QObject):
    """Zoom to the test (default) or show the whole record, one button to toggle.

    Parameters
    ----------
    plots
        The plots of a panel with linked time axes; the first one's range is set.
    button
        Optional checkable button (checked = zoomed to the test, shortcut Z).

    Signals
    -------
    changed(bool)
        True when the view now shows the test, False for the whole record.
    """

    __test__ = False  # a class, not a test case, for pytest's collection
    changed = Signal(bool)

    def __init__(
        self,
        plots: Sequence[pg.PlotItem],
        button: QToolButton | None = None,
        whole: Callable[[], None] | None = None,
    ) -> None:
        super().__init__(button)
        self.plots = list(plots)
        self.button = button
        self.span: tuple[float, float] | None = None
        self.zoomed = True
        self._whole = whole
        if button is not None:
            button.setCheckable(True)
            button.setShortcut("Z")
            button.toggled.connect(self._on_button)
        self._show_button()

    def set_span(self, span: tuple[float, float] | None, apply: bool = True) -> None:
        """The test's time range (None: no test in the records shown)."""
        self.span = span
        self._show_button()
        if apply:
            self.apply()

    def apply(self) -> None:
        """Show the test when zoomed and there is one, else the whole record."""
        if self.zoomed and self.span is not None:
            self.plots[0].setXRange(*self.span, padding=0)
            self.changed.emit(True)
        else:
            self.show_whole()

    def show_whole(self) -> None:
        """The whole record on the time axis."""
        if self._whole is not None:
            self._whole()
        else:
            extent = data_x_extent(self.plots)
            if extent is not None and extent[1] > extent[0]:
                self.plots[0].setXRange(*extent, padding=0.02)
        self.changed.emit(False)

    def toggle(self) -> None:
        """Whole record ↔ test."""
        self.zoomed = not self.zoomed
        self._show_button()
        self.apply()

    def _on_button(self, checked: bool) -> None:
        if checked != self.zoomed:
            self.zoomed = checked
            self._show_button()
            self.apply()

    def _show_button(self) -> None:
        button = self.button
        if button is None:
            return
        blocked = button.blockSignals(True)
        button.setChecked(self.zoomed)
        button.blockSignals(blocked)
        button.setEnabled(self.span is not None)
        showing_test = self.zoomed and self.span is not None
        button.setText("Whole record (Z)" if showing_test else "Zoom to test (Z)")
        button.setToolTip(
            "No specimen test (force above 1 kN) in the records shown"
            if self.span is None
            else "Toggle between the test (hit − 5 ms … break + 5 ms) and the whole record"
        )
