"""Panel 1: machine description, eq. 15 estimates and the editable model parameters.

Step 1 of Section 4.3 ("estimate model parameters from known physical values of the
machine"). Every identified parameter is a spin box with its unit; an edit is an undoable
command and every overlay on screen follows it at once. Uncertainties of the last fits
are shown beside the values.
"""

from __future__ import annotations

import math
from dataclasses import replace

from PySide6.QtCore import QSignalBlocker, Qt
from PySide6.QtWidgets import (
    QAbstractSpinBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QWidget,
)

from hrt_gui.errors import InputError
from hrt_gui.gui import backend
from hrt_gui.gui.commands import SetValueCommand, set_model, set_model_parameter
from hrt_gui.gui.crash import show_error
from hrt_gui.gui.panels.base import Panel
from hrt_gui.gui.panels.widgets import SPIN_RANGES
from hrt_gui.gui.state import MODEL_PARAMETER_LABELS
from hrt_gui.model.parameters import PARAMETER_DESCRIPTIONS, PARAMETER_UNITS
from hrt_gui.model.plant_model import MODEL_PARAMETER_UNITS

_ESTIMATE_LABELS = {
    "omega2": "ω₂ = √(2kA²/M)",
    "zeta20": "ζ₂₀ (leakage)",
    "zeta21": "ζ₂₁ (velocity)",
    "calibration_gain_m_s_per_V": "velocity gain (eq. 13)",
    "omega1": "ω₁ (data sheet)",
    "delay": "δ (data sheet)",
}
_ESTIMATE_UNITS = {"calibration_gain_m_s_per_V": "(m/s)/V", **MODEL_PARAMETER_UNITS}


class ParametersPanel(Panel):
    """Machine and model parameters with units, eq. 15 estimates, undoable edits."""

    name = "parameters"
    title = "Parameters"
    role = "specimen"

    def __init__(self, session, undo_stack, parent: QWidget | None = None) -> None:
        super().__init__(session, undo_stack, parent)
        layout = self.outer_layout()

        model_box = QGroupBox("Model parameters (Figure 3)")
        form = QFormLayout(model_box)
        self.spins: dict[str, QDoubleSpinBox] = {}
        self.uncertainty_labels: dict[str, QLabel] = {}
        for key, unit in MODEL_PARAMETER_UNITS.items():
            low, high, decimals = SPIN_RANGES[key]
            spin = QDoubleSpinBox()
            spin.setRange(low, high)
            spin.setDecimals(decimals)
            spin.setStepType(QAbstractSpinBox.StepType.AdaptiveDecimalStepType)
            spin.setKeyboardTracking(False)  # one command per finished entry, not per digit
            spin.setSuffix("" if unit == "1" else f" {unit}")
            spin.setToolTip(f"{MODEL_PARAMETER_LABELS[key]}, unit {unit}")
            spin.valueChanged.connect(lambda value, k=key: self._on_spin(k, value))
            self.spins[key] = spin
            unc = QLabel("")
            unc.setToolTip("one-sigma uncertainty of the last fit of this parameter")
            self.uncertainty_labels[key] = unc
            row = QHBoxLayout()
            row.addWidget(spin, 1)
            row.addWidget(unc)
            form.addRow(MODEL_PARAMETER_LABELS[key].split(" (")[0], row)
        layout.addWidget(model_box)

        est_box = QGroupBox("Physical estimates (eq. 15, data sheet)")
        est_layout = QFormLayout(est_box)
        self.estimate_labels: dict[str, QLabel] = {}
        for key in ("omega2", "zeta20", "zeta21", "calibration_gain_m_s_per_V", "omega1", "delay"):
            label = QLabel("")
            label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
            label.setToolTip(f"unit {_ESTIMATE_UNITS.get(key, '')}")
            self.estimate_labels[key] = label
            est_layout.addRow(_ESTIMATE_LABELS[key], label)
        self.use_estimates = QPushButton("Reset model to estimates")
        self.use_estimates.setToolTip("Replace the model by the physical estimates (undoable)")
        self.use_estimates.clicked.connect(self.reset_to_estimates)
        est_layout.addRow(self.use_estimates)
        layout.addWidget(est_box)

        machine_box = QGroupBox("Machine description (SI units)")
        machine_layout = QHBoxLayout(machine_box)
        self.machine_table = QTableWidget(len(PARAMETER_UNITS), 2)
        self.machine_table.setHorizontalHeaderLabels(["value", "unit"])
        self.machine_table.setVerticalHeaderLabels(list(PARAMETER_UNITS))
        self.machine_table.horizontalHeader().setStretchLastSection(True)
        self.machine_table.itemChanged.connect(self._on_machine_item)
        machine_layout.addWidget(self.machine_table)
        layout.addWidget(machine_box, 1)
        self.finish_layout(layout)
        session.machine_changed.connect(lambda _m: self.rebuild())
        session.fits_changed.connect(lambda _s: self._show_uncertainties())
        self.rebuild()

    # -- session -> widgets --------------------------------------------------------------
    def rebuild(self) -> None:
        machine = self.session.machine
        with QSignalBlocker(self.machine_table):
            for row, key in enumerate(PARAMETER_UNITS):
                item = QTableWidgetItem(f"{getattr(machine, key):.6g}")
                item.setToolTip(f"{PARAMETER_DESCRIPTIONS[key]} [{PARAMETER_UNITS[key]}]")
                self.machine_table.setItem(row, 0, item)
                unit = QTableWidgetItem(PARAMETER_UNITS[key])
                unit.setFlags(unit.flags() & ~Qt.ItemFlag.ItemIsEditable)
                self.machine_table.setItem(row, 1, unit)
        try:
            estimates = backend.physical_estimates(machine)
        except Exception as exc:  # an impossible machine still shows its table
            estimates = {}
            self.status.setText(f"no estimates: {exc}")
        for key, label in self.estimate_labels.items():
            value = estimates.get(key)
            unit = _ESTIMATE_UNITS.get(key, "")
            unit = "" if unit == "1" else f" {unit}"
            label.setText("—" if value is None else f"{value:.6g}{unit}")
        self.update_overlay()

    def update_overlay(self) -> None:
        """Show the model's values in the spin boxes (no signals back to the session)."""
        model = self.session.model
        for key, spin in self.spins.items():
            spin.setEnabled(model is not None)
            if model is not None:
                with QSignalBlocker(spin):
                    spin.setValue(float(getattr(model, key)))
        self._show_uncertainties()

    def _show_uncertainties(self) -> None:
        found: dict[str, float] = {}
        for step in ("calibration", "shut_valve", "square_wave", "c1"):
            result = backend.known_fit(self.session, step)
            for key, value in (getattr(result, "uncertainties", None) or {}).items():
                found[key] = value
        for key, label in self.uncertainty_labels.items():
            value = found.get(key)
            if value is None:
                label.setText("")
            elif math.isfinite(value):
                label.setText(f"± {value:.3g}")
            else:
                label.setText("± undetermined")

    # -- widgets -> session (undoable) ---------------------------------------------------
    def _on_spin(self, key: str, value: float) -> None:
        if self.session.model is None:
            return
        try:
            set_model_parameter(self.undo_stack, self.session, key, value)
        except InputError as exc:
            show_error(self, "Invalid parameter", exc)
            self.update_overlay()

    def _on_machine_item(self, item: QTableWidgetItem) -> None:
        if item.column() != 0:
            return
        key = list(PARAMETER_UNITS)[item.row()]
        old = self.session.machine
        try:
            new = replace(old, **{key: float(item.text())})
        except (ValueError, InputError) as exc:
            show_error(self, "Invalid machine value", InputError(str(exc), location=f"key '{key}'"))
            self.rebuild()
            return
        self.undo_stack.push(
            SetValueCommand(f"set machine {key}", self.session.set_machine, old, new)
        )

    def reset_to_estimates(self) -> None:
        """Replace the model by the physical estimates, undoably."""
        try:
            model = backend.initial_model(self.session.machine)
        except Exception as exc:
            show_error(self, "No estimates", exc)
            return
        set_model(self.undo_stack, self.session, model, "reset model to physical estimates")
