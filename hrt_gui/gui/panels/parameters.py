"""Panel 1: machine description, eq. 15 estimates and the editable model parameters.

Step 1 of Section 4.3 ("estimate model parameters from known physical values of the
machine"). Every identified parameter is a spin box in its display unit (ω in Hz, δ in ms;
:mod:`hrt_gui.gui.units`); an edit is an undoable command and every overlay on screen
follows it at once. The machine description shows pressures in the preferred unit (bar,
MPa or psi) and converts edits back to SI. Uncertainties of the last fits
are shown beside the values.
"""

from __future__ import annotations

import math
from dataclasses import replace

from PySide6.QtCore import QSignalBlocker, Qt
from PySide6.QtWidgets import (
    QComboBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from hrt_gui.errors import InputError
from hrt_gui.gui import backend, units
from hrt_gui.gui.commands import SetValueCommand, set_model, set_model_parameter
from hrt_gui.gui.crash import show_error
from hrt_gui.gui.panels.base import Panel
from hrt_gui.gui.panels.widgets import model_parameter_spin
from hrt_gui.gui.state import MODEL_PARAMETER_LABELS
from hrt_gui.gui.units import MACHINE_QUANTITIES, MODEL_QUANTITIES, SYMBOLS, UnitSpinBox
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
        self.spins: dict[str, UnitSpinBox] = {}
        self.uncertainty_labels: dict[str, QLabel] = {}
        for key in MODEL_PARAMETER_UNITS:
            spin = model_parameter_spin(key)
            spin.si_value_changed.connect(lambda value, k=key: self._on_spin(k, value))
            self.spins[key] = spin
            unc = QLabel("")
            unc.setToolTip("one-sigma uncertainty of the last fit of this parameter")
            # Room for the widest figure it shows, so that a narrow dock cuts no value.
            unc.setMinimumWidth(unc.fontMetrics().horizontalAdvance("± 0.0000 s/m"))
            self.uncertainty_labels[key] = unc
            row = QHBoxLayout()
            row.addWidget(spin, 1)
            row.addWidget(unc)
            form.addRow(MODEL_PARAMETER_LABELS[key].split(" (")[0], row)
        # The valve's pilot-flow limit (docs/identification.md): 0 shows "no limit", the
        # model's inf, as eq. 4 has none.
        self.spool_spin = UnitSpinBox(
            "spool_rate",
            (0.0, 1e5),
            tooltip="largest rate of the normalised spool position (full strokes per second),"
            " read from the calibration run-ups by the square-wave fit; 0: no limit",
        )
        self.spool_spin.setSpecialValueText("no limit")
        self.spool_spin.si_value_changed.connect(self._on_spool_spin)
        unc = QLabel("")
        unc.setToolTip("one-sigma uncertainty of the last fit of this parameter")
        self.uncertainty_labels["spool_rate_per_s"] = unc
        row = QHBoxLayout()
        row.addWidget(self.spool_spin, 1)
        row.addWidget(unc)
        form.addRow("spool rate limit", row)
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

        machine_box = QGroupBox("Machine description")
        machine_layout = QVBoxLayout(machine_box)
        self.pressure_combo = QComboBox()
        self.pressure_combo.addItems(list(units.PRESSURE_UNITS))
        self.pressure_combo.setCurrentText(units.pressure_unit_name())
        self.pressure_combo.setToolTip("Unit in which pressures are shown (kept between starts)")
        self.pressure_combo.currentTextChanged.connect(self.set_pressure_unit)
        pressure_row = QFormLayout()
        pressure_row.addRow("pressures in", self.pressure_combo)
        machine_layout.addLayout(pressure_row)
        self.machine_table = QTableWidget(len(PARAMETER_UNITS), 2)
        self.machine_table.setHorizontalHeaderLabels(["value", "unit"])
        self.machine_table.setVerticalHeaderLabels([SYMBOLS.get(k, k) for k in PARAMETER_UNITS])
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
                quantity = MACHINE_QUANTITIES[key]
                value = float(getattr(machine, key))
                item = QTableWidgetItem(f"{units.to_display(quantity, value):.6g}")
                item.setToolTip(
                    f"{PARAMETER_DESCRIPTIONS[key]}; {units.tooltip_note(quantity, value)}"
                )
                self.machine_table.setItem(row, 0, item)
                unit = QTableWidgetItem(units.unit(quantity).label or "–")
                unit.setFlags(unit.flags() & ~Qt.ItemFlag.ItemIsEditable)
                self.machine_table.setItem(row, 1, unit)
        try:
            estimates = backend.physical_estimates(machine)
        except Exception as exc:  # an impossible machine still shows its table
            estimates = {}
            self.status.setText(f"no estimates: {exc}")
        for key, label in self.estimate_labels.items():
            value = estimates.get(key)
            if value is None:
                label.setText("—")
            elif key in MODEL_QUANTITIES:
                quantity = MODEL_QUANTITIES[key]
                shown = units.unit(quantity)
                label.setText(f"{shown.to_display(value):.6g} {shown.label}".strip())
                label.setToolTip(units.tooltip_note(quantity, value))
            else:
                label.setText(f"{value:.6g} {_ESTIMATE_UNITS[key]}")
        self.update_overlay()

    def update_overlay(self) -> None:
        """Show the model's values in the spin boxes (no signals back to the session)."""
        model = self.session.model
        for key, spin in self.spins.items():
            spin.setEnabled(model is not None)
            if model is not None:
                spin.show_si_value(float(getattr(model, key)))
        self.spool_spin.setEnabled(model is not None)
        if model is not None:
            rate = model.spool_rate_per_s
            self.spool_spin.show_si_value(rate if math.isfinite(rate) else 0.0)
        self._show_uncertainties()

    def _show_uncertainties(self) -> None:
        found: dict[str, float] = {}
        for step in ("calibration", "shut_valve", "square_wave", "spool_rate", "c1"):
            result = backend.known_fit(self.session, step)
            for key, value in (getattr(result, "uncertainties", None) or {}).items():
                found[key] = value
        for key, label in self.uncertainty_labels.items():
            value = found.get(key)
            if value is None:
                label.setText("")
            elif math.isfinite(value):
                shown = units.unit(MODEL_QUANTITIES[key])
                label.setText(f"± {abs(shown.to_display(value)):.3g} {shown.label}".rstrip())
            else:
                label.setText("± undetermined")

    # -- widgets -> session (undoable) ---------------------------------------------------
    def _on_spool_spin(self, value: float) -> None:
        self._on_spin("spool_rate_per_s", value if value > 0 else math.inf)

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
            si = units.to_si(MACHINE_QUANTITIES[key], float(item.text()))
            new = replace(old, **{key: si})
        except (ValueError, InputError) as exc:
            show_error(self, "Invalid machine value", InputError(str(exc), location=f"key '{key}'"))
            self.rebuild()
            return
        self.undo_stack.push(
            SetValueCommand(f"set machine {key}", self.session.set_machine, old, new)
        )

    def set_pressure_unit(self, name: str) -> None:
        """Show pressures in ``name`` (bar, MPa or psi) from now on (a user preference)."""
        units.set_pressure_unit(name)
        with QSignalBlocker(self.pressure_combo):
            self.pressure_combo.setCurrentText(name)
        self.rebuild()

    def reset_to_estimates(self) -> None:
        """Replace the model by the physical estimates, undoably."""
        try:
            model = backend.initial_model(self.session.machine)
        except Exception as exc:
            show_error(self, "No estimates", exc)
            return
        set_model(self.undo_stack, self.session, model, "reset model to physical estimates")
