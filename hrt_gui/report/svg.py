"""Line charts as standalone SVG text, for reports that open in any browser.

A report must render without Qt and without a plotting library on the machine that
reads it, so the few charts it needs (time series with a shaded test window) are
written as plain SVG: axes with "nice" ticks, units in the axis labels, a legend to the
right of the plot area so it never covers data, and min/max decimation so a
100k-sample record stays a few kilobytes per curve without losing its peaks.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from html import escape

import numpy as np

from hrt_gui.record import FloatArray

#: Colours of successive curves (colour-blind safe, Okabe–Ito).
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
#: Largest number of points drawn per curve; more are decimated to min/max pairs.
MAX_POINTS = 1500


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


def _format_tick(value: float, step: float) -> str:
    decimals = max(0, -math.floor(math.log10(step))) if step > 0 else 0
    return f"{value:.{decimals}f}"


def render_chart(chart: Chart) -> str:
    """The chart as an ``<svg>`` element (text)."""
    legend_w = 190
    left, right, top, bottom = 62, legend_w + 16, 26, 42
    width, height = chart.width_px, chart.height_px
    plot_w, plot_h = width - left - right, height - top - bottom
    finite = [
        (np.asarray(s.x, float), np.asarray(s.y, float)) for s in chart.series if len(s.x) > 0
    ]
    xs = np.concatenate([x for x, _ in finite]) if finite else np.array([0.0, 1.0])
    ys = np.concatenate([y for _, y in finite]) if finite else np.array([0.0, 1.0])
    ys = ys[np.isfinite(ys)]
    x_low, x_high = float(np.nanmin(xs)), float(np.nanmax(xs))
    y_low, y_high = (float(ys.min()), float(ys.max())) if ys.size else (0.0, 1.0)
    pad = 0.05 * (y_high - y_low or 1.0)
    y_low, y_high = y_low - pad, y_high + pad
    x_ticks, y_ticks = nice_ticks(x_low, x_high), nice_ticks(y_low, y_high)

    def sx(value: float) -> float:
        return left + (value - x_low) / ((x_high - x_low) or 1.0) * plot_w

    def sy(value: float) -> float:
        return top + (1.0 - (value - y_low) / ((y_high - y_low) or 1.0)) * plot_h

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}"'
        f' viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="11">',
        f'<text x="{left}" y="16" font-size="13" font-weight="bold">{escape(chart.title)}</text>',
    ]
    legend: list[str] = []
    if chart.band is not None:
        a, b = (max(min(v, x_high), x_low) for v in chart.band)
        out.append(
            f'<rect x="{sx(a):.1f}" y="{top}" width="{max(sx(b) - sx(a), 0.5):.1f}"'
            f' height="{plot_h}" fill="#d9d9d9"/>'
        )
        legend.append(f'<rect width="18" height="10" y="-8" fill="#d9d9d9"/>|{chart.band_label}')
    out.append(
        f'<rect x="{left}" y="{top}" width="{plot_w}" height="{plot_h}" fill="none" stroke="#444"/>'
    )
    x_step = x_ticks[1] - x_ticks[0] if len(x_ticks) > 1 else 1.0
    y_step = y_ticks[1] - y_ticks[0] if len(y_ticks) > 1 else 1.0
    for tick in x_ticks:
        x = sx(tick)
        out.append(
            f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{top}" y2="{top + plot_h}" stroke="#eee"/>'
        )
        out.append(
            f'<text x="{x:.1f}" y="{top + plot_h + 14}" text-anchor="middle">'
            f"{_format_tick(tick, x_step)}</text>"
        )
    for tick in y_ticks:
        y = sy(tick)
        out.append(
            f'<line x1="{left}" x2="{left + plot_w}" y1="{y:.1f}" y2="{y:.1f}" stroke="#eee"/>'
        )
        out.append(
            f'<text x="{left - 5}" y="{y + 4:.1f}" text-anchor="end">'
            f"{_format_tick(tick, y_step)}</text>"
        )
    out.append(
        f'<text x="{left + plot_w / 2:.1f}" y="{height - 8}" text-anchor="middle">'
        f"{escape(chart.x_label)}</text>"
    )
    out.append(
        f'<text transform="translate(14 {top + plot_h / 2:.1f}) rotate(-90)"'
        f' text-anchor="middle">{escape(chart.y_label)}</text>'
    )
    for number, series in enumerate(chart.series):
        colour = PALETTE[number % len(PALETTE)]
        x, y = decimate(series.x, series.y)
        ok = np.isfinite(x) & np.isfinite(y)
        points = " ".join(f"{sx(a):.1f},{sy(b):.1f}" for a, b in zip(x[ok], y[ok], strict=True))
        dash = ' stroke-dasharray="5 3"' if series.dashed else ""
        out.append(
            f'<polyline fill="none" stroke="{colour}" stroke-width="1.3"{dash} points="{points}"/>'
        )
        legend.append(
            f'<line x1="0" x2="18" y1="-3" y2="-3" stroke="{colour}" stroke-width="2"{dash}/>'
            f"|{series.label}"
        )
    for row, item in enumerate(legend):
        mark, label = item.split("|", 1)
        y = top + 10 + 16 * row
        out.append(
            f'<g transform="translate({left + plot_w + 12} {y})">{mark}'
            f'<text x="24" y="0">{escape(label)}</text></g>'
        )
    out.append("</svg>")
    return "\n".join(out)
