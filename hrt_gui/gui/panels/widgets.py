"""Small bound widgets shared by the panels."""

from __future__ import annotations

import math
from typing import Any

from PySide6.QtCore import QSignalBlocker, Qt
from PySide6.QtGui import QUndoStack
from PySide6.QtWidgets import (
    QFormLayout,
    QGroupBox,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QWidget,
)

from hrt_gui.errors import InputError
from hrt_gui.gui.commands import set_model_parameter
from hrt_gui.gui.state import MODEL_PARAMETER_LABELS, Session
from hrt_gui.gui.units import (
    MODEL_QUANTITIES,
    SYMBOLS,
    UnitSpinBox,
    format_value,
    tooltip_note,
    unit,
)

#: Spin-box range (SI) and decimals per model parameter (wide: the operator decides);
#: ``None`` takes the decimals of the display unit (:mod:`hrt_gui.gui.units`).
SPIN_RANGES: dict[str, tuple[float, float, int | None]] = {
    "omega1": (1.0, 1e5, None),
    "zeta1": (0.01, 10.0, 4),
    "delay": (0.0, 0.05, None),
    "omega2": (1.0, 1e5, None),
    "zeta20": (0.0, 10.0, 5),
    "zeta21": (0.0, 10.0, 6),
    "c1": (0.0, 2.0, 3),
}


def model_parameter_spin(key: str, tooltip: str = "") -> UnitSpinBox:
    """A spin box for one model parameter in its display unit (ω in Hz, δ in ms)."""
    low, high, decimals = SPIN_RANGES[key]
    return UnitSpinBox(
        MODEL_QUANTITIES[key],
        (low, high),
        decimals=decimals,
        tooltip=tooltip or MODEL_PARAMETER_LABELS[key],
    )


class ModelParameterSpin(UnitSpinBox):
    """A spin box bound to one scalar model parameter; edits are undoable commands.

    Shows the display unit (ω₂ in Hz, δ in ms); the model gets SI.
    """

    def __init__(
        self, session: Session, undo_stack: QUndoStack, key: str, parent: QWidget | None = None
    ):
        low, high, decimals = SPIN_RANGES[key]
        super().__init__(
            MODEL_QUANTITIES[key],
            (low, high),
            decimals=decimals,
            tooltip=f"{MODEL_PARAMETER_LABELS[key]}; the overlay follows at once",
            parent=parent,
        )
        self.session, self.undo_stack, self.key = session, undo_stack, key
        self.si_value_changed.connect(self._on_value)
        session.model_changed.connect(lambda _m: self.sync())
        session.replaced.connect(self.sync)
        self.sync()

    def sync(self) -> None:
        """Show the model's value without echoing a command."""
        model = self.session.model
        self.setEnabled(model is not None)
        if model is not None:
            self.show_si_value(float(getattr(model, self.key)))

    def _on_value(self, value: float) -> None:
        if self.session.model is None:
            return
        try:
            set_model_parameter(self.undo_stack, self.session, self.key, value)
        except InputError:
            self.sync()


class ResultBox(QGroupBox):
    """Fitted parameters with ± uncertainty and the fit figure, in display units."""

    def __init__(self, title: str, keys: list[str], parent: QWidget | None = None) -> None:
        super().__init__(title, parent)
        self.form = QFormLayout(self)
        self.labels: dict[str, QLabel] = {}
        for key in [*keys, "fit"]:
            label = QLabel("—")
            label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
            label.setToolTip(
                MODEL_PARAMETER_LABELS.get(
                    key,
                    "normalised RMS fit of the fitted records together, over their fit"
                    " windows [%] (the plot's figure is per record, over what it shows)",
                )
            )
            self.labels[key] = label
            self.form.addRow("fit (fit windows)" if key == "fit" else SYMBOLS.get(key, key), label)

    def show_result(self, result: Any) -> None:
        """Fill in a result's parameters, uncertainties and fit figure."""
        if result is None:
            for label in self.labels.values():
                label.setText("—")
            return
        params = getattr(result, "parameters", {}) or {}
        unc = getattr(result, "uncertainties", {}) or {}
        for key, label in self.labels.items():
            if key == "fit":
                fit = getattr(result, "fit_percent", float("nan"))
                label.setText(f"{fit:.1f} %" if math.isfinite(fit) else "—")
                continue
            if key not in params:
                label.setText("—")
                continue
            label.setText(parameter_text(key, params[key], unc.get(key)))
            quantity = MODEL_QUANTITIES.get(key, "dimensionless")
            label.setToolTip(
                f"{MODEL_PARAMETER_LABELS.get(key, key)}; {tooltip_note(quantity, params[key])}"
            )


def parameter_text(key: str, value: float, sigma: float | None = None) -> str:
    """A model parameter with its ± 1σ as the screen writes it (``158.3 Hz ± 0.2``)."""
    quantity = MODEL_QUANTITIES.get(key, "dimensionless")
    shown = unit(quantity)
    text = format_value(quantity, value)
    if shown.label == "" and math.isfinite(value):
        text = f"{value:.4g}"
    if sigma is not None:
        if math.isfinite(sigma):
            text += f" ± {abs(shown.to_display(sigma)):.2g}"
        else:
            text += " ± undetermined"
    return text


class RecordList(QListWidget):
    """The records of one role, checkable; the current row selects what is drawn."""

    def __init__(self, checkable: bool = False, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.checkable = checkable
        self.setToolTip("Records of this step (drop record files on the window to add more)")

    def set_names(self, names: list[str]) -> None:
        """Replace the entries, keeping the current and checked ones where possible."""
        current = self.current_name()
        unchecked = {n for n in self.all_names() if not self.is_checked(n)}
        with QSignalBlocker(self):
            self.clear()
            for name in names:
                item = QListWidgetItem(name)
                if self.checkable:
                    item.setFlags(item.flags() | Qt.ItemFlag.ItemIsUserCheckable)
                    state = Qt.CheckState.Unchecked if name in unchecked else Qt.CheckState.Checked
                    item.setCheckState(state)
                self.addItem(item)
            if names:
                self.setCurrentRow(names.index(current) if current in names else 0)

    def all_names(self) -> list[str]:
        return [self.item(i).text() for i in range(self.count())]

    def is_checked(self, name: str) -> bool:
        for i in range(self.count()):
            item = self.item(i)
            if item.text() == name:
                return not self.checkable or item.checkState() == Qt.CheckState.Checked
        return False

    def checked_names(self) -> list[str]:
        return [n for n in self.all_names() if self.is_checked(n)]

    def current_name(self) -> str | None:
        item = self.currentItem()
        return None if item is None else item.text()
