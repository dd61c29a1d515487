"""Line charts of a report, laid out once and drawn as SVG or as PDF vector paths.

A report must render without Qt and without a plotting library, so its few charts
(time series with a shaded test window) are laid out here, in a plain coordinate system
of the chart's own size (origin top left, y downwards, units of 1/96 inch in SVG and
scaled to points in PDF): axes with "nice" ticks, units in the axis labels, a legend to
the right of the plot area so it never covers data, and min/max decimation so a
100k-sample record stays a few kilobytes per curve without losing its peaks.
:func:`layout_chart` computes all of that; :mod:`hrt_gui.report.svg` and
:mod:`hrt_gui.report.pdf` only draw the :class:`ChartLayout` it returns.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from hrt_gui.record import FloatArray

#: Colours of successive curves (colour-blind safe, Okabe–Ito).
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
#: Largest number of points drawn per curve; more are decimated to min/max pairs.
MAX_POINTS = 1500
#: Fill of the shaded test window, frame and grid colours.
BAND_COLOUR, FRAME_COLOUR, GRID_COLOUR = "#d9d9d9", "#444444", "#eeeeee"
#: Font sizes of tick and axis labels and of the title, in the chart's units.
FONT_SIZE, TITLE_SIZE = 11.0, 13.0
#: Dash pattern of dashed curves (on, off), in the chart's units.
DASH = (5.0, 3.0)
_LEGEND_W = 190.0
_MARGINS = (62.0, _LEGEND_W + 16.0, 26.0, 42.0)  # left, right, top, bottom


@dataclass
class Series:
    """One curve: x and y in display units, a legend label and an optional dash style."""

    x: FloatArray
    y: FloatArray
    label: str
    dashed: bool = False


@dataclass
class Chart:
    """A line chart with labelled axes (labels carry the units, e.g. ``"time (ms)"``).

    ``band`` shades an x interval (the test from hit to break), ``band_label`` names it
    in the legend.
    """

    title: str
    x_label: str
    y_label: str
    series: list[Series] = field(default_factory=list)
    band: tuple[float, float] | None = None
    band_label: str = "test (hit to break)"
    width_px: int = 720
    height_px: int = 240


@dataclass(frozen=True)
class Label:
    """Text at ``(x, y)`` (its baseline), anchored ``"start"``, ``"middle"`` or ``"end"``.

    ``rotated`` text runs upwards (the y-axis label), turned 90° about its anchor.
    """

    x: float
    y: float
    text: str
    anchor: str = "start"
    size: float = FONT_SIZE
    bold: bool = False
    rotated: bool = False


@dataclass(frozen=True)
class Rect:
    """A rectangle: top-left corner, width and height."""

    x: float
    y: float
    width: float
    height: float


@dataclass(frozen=True)
class Curve:
    """One decimated curve in chart coordinates (``points`` is n × 2, finite)."""

    points: FloatArray
    colour: str
    dashed: bool


@dataclass(frozen=True)
class LegendEntry:
    """One legend row: a mark (a short line, or a swatch of the band) and its label.

    ``(x, y)`` is the left end of the mark's row on the label's baseline.
    """

    x: float
    y: float
    label: str
    colour: str
    kind: str = "line"  # "line" or "band"
    dashed: bool = False


@dataclass
class ChartLayout:
    """Everything a renderer draws, in the chart's coordinates (module docstring)."""

    width: float
    height: float
    plot: Rect
    title: Label
    band: Rect | None
    grid_x: list[float]
    grid_y: list[float]
    labels: list[Label]
    curves: list[Curve]
    legend: list[LegendEntry]


def nice_ticks(low: float, high: float, count: int = 5) -> list[float]:
    """Round tick values covering ``[low, high]`` (steps of 1, 2 or 5 × 10ⁿ)."""
    if not (math.isfinite(low) and math.isfinite(high)):
        return []
    if high <= low:
        high = low + 1.0
    raw = (high - low) / max(count, 1)
    magnitude = 10.0 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1, 2, 5, 10) if m * magnitude >= raw)
    first = math.ceil(low / step) * step
    ticks = []
    value = first
    while value <= high + 1e-9 * step:
        ticks.append(0.0 if abs(value) < 1e-12 * step else value)
        value += step
    return ticks


def decimate(x: FloatArray, y: FloatArray, max_points: int = MAX_POINTS) -> tuple:
    """Keep each bucket's minimum and maximum so peaks survive the thinning."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.size <= max_points:
        return x, y
    buckets = max_points // 2
    edges = np.linspace(0, x.size, buckets + 1).astype(int)
    keep: list[int] = []
    for start, stop in itertools.pairwise(edges):
        if stop <= start:
            continue
        part = y[start:stop]
        pair = sorted((start + int(np.argmin(part)), start + int(np.argmax(part))))
        keep.extend(pair)
    index = np.unique(np.asarray(keep))
    return x[index], y[index]


def format_tick(value: float, step: float) -> str:
    """A tick value with as many decimals as the tick step needs."""
    decimals = max(0, -math.floor(math.log10(step))) if step > 0 else 0
    return f"{value:.{decimals}f}"


def _ranges(chart: Chart) -> tuple[float, float, float, float]:
    finite = [
        (np.asarray(s.x, float), np.asarray(s.y, float)) for s in chart.series if len(s.x) > 0
    ]
    xs = np.concatenate([x for x, _ in finite]) if finite else np.array([0.0, 1.0])
    ys = np.concatenate([y for _, y in finite]) if finite else np.array([0.0, 1.0])
    ys = ys[np.isfinite(ys)]
    x_low, x_high = float(np.nanmin(xs)), float(np.nanmax(xs))
    y_low, y_high = (float(ys.min()), float(ys.max())) if ys.size else (0.0, 1.0)
    pad = 0.05 * (y_high - y_low or 1.0)
    return x_low, x_high, y_low - pad, y_high + pad


def layout_chart(chart: Chart) -> ChartLayout:
    """Lay out ``chart`` in its own ``width_px`` × ``height_px`` coordinates."""
    left, right, top, bottom = _MARGINS
    width, height = float(chart.width_px), float(chart.height_px)
    plot = Rect(left, top, width - left - right, height - top - bottom)
    x_low, x_high, y_low, y_high = _ranges(chart)
    x_ticks, y_ticks = nice_ticks(x_low, x_high), nice_ticks(y_low, y_high)

    def sx(value: FloatArray | float) -> FloatArray | float:
        return left + (value - x_low) / ((x_high - x_low) or 1.0) * plot.width

    def sy(value: FloatArray | float) -> FloatArray | float:
        return top + (1.0 - (value - y_low) / ((y_high - y_low) or 1.0)) * plot.height

    legend_x = left + plot.width + 12
    legend: list[LegendEntry] = []
    band = None
    if chart.band is not None:
        a, b = (max(min(v, x_high), x_low) for v in chart.band)
        band = Rect(float(sx(a)), top, max(float(sx(b) - sx(a)), 0.5), plot.height)
        legend.append(LegendEntry(legend_x, top + 10, chart.band_label, BAND_COLOUR, "band"))
    x_step = x_ticks[1] - x_ticks[0] if len(x_ticks) > 1 else 1.0
    y_step = y_ticks[1] - y_ticks[0] if len(y_ticks) > 1 else 1.0
    labels = [
        Label(float(sx(t)), top + plot.height + 14, format_tick(t, x_step), "middle")
        for t in x_ticks
    ]
    labels += [Label(left - 5, float(sy(t)) + 4, format_tick(t, y_step), "end") for t in y_ticks]
    labels.append(Label(left + plot.width / 2, height - 8, chart.x_label, "middle"))
    labels.append(Label(14, top + plot.height / 2, chart.y_label, "middle", rotated=True))
    curves = []
    for number, series in enumerate(chart.series):
        colour = PALETTE[number % len(PALETTE)]
        x, y = decimate(series.x, series.y)
        ok = np.isfinite(x) & np.isfinite(y)
        points = np.column_stack([sx(x[ok]), sy(y[ok])]) if ok.any() else np.zeros((0, 2))
        curves.append(Curve(points, colour, series.dashed))
        row_y = top + 10 + 16 * len(legend)
        legend.append(LegendEntry(legend_x, row_y, series.label, colour, "line", series.dashed))
    return ChartLayout(
        width=width,
        height=height,
        plot=plot,
        title=Label(left, 16, chart.title, size=TITLE_SIZE, bold=True),
        band=band,
        grid_x=[float(sx(t)) for t in x_ticks],
        grid_y=[float(sy(t)) for t in y_ticks],
        labels=labels,
        curves=curves,
        legend=legend,
    )
