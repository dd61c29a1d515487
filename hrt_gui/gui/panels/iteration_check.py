"""The check before the shot in the iteration panel: convergence plot and banner.

Before a specimen is spent on the next drive,
:func:`hrt_gui.learning.model_based.forecast.check_before_shot` tells from the identified
model where the update converges and what the next test will look like. This module shows it:

* :class:`ConvergencePlot` draws ``|1 − L·G|`` against frequency (log axis, Hz) for the
  identified model and the worst corner of its uncertainty box, the line at 1 above which
  the error grows from one iteration to the next, the frequency up to which the update is
  trusted (the untrusted band shaded) and the identified valve bandwidth ω₁/2π. On a
  narrow plot its title wraps or shortens and the lines' labels turn to the side that
  is in view (:mod:`hrt_gui.gui.plot_conventions`).
* :class:`ShotCheckBanner` says in one glance whether the check passed: a warning icon on
  an amber background with every warning when it did not, a green one when it did, and a
  note when the model changed after the check.

The check itself is made in the panel's worker by
:func:`hrt_gui.gui.panels.iteration_calls.shot_check`.
"""

from __future__ import annotations

import html
import math
from typing import TYPE_CHECKING

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QStyle, QWidget

from hrt_gui.gui.panels.banner import Banner
from hrt_gui.gui.plot_conventions import fit_title, keep_label_inside

if TYPE_CHECKING:  # the learning package is imported lazily (see backend's docstring)
    from hrt_gui.learning.model_based.forecast import ShotCheck

#: Upper end of the y axis: enough to see where the worst corner crosses 1, without a
#: diverging corner squashing the nominal curve.
Y_MAX_LIMIT = 3.0

#: (background, text, border) of the banner per state; fixed light colours with dark text
#: read the same on light and dark themes.
BANNER_STYLES = {
    "ok": ("#d1e7dd", "#0f5132", "#a3cfbb"),
    "warning": ("#fff3cd", "#664d03", "#e0a800"),
}
#: The plot's title, longest first: the first that fits the plot's width is shown
#: (:func:`~hrt_gui.gui.plot_conventions.fit_title`), the full text in its tooltip.
TITLE_FORMS = (
    "check before the shot: |1 − L·G| per frequency",
    "check before the shot:<br>|1 − L·G| per frequency",
    "|1 − L·G| per frequency",
    "|1 − L·G|<br>per frequency",
    "|1 − L·G|",
)
NOMINAL_COLOUR = "#1f77b4"
WORST_COLOUR = "#d62728"
TRUST_COLOUR = "#2ca02c"
VALVE_COLOUR = "#9467bd"
#: Heights of the marker lines' labels, share of the plot's height from the bottom: apart,
#: so that the two never cover each other at the same height.
TRUSTED_LABEL_HEIGHT = 0.25
VALVE_LABEL_HEIGHT = 0.6


class ConvergencePlot:
    """``|1 − L·G|`` per frequency on a plot item (log frequency axis).

    Attributes
    ----------
    nominal_curve, worst_curve
        ``|1 − L·G|`` for the identified model and the largest ``|1 − L·G_p|`` over the
        corners of its uncertainty (``xData`` in Hz, ``yData`` dimensionless).
    unity_line
        The horizontal line at 1: above it the error grows from run to run.
    trusted_line, untrusted_region
        The trusted-up-to frequency and the band above it (positions in log₁₀ Hz, the
        view coordinates of a log axis).
    valve_line
        The identified valve bandwidth ω₁/2π.
    """

    def __init__(self, plot: pg.PlotItem) -> None:
        self.plot = plot
        plot.setLogMode(x=True, y=False)
        self.fit_width(float("inf"))
        plot.setLabel("bottom", "frequency", units="Hz")
        plot.setLabel("left", "|1 − L·G|", units="–")
        # Plain Hz on the log axis (10¹ … 10³) and no "m–" prefix on a ratio below 1.
        for name in ("bottom", "left"):
            plot.getAxis(name).enableAutoSIPrefix(False)
        plot.showGrid(x=True, y=True, alpha=0.25)
        # Bottom right: the curves approach 1 at high frequency, leaving that corner free.
        plot.addLegend(offset=(-10, -10), labelTextSize="8pt")
        self.untrusted_region = pg.LinearRegionItem(
            brush=pg.mkBrush(214, 39, 40, 40), pen=pg.mkPen(None), movable=False
        )
        self.untrusted_region.setZValue(-20)
        self.untrusted_region.setToolTip(
            "Untrusted: within the model's uncertainty the update may make the error grow here"
        )
        plot.addItem(self.untrusted_region)
        self.unity_line = pg.InfiniteLine(
            pos=1.0,
            angle=0,
            pen=pg.mkPen("#888888", width=1, style=Qt.PenStyle.DashLine),
            label="1: no improvement",
            labelOpts={"position": 0.02, "color": "#888888", "anchors": [(0, 1), (0, 1)]},
        )
        plot.addItem(self.unity_line)
        self.trusted_line = pg.InfiniteLine(
            angle=90,
            pen=pg.mkPen(TRUST_COLOUR, width=2),
            label="",
            # Low in the plot: right of the valve's rise the curves are near 1, at the top.
            labelOpts={"position": TRUSTED_LABEL_HEIGHT, "color": TRUST_COLOUR},
        )
        plot.addItem(self.trusted_line)
        self.valve_line = pg.InfiniteLine(
            angle=90,
            pen=pg.mkPen(VALVE_COLOUR, width=1, style=Qt.PenStyle.DotLine),
            label="",
            # Mid-height: left of the valve's line the curves are near 0, at the bottom.
            labelOpts={
                "position": VALVE_LABEL_HEIGHT,
                "color": VALVE_COLOUR,
                "anchors": [(1, 0.5), (1, 0.5)],
            },
        )
        plot.addItem(self.valve_line)
        self.nominal_curve = plot.plot(pen=pg.mkPen(NOMINAL_COLOUR, width=2), name="model")
        self.worst_curve = plot.plot(
            pen=pg.mkPen(WORST_COLOUR, width=2, style=Qt.PenStyle.DashLine),
            name="worst model corner",
        )
        self.trusted_Hz: float | None = None
        self.valve_bandwidth_Hz: float | None = None
        # The labels turn to the side of their line that is in view, whatever the width.
        plot.vb.sigResized.connect(self.place_labels)
        plot.vb.sigXRangeChanged.connect(self.place_labels)
        self.set_check(None)

    def fit_width(self, room_px: float) -> str:
        """Title the plot in the longest of :data:`TITLE_FORMS` that fits ``room_px``."""
        return fit_title(self.plot, TITLE_FORMS, room_px)

    def place_labels(self, *_args: object) -> None:
        """Keep the trusted and valve labels inside the view (anchor flipped at an edge).

        The trusted label goes in the untrusted band, the valve's left of its line
        (clear of the curves' rise), each shortened when the plot is narrow, and both to
        their shortest form where they would still overlap each other.
        """
        forms = self._label_forms()
        for line, (texts, prefer) in forms.items():
            keep_label_inside(line, texts, prefer=prefer)
        if len(forms) == 2 and self._labels_overlap():
            for line, (texts, prefer) in forms.items():
                keep_label_inside(line, texts[-1:], prefer=prefer)

    def _label_forms(self) -> dict[pg.InfiniteLine, tuple[tuple[str, ...], str]]:
        forms: dict[pg.InfiniteLine, tuple[tuple[str, ...], str]] = {}
        if self.trusted_Hz is not None and self.trusted_line.isVisible():
            trusted = f"{self.trusted_Hz:.0f} Hz"
            texts = (f"trusted up to\n{trusted}", f"trusted\n{trusted}", trusted)
            forms[self.trusted_line] = (texts, "right")
        if self.valve_bandwidth_Hz is not None and self.valve_line.isVisible():
            valve = f"{self.valve_bandwidth_Hz:.0f} Hz"
            forms[self.valve_line] = ((f"valve ω₁/2π\n{valve}", f"ω₁/2π\n{valve}", valve), "left")
        return forms

    def _labels_overlap(self) -> bool:
        """Whether the trusted and the valve labels cover each other on the screen."""
        a = self.trusted_line.label.sceneBoundingRect()
        b = self.valve_line.label.sceneBoundingRect()
        return a.intersects(b)

    def set_check(self, check: ShotCheck | None) -> None:
        """Draw the curves of a check (or clear the plot)."""
        markers = (self.trusted_line, self.valve_line, self.untrusted_region)
        if check is None:
            self.nominal_curve.setData([], [])
            self.worst_curve.setData([], [])
            for item in markers:
                item.setVisible(False)
            self.trusted_Hz = self.valve_bandwidth_Hz = None
            return
        f = np.asarray(check.frequencies_Hz, dtype=np.float64)
        worst = np.asarray(check.convergence_worst, dtype=np.float64)
        self.nominal_curve.setData(f, np.asarray(check.convergence, dtype=np.float64))
        self.worst_curve.setData(f, worst)
        self.trusted_Hz = float(check.trusted_up_to_Hz)
        self.valve_bandwidth_Hz = float(check.valve_bandwidth_Hz)
        lo, hi = math.log10(f[0]), math.log10(f[-1])
        trusted = math.log10(self.trusted_Hz)
        # Visible first: a hidden line's label ignores text updates.
        self.trusted_line.setVisible(True)
        self.trusted_line.setValue(trusted)
        self.trusted_line.label.setFormat(f"trusted up to\n{self.trusted_Hz:.0f} Hz")
        self.trusted_line.label.valueChanged()  # setFormat alone does not redraw the text
        self.trusted_line.setToolTip(
            "Up to here |1 − L·G| < 1 for every corner of the model's uncertainty"
        )
        self.untrusted_region.setRegion((trusted, hi))
        self.untrusted_region.setVisible(trusted < hi)
        valve = math.log10(self.valve_bandwidth_Hz) if self.valve_bandwidth_Hz > 0 else lo
        self.valve_line.setVisible(lo <= valve <= hi)
        self.valve_line.setValue(valve)
        self.valve_line.label.setFormat(f"valve ω₁/2π\n{self.valve_bandwidth_Hz:.0f} Hz")
        self.valve_line.label.valueChanged()
        finite = worst[np.isfinite(worst)]
        top = float(finite.max()) if finite.size else 1.0
        self.plot.setXRange(lo, hi, padding=0.02)
        self.plot.setYRange(0.0, min(max(1.2, 1.05 * top), Y_MAX_LIMIT), padding=0)
        self.place_labels()


class ShotCheckBanner(Banner):
    """One line that says whether the next drive passed the check before the shot.

    Attributes
    ----------
    state
        "empty" (no check), "ok", "warning" (the check found problems) or "unknown"
        (only the text of a check saved in the project file is known).
    stale
        The model changed after the check was made.
    text_label
        The message (rich text).
    """

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(
            "shotCheckBanner",
            "The model's check of the newest drive before it is played:\n"
            "where the update converges (|1 − L·G| < 1), the forecast of the next run,\n"
            "and warnings where the drive relies on what the model cannot be trusted for.",
            parent,
        )
        self.state = "empty"
        self.stale = False
        self.set_check(None)

    def _style(self, state: str) -> None:
        icons = {
            "ok": QStyle.StandardPixmap.SP_DialogApplyButton,
            "warning": QStyle.StandardPixmap.SP_MessageBoxWarning,
        }
        icon = icons.get(state, QStyle.StandardPixmap.SP_MessageBoxInformation)
        self.show_style(BANNER_STYLES.get(state), icon)

    def set_check(
        self,
        check: ShotCheck | None,
        *,
        lines: list[str] | None = None,
        stale: bool = False,
        note: str = "",
    ) -> None:
        """Show a check, or the stored text of one (``lines``), or ``note`` when none."""
        self.stale = bool(stale) and (check is not None or bool(lines))
        if check is not None:
            self.state = "ok" if check.ok else "warning"
            facts = check.summary_lines()[: len(check.summary_lines()) - len(check.warnings)]
            warnings = list(check.warnings)
        elif lines:
            warnings = [line.removeprefix("WARNING: ") for line in lines if "WARNING" in line]
            facts = [line for line in lines if "WARNING" not in line]
            self.state = "warning" if warnings else "unknown"
        else:
            self.state = "empty"
            self._style("empty")
            self.text_label.setText(html.escape(note or "no check before the shot yet"))
            self.text_label.setToolTip("")
            return
        if self.state == "warning":
            count = f"{len(warnings)} warning" + ("s" if len(warnings) != 1 else "")
            head = f"<b>Check before the shot: {count}</b> — read before playing this drive"
        elif self.state == "ok":
            head = "<b>Check before the shot passed</b>: no warning"
        else:
            head = "<b>Check before the shot</b> (from the project file; press Check to redraw)"
        parts = [head]
        if warnings:
            parts.append("<br>".join(f"⚠ {html.escape(w)}" for w in warnings))
        # The facts (trusted band, energies, forecast) are listed under the panel's
        # buttons; here they are the tooltip, so the banner stays short.
        self.text_label.setToolTip("\n".join(facts))
        if self.stale:
            parts.append("<i>The model changed since this check: press Check to redo it.</i>")
        self._style(self.state)
        self.text_label.setText("<br>".join(parts))
