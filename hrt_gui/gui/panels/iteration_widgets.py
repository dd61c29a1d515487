"""The control groups of the iteration panel as small widgets with explicit interfaces.

Each widget shows what it is given and reports what the operator does by a signal; none
reads the session or another widget (the panel, :mod:`hrt_gui.gui.panels.iteration`,
wires them to its :class:`~hrt_gui.gui.iteration_state.IterationState` and
:class:`~hrt_gui.gui.panels.iteration_controller.IterationController`):

* :class:`SettingsBox` — target, method, *learn from*, drive, c₁ (eq. 19), p of L
  (eq. 28) and the profiling window; what the chosen method ignores is disabled, with a
  tooltip saying why (:mod:`~hrt_gui.gui.panels.iteration_method`);
* :class:`ActionButtons` — the steps of the loop, and the export blocked while the record
  learnt from does not belong to its drive;
* :class:`StatusLines` — the safety report and the check's facts of the newest drive,
  one line until the operator opens it (the run table keeps the room);
* :class:`RunTable` — the velocity errors of eq. 35 per run, as in Table 1.

Model-to-widget updates run under a signal blocker, so showing a value never echoes an
edit back.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from PySide6.QtCore import QSignalBlocker, QSize, Qt, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFormLayout,
    QGridLayout,
    QGroupBox,
    QLabel,
    QPushButton,
    QScrollArea,
    QSplitter,
    QTableWidget,
    QTableWidgetItem,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from hrt_gui.gui import units
from hrt_gui.gui.panels.iteration_method import ignored_settings
from hrt_gui.gui.state import IterationRun
from hrt_gui.gui.units import UnitSpinBox
from hrt_gui.io.runs import run_forecast
from hrt_gui.learning.base_run import POLICIES as BASE_POLICIES
from hrt_gui.learning.settings import METHOD_NAMES, METRIC_VELOCITY_CUTOFF_HZ
from hrt_gui.signals.metrics import metric_label

#: (key, label, quantity of :mod:`hrt_gui.gui.units`, SI min, SI max, decimals, tooltip)
SPINS: list[tuple[str, str, str, float, float, int | None, str]] = [
    ("target_velocity_m_s", "target velocity", "velocity", -20.0, 20.0, 3, "constant target"),
    (
        "breaking_force_N",
        "specimen (virtual)",
        "force",
        0.0,
        500e3,
        1,
        "breaking force of the virtual machine's specimen",
    ),
    ("duration_s", "drive length", "time", 5e-3, 2.0, 1, "length of the initial drive"),
    ("rate_Hz", "drive rate", "sample_rate", 1e3, 200e3, 2, "drive sample rate"),
    (
        "c1",
        "c₁",
        "dimensionless",
        0.0,
        2.0,
        3,
        "load influence factor of the linear method (eq. 19)",
    ),
    (
        "p",
        "p of L",
        "dimensionless",
        0.0,
        0.99,
        3,
        "pole of the phase-compensated low-pass L (eq. 28)",
    ),
    (
        "window_before_s",
        "window before test",
        "time",
        0.0,
        0.2,
        2,
        "profiling window start before the loading",
    ),
    (
        "window_after_s",
        "window after test",
        "time",
        0.0,
        0.2,
        2,
        "profiling window end after the loading",
    ),
]

EXPORT_TOOLTIP = "Safety-check and write the newest drive (CSV, RPC III .drv/.rsp)"


class SettingsBox(QGroupBox):
    """Target, method and settings of the iteration.

    Signals
    -------
    edited(str, object)
        The operator changed a setting: its key and new value (SI).

    Attributes
    ----------
    method_combo, base_combo
        The learning method and the run it learns from (``learn_from``).
    spins, spin_labels
        One :class:`~hrt_gui.gui.units.UnitSpinBox` and its label per key of :data:`SPINS`.
    model_c1
        *use the model's c₁(U)*.
    c1_used
        The c₁ the chosen method uses for the next drive, and where it comes from.
    """

    edited = Signal(str, object)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__("Target, method and settings", parent)
        form = QFormLayout(self)
        # Tight rows: the run table below gets the height (four runs at 1366 × 768).
        form.setVerticalSpacing(2)
        form.setContentsMargins(6, 4, 6, 4)
        self.method_combo = QComboBox()
        self.method_combo.addItems(METHOD_NAMES)
        self.method_combo.setToolTip("linear: eq. 26–28 (Figure 4); nonlinear: eq. 32–34 inverse")
        self.method_combo.currentTextChanged.connect(lambda text: self.edited.emit("method", text))
        form.addRow("method", self.method_combo)
        self.base_combo = QComboBox()
        self.base_combo.addItems(BASE_POLICIES)
        self.base_combo.setToolTip(
            "latest: learn from the newest run (the paper's iteration);\n"
            "best: learn from the measured run with the smallest e_max over the test so far\n"
            "(after a worse shot this replays the drive learnt from the best run);\n"
            "trust: learn from the best run, each worse shot learnt from it halving the\n"
            "next change (a smaller step instead of the same drive again)"
        )
        self.base_combo.currentTextChanged.connect(
            lambda text: self.edited.emit("learn_from", text)
        )
        form.addRow("learn from", self.base_combo)
        self.spins: dict[str, UnitSpinBox] = {}
        self.spin_labels: dict[str, QLabel] = {}
        for key, label, quantity, low, high, decimals, tip in SPINS:
            spin = UnitSpinBox(quantity, (low, high), decimals=decimals, tooltip=tip)
            spin.si_value_changed.connect(lambda v, k=key: self.edited.emit(k, v))
            self.spins[key] = spin
            self.spin_labels[key] = QLabel(label)
            form.addRow(self.spin_labels[key], spin)
        self.model_c1 = QCheckBox("use the model's c₁(U)")
        self.model_c1.toggled.connect(lambda on: self.edited.emit("use_model_c1", bool(on)))
        form.addRow(self.model_c1)
        self.c1_used = QLabel("")
        self.c1_used.setWordWrap(True)
        form.addRow("c₁ in use", self.c1_used)

    def show_values(self, values: dict[str, Any], c1_in_use: tuple[float | None, str]) -> None:
        """Show the settings (without echoing them as edits) and :meth:`show_method`."""
        with QSignalBlocker(self.method_combo):
            self.method_combo.setCurrentText(values["method"])
        with QSignalBlocker(self.base_combo):
            self.base_combo.setCurrentText(values["learn_from"])
        with QSignalBlocker(self.model_c1):
            self.model_c1.setChecked(bool(values["use_model_c1"]))
        for key, *_ in SPINS:
            self.spins[key].show_si_value(float(values[key]))
        self.show_method(values, c1_in_use)

    def show_method(self, values: dict[str, Any], c1_in_use: tuple[float | None, str]) -> None:
        """Disable what the chosen method ignores (tooltip: why); show the c₁ it uses.

        ``c1_in_use`` is ``(c₁ or None, where it comes from)``
        (:func:`~hrt_gui.gui.panels.iteration_method.c1_in_use`).
        """
        method = str(values["method"])
        ignored = ignored_settings(method)
        widgets = {"c1": self.spins["c1"], "p": self.spins["p"], "use_model_c1": self.model_c1}
        tips = {key: spin.base_tooltip for key, spin in self.spins.items()}
        for key, widget in widgets.items():
            reason = ignored.get(key)
            enabled = reason is None and not (key == "c1" and values["use_model_c1"])
            widget.setEnabled(enabled)
            if key in self.spin_labels:
                self.spin_labels[key].setEnabled(enabled)
            lines = [tips.get(key, "Use the c₁ fitted for the target velocity instead")]
            if key in self.spins:
                lines.append(units.tooltip_note("dimensionless"))
            if reason is not None:
                lines.append(f"Not used by {method}: {reason}")
            elif key == "c1" and values["use_model_c1"]:
                lines.append("Not used: the model's c₁(U) is ticked below")
            widget.setToolTip("\n".join(lines))
        c1, source = c1_in_use
        self.c1_used.setText(f"{c1:.3f} ({source})" if c1 is not None else source)
        self.c1_used.setToolTip(
            "The c₁ of eq. 19 the chosen method uses for the next drive"
            + (
                "\n(the starting value: the update refines it against the measured run)"
                if method == "model-based"
                else ""
            )
        )


class ActionButtons(QWidget):
    """The steps of the operator's loop.

    Signals
    -------
    triggered(str)
        A button was pressed: one of :attr:`ACTIONS`.

    Attributes
    ----------
    buttons
        The button of each action.
    export_button
        *Export drive…* (blocked by :meth:`set_export_blocked`).
    """

    #: (action, button text, tooltip), in grid order (two columns; the last spans both).
    ACTIONS = (
        (
            "initial",
            "Initial drive",
            "Constant drive from the calibration table (starts a new history)",
        ),
        ("run", "Run on virtual machine", "Play the newest drive on the virtual machine (Ctrl+R)"),
        (
            "import",
            "Import measured record…",
            "Attach the record measured on the real machine with the newest drive",
        ),
        (
            "next",
            "Compute next drive",
            "Learn from the run chosen under 'learn from'; shows the predicted response (Ctrl+F)",
        ),
        ("export", "Export drive…", EXPORT_TOOLTIP),
        (
            "check",
            "Check before the shot",
            "Redo the model's check of the newest drive: |1 − L·G| per frequency,\n"
            "the forecast of the next run and warnings (after a model edit)",
        ),
        (
            "warm",
            "Warm start for a new specimen…",
            "The next drive for a specimen of another expected breaking force [kN],\n"
            "from the last converged drive (safety-checked)",
        ),
    )

    triggered = Signal(str)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        grid = QGridLayout(self)
        grid.setContentsMargins(0, 0, 0, 0)
        grid.setVerticalSpacing(2)
        self.buttons: dict[str, QPushButton] = {}
        last = len(self.ACTIONS) - 1
        for i, (action, text, tip) in enumerate(self.ACTIONS):
            button = QPushButton(text)
            button.setToolTip(tip)
            button.clicked.connect(lambda _checked=False, a=action: self.triggered.emit(a))
            grid.addWidget(button, i // 2, i % 2, 1, 2 if i == last else 1)
            self.buttons[action] = button
        self.export_button = self.buttons["export"]

    def set_export_blocked(self, blocked: bool) -> None:
        """Disable the export while the record learnt from does not belong to its drive."""
        self.export_button.setEnabled(not blocked)
        self.export_button.setToolTip(
            "Blocked: the record learnt from was not made with its drive"
            if blocked
            else EXPORT_TOOLTIP
        )


class SettingsTableSplitter(QSplitter):
    """Settings above, the run table below: the settings get their height first.

    On every resize the upper part gets the height it asks for as long as the table
    keeps its minimum (four runs); the table takes the rest. The handle moves the
    split until the next resize.
    """

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(Qt.Orientation.Vertical, parent)
        self.setChildrenCollapsible(False)

    def resizeEvent(self, event: Any) -> None:
        super().resizeEvent(event)
        self.balance()

    def balance(self) -> None:
        """Give the upper part its size hint, the table at least its minimum."""
        if self.count() != 2:
            return
        total = sum(self.sizes())
        upper, table = self.widget(0), self.widget(1)
        top = min(upper.sizeHint().height(), total - table.minimumSizeHint().height())
        top = max(top, upper.minimumSizeHint().height())
        self.setSizes([top, max(total - top, 0)])


class SettingsScroll(QScrollArea):
    """The settings box, scrolled vertically when the panel is lower than the box.

    As wide as the box (no horizontal scrolling) and as tall as it when there is room;
    at least three rows tall.
    """

    def __init__(self, box: QWidget, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWidget(box)
        self.setWidgetResizable(True)
        self.setFrameShape(QScrollArea.Shape.NoFrame)
        self.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)

    def sizeHint(self) -> QSize:
        hint = self.widget().sizeHint()
        return QSize(hint.width() + self.verticalScrollBar().sizeHint().width(), hint.height())

    def minimumSizeHint(self) -> QSize:
        box = self.widget().minimumSizeHint()
        rows = 3 * (self.fontMetrics().height() + 12)
        return QSize(box.width() + self.verticalScrollBar().sizeHint().width(), rows)


class StatusLines(QWidget):
    """The newest drive's safety report and check facts, folded to one line.

    Folded, the button shows the first line (the safety verdict) and the whole text is
    its tooltip; opened, the label below lists every line.

    Attributes
    ----------
    toggle
        The fold button (checked: open).
    label
        The whole text (shown when open).
    """

    def __init__(self, tooltip: str, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(0)
        self.toggle = QToolButton()
        self.toggle.setCheckable(True)
        self.toggle.setAutoRaise(True)
        self.toggle.setToolButtonStyle(Qt.ToolButtonStyle.ToolButtonTextBesideIcon)
        self.toggle.toggled.connect(self._show_open)
        layout.addWidget(self.toggle)
        self.label = QLabel("")
        self.label.setWordWrap(True)
        self.label.setToolTip(tooltip)
        self.label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        layout.addWidget(self.label)
        self._show_open(False)

    def set_text(self, text: str) -> None:
        """Show ``text`` (lines); hidden when empty."""
        self.label.setText(text)
        self.setVisible(bool(text))
        self._show_open(self.toggle.isChecked())

    def _show_open(self, shown: bool) -> None:
        text = self.label.text()
        first = text.split("\n", 1)[0]
        more = "\n" in text
        self.toggle.setArrowType(Qt.ArrowType.DownArrow if shown else Qt.ArrowType.RightArrow)
        self.toggle.setText("newest drive and its check" if shown else first)
        self.toggle.setToolTip(
            "Hide the details" if shown else (text + "\n\nClick: show every line" if more else text)
        )
        self.toggle.setEnabled(more or shown)
        self.label.setVisible(shown)


class RunTable(QTableWidget):
    """Velocity errors of every run: over the test (the headline), and eq. 35 as written.

    The test runs from the hit (force above the threshold) to the break; eq. 35 as
    written also counts the load cell's ringing above the threshold after the break.
    Both come from :func:`hrt_gui.signals.metrics.record_errors`, as ``hrt metrics``
    prints them. Read-only.
    """

    #: Over lines, so each column stays as narrow as its figures. The velocity filter of
    #: every figure is the reported one (``hrt metrics``), named in the tooltip.
    HEADERS = (
        "run",
        "method",
        "e_max\ntest\n(m/s)",
        "(%)",
        "fore-\ncast\n(m/s)",
        "e_mean\ntest\n(m/s)",
        "(%)",
        "e_max\neq. 35\n(m/s)",
        "e_mean\neq. 35\n(m/s)",
    )

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(0, len(self.HEADERS), parent)
        # Headers over lines: every column fits beside the plots at 1366 × 768.
        self.setHorizontalHeaderLabels(list(self.HEADERS))
        for col in (3, 6):
            self.horizontalHeaderItem(col).setToolTip("percent of the first measured run")
        label = metric_label(METRIC_VELOCITY_CUTOFF_HZ)
        for col in (2, 5):
            self.horizontalHeaderItem(col).setToolTip(
                f"over the test itself, from the hit (force above 1 kN) to the break {label}"
            )
        self.horizontalHeaderItem(self.FORECAST_COLUMN).setToolTip(
            "e_max over the test as the update that made this drive forecast it (model-based"
            " drives); beside the measured e_max it shows how far the model can be trusted,"
            " and the next update's caution above the valve bandwidth follows from it"
        )
        for col in (7, 8):
            self.horizontalHeaderItem(col).setToolTip(
                f"eq. 35 as written {label}: every sample above 1 kN, the load cell's\n"
                "ringing after the break included"
            )
        self.setToolTip(
            "Velocity errors over the test (hit to break) and by eq. 35 as written,"
            f" velocity {label}"
        )
        self.verticalHeader().setVisible(False)
        # Rows one text line high: more runs in view on a small screen.
        self.verticalHeader().setDefaultSectionSize(self.fontMetrics().height() + 8)

    #: Column of the forecast e_max over the test, beside the measured one.
    FORECAST_COLUMN = 4

    #: Runs the table shows at least (its minimum height) and when there is room.
    MIN_ROWS, HINT_ROWS = 4, 6

    def _height_for(self, rows: int) -> int:
        header = self.horizontalHeader().sizeHint().height()
        scroll = self.horizontalScrollBar().sizeHint().height()
        return (
            header
            + rows * self.verticalHeader().defaultSectionSize()
            + 2 * self.frameWidth()
            + scroll
        )

    def minimumSizeHint(self) -> QSize:
        return QSize(super().minimumSizeHint().width(), self._height_for(self.MIN_ROWS))

    def sizeHint(self) -> QSize:
        return QSize(super().sizeHint().width(), self._height_for(self.HINT_ROWS))

    def show_runs(self, runs: list[IterationRun]) -> None:
        """One row per run; percentages of the first measured run."""
        base = next(
            (r for r in runs if r.record is not None and np.isfinite(r.e_max_to_fracture_m_s)),
            None,
        )
        self.setRowCount(len(runs))
        for row, run in enumerate(runs):
            cells = [str(run.index), run.method]
            for value, ref in (
                (run.e_max_to_fracture_m_s, base and base.e_max_to_fracture_m_s),
                (run.e_mean_to_fracture_m_s, base and base.e_mean_to_fracture_m_s),
            ):
                ok = np.isfinite(value)
                cells.append(f"{value:.3f}" if ok else "—")
                cells.append(f"{100 * value / ref:.1f}" if ok and ref else "—")
            forecast = run_forecast(run)
            cells.insert(self.FORECAST_COLUMN, "—" if forecast is None else f"{forecast:.3f}")
            for value in (run.e_max_m_s, run.e_mean_m_s):
                cells.append(f"{value:.3f}" if np.isfinite(value) else "—")
            for col, text in enumerate(cells):
                item = QTableWidgetItem(text)
                item.setFlags(item.flags() & ~Qt.ItemFlag.ItemIsEditable)
                self.setItem(row, col, item)
        self.resizeColumnsToContents()
        # Every column in view (the splitter cannot make the left side narrower).
        width = self.horizontalHeader().length() + 2 * self.frameWidth()
        width += self.verticalScrollBar().sizeHint().width()
        self.setMinimumWidth(width)
