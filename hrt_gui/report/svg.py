"""Line charts as standalone SVG text, for reports that open in any browser.

The chart is laid out by :func:`hrt_gui.report.chart.layout_chart` (axes, ticks,
legend, decimation); this module only writes that layout as an ``<svg>`` element. The
PDF report draws the same layout (:mod:`hrt_gui.report.pdf`).
"""

from __future__ import annotations

from html import escape

from hrt_gui.report.chart import (
    BAND_COLOUR,
    DASH,
    FONT_SIZE,
    FRAME_COLOUR,
    GRID_COLOUR,
    MAX_POINTS,
    PALETTE,
    Chart,
    Label,
    Series,
    decimate,
    layout_chart,
    nice_ticks,
)

__all__ = ["MAX_POINTS", "PALETTE", "Chart", "Series", "decimate", "nice_ticks", "render_chart"]


def _text(label: Label) -> str:
    anchor = "" if label.anchor == "start" else f' text-anchor="{label.anchor}"'
    style = ' font-weight="bold"' if label.bold else ""
    size = "" if label.size == FONT_SIZE else f' font-size="{label.size:g}"'
    if label.rotated:
        place = f'transform="translate({label.x:.1f} {label.y:.1f}) rotate(-90)"'
    else:
        place = f'x="{label.x:.1f}" y="{label.y:.1f}"'
    return f"<text {place}{anchor}{size}{style}>{escape(label.text)}</text>"


def render_chart(chart: Chart) -> str:
    """The chart as an ``<svg>`` element (text)."""
    layout = layout_chart(chart)
    plot = layout.plot
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{layout.width:g}"'
        f' height="{layout.height:g}" viewBox="0 0 {layout.width:g} {layout.height:g}"'
        ' font-family="sans-serif" font-size="11">',
        _text(layout.title),
    ]
    if layout.band is not None:
        band = layout.band
        out.append(
            f'<rect x="{band.x:.1f}" y="{band.y:g}" width="{band.width:.1f}"'
            f' height="{band.height:g}" fill="{BAND_COLOUR}"/>'
        )
    out.append(
        f'<rect x="{plot.x:g}" y="{plot.y:g}" width="{plot.width:g}" height="{plot.height:g}"'
        f' fill="none" stroke="{FRAME_COLOUR}"/>'
    )
    for x in layout.grid_x:
        out.append(
            f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{plot.y:g}" y2="{plot.y + plot.height:g}"'
            f' stroke="{GRID_COLOUR}"/>'
        )
    for y in layout.grid_y:
        out.append(
            f'<line x1="{plot.x:g}" x2="{plot.x + plot.width:g}" y1="{y:.1f}" y2="{y:.1f}"'
            f' stroke="{GRID_COLOUR}"/>'
        )
    out.extend(_text(label) for label in layout.labels)
    dash_pattern = f' stroke-dasharray="{DASH[0]:g} {DASH[1]:g}"'
    for curve in layout.curves:
        points = " ".join(f"{a:.1f},{b:.1f}" for a, b in curve.points)
        dash = dash_pattern if curve.dashed else ""
        out.append(
            f'<polyline fill="none" stroke="{curve.colour}" stroke-width="1.3"{dash}'
            f' points="{points}"/>'
        )
    for entry in layout.legend:
        if entry.kind == "band":
            mark = f'<rect width="18" height="10" y="-8" fill="{entry.colour}"/>'
        else:
            dash = dash_pattern if entry.dashed else ""
            mark = (
                f'<line x1="0" x2="18" y1="-3" y2="-3" stroke="{entry.colour}"'
                f' stroke-width="2"{dash}/>'
            )
        out.append(
            f'<g transform="translate({entry.x:g} {entry.y:g})">{mark}'
            f'<text x="24" y="0">{escape(entry.label)}</text></g>'
        )
    out.append("</svg>")
    return "\n".join(out)
