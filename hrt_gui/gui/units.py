"""Display units: SI inside, the units an operator reads on screen.

The core computes in SI (drive in volts, time in seconds, ω in rad/s, pressures in Pa).
The screen shows ms, Hz, bar, kN, mm, m/s and V. :data:`QUANTITIES` is the one table
that says, per quantity, which label, scale and decimals the screen uses; widgets
convert at their boundary only (:class:`UnitSpinBox`, :func:`format_value`) so that no
panel holds a displayed number as state.

Pressure follows a user preference (``units/pressure`` in QSettings: bar, MPa or psi);
everything else is fixed. Angular frequencies are shown as f = ω / 2π in Hz with ω in
rad/s in the tooltip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from PySide6.QtCore import QSettings, Signal
from PySide6.QtWidgets import QAbstractSpinBox, QDoubleSpinBox, QWidget


@dataclass(frozen=True)
class DisplayUnit:
    """How one quantity is shown: ``shown = si * scale`` with ``decimals`` digits.

    Attributes
    ----------
    label
        Unit written after the number ("" for a dimensionless value).
    scale
        Factor from the SI value to the shown value.
    decimals
        Digits after the decimal point on screen.
    si
        The SI unit of the value inside ("1" for dimensionless).
    """

    label: str
    scale: float
    decimals: int
    si: str

    def to_display(self, si_value: float) -> float:
        """The shown number for an SI value."""
        return float(si_value) * self.scale

    def to_si(self, shown: float) -> float:
        """The SI value for a shown number."""
        return float(shown) / self.scale


#: Pressure units an operator may choose (the preference ``units/pressure``).
PRESSURE_UNITS: dict[str, DisplayUnit] = {
    "bar": DisplayUnit("bar", 1e-5, 1, "Pa"),
    "MPa": DisplayUnit("MPa", 1e-6, 2, "Pa"),
    # 1 psi = 6894.757 Pa (NIST SP 811, B.8).
    "psi": DisplayUnit("psi", 1.0 / 6894.757293168, 0, "Pa"),
}
PRESSURE_SETTING = "units/pressure"
DEFAULT_PRESSURE = "bar"

#: quantity → display unit. "pressure" is resolved from the preference by :func:`unit`.
QUANTITIES: dict[str, DisplayUnit] = {
    "time": DisplayUnit("ms", 1e3, 2, "s"),
    "dead_time": DisplayUnit("ms", 1e3, 4, "s"),
    "angular_frequency": DisplayUnit("Hz", 1.0 / (2.0 * math.pi), 3, "rad/s"),
    "sample_rate": DisplayUnit("kHz", 1e-3, 2, "Hz"),
    "pressure": PRESSURE_UNITS[DEFAULT_PRESSURE],
    "force": DisplayUnit("kN", 1e-3, 2, "N"),
    "length": DisplayUnit("mm", 1e3, 2, "m"),
    "area": DisplayUnit("cm²", 1e4, 3, "m²"),
    "volume": DisplayUnit("cm³", 1e6, 1, "m³"),
    "mass": DisplayUnit("kg", 1.0, 2, "kg"),
    "velocity": DisplayUnit("m/s", 1.0, 3, "m/s"),
    "drive": DisplayUnit("V", 1.0, 3, "V"),
    "damping_per_velocity": DisplayUnit("s/m", 1.0, 5, "s/m"),
    "spool_rate": DisplayUnit("1/s", 1.0, 1, "1/s"),
    "dimensionless": DisplayUnit("", 1.0, 4, "1"),
    # Rarely edited coefficients stay in SI (no operator unit is more familiar).
    "leakage": DisplayUnit("m³/(s·Pa)", 1.0, 6, "m³/(s·Pa)"),
    "valve_constant": DisplayUnit("m³/(s·√Pa)", 1.0, 6, "m³/(s·√Pa)"),
    "pressure_per_length": DisplayUnit("Pa/m", 1.0, 0, "Pa/m"),
}

#: Model parameter → quantity (:data:`hrt_gui.model.plant_model.MODEL_PARAMETER_UNITS`).
MODEL_QUANTITIES: dict[str, str] = {
    "omega1": "angular_frequency",
    "zeta1": "dimensionless",
    "delay": "dead_time",
    "omega2": "angular_frequency",
    "zeta20": "dimensionless",
    "zeta21": "damping_per_velocity",
    "c1": "dimensionless",
    "spool_rate_per_s": "spool_rate",
}

#: Machine description key → quantity (:data:`hrt_gui.model.parameters.PARAMETER_UNITS`).
MACHINE_QUANTITIES: dict[str, str] = {
    "A1": "area",
    "A2": "area",
    "M": "mass",
    "B": "pressure",
    "V10": "volume",
    "V20": "volume",
    "Ps0": "pressure",
    "Pr": "pressure",
    "cl": "leakage",
    "d_acc": "pressure_per_length",
    "Kv": "valve_constant",
    "drive_full_scale": "drive",
    "delay": "dead_time",
    "omega1": "angular_frequency",
    "zeta1": "dimensionless",
}

#: The paper's symbols, as every label and result box writes them.
SYMBOLS: dict[str, str] = {
    "omega1": "ω₁",
    "zeta1": "ζ₁",
    "delay": "δ",
    "omega2": "ω₂",
    "zeta20": "ζ₂₀",
    "zeta21": "ζ₂₁",
    "c1": "c₁",
    "spool_rate_per_s": "spool rate",
    "A1": "A₁",
    "A2": "A₂",
    "M": "M",
    "B": "B",
    "V10": "V₁₀",
    "V20": "V₂₀",
    "Ps0": "Pₛ₀",
    "Pr": "Pᵣ",
    "cl": "c_l",
    "d_acc": "d_acc",
    "Kv": "K_v",
    "drive_full_scale": "full scale",
    "fit": "fit",
}


def pressure_unit_name() -> str:
    """The preferred pressure unit (``bar`` unless the user chose MPa or psi)."""
    name = str(QSettings().value(PRESSURE_SETTING, DEFAULT_PRESSURE))
    return name if name in PRESSURE_UNITS else DEFAULT_PRESSURE


def set_pressure_unit(name: str) -> None:
    """Store the pressure preference (one of :data:`PRESSURE_UNITS`)."""
    if name not in PRESSURE_UNITS:
        from hrt_gui.errors import InputError

        raise InputError(
            f"unknown pressure unit {name!r} (choose from {', '.join(PRESSURE_UNITS)})",
            location=PRESSURE_SETTING,
        )
    QSettings().setValue(PRESSURE_SETTING, name)


def unit(quantity: str) -> DisplayUnit:
    """The display unit of a quantity (pressure from the user's preference)."""
    if quantity == "pressure":
        return PRESSURE_UNITS[pressure_unit_name()]
    return QUANTITIES[quantity]


def to_display(quantity: str, si_value: float) -> float:
    """SI value → shown number."""
    return unit(quantity).to_display(si_value)


def to_si(quantity: str, shown: float) -> float:
    """Shown number → SI value."""
    return unit(quantity).to_si(shown)


def format_value(quantity: str, si_value: float, *, with_unit: bool = True) -> str:
    """An SI value as the screen writes it, e.g. ``280.0 bar`` or ``1.6000 ms``.

    Values too large or too small for the fixed decimals are written with four
    significant digits instead of showing as ``0.0000``.
    """
    u = unit(quantity)
    if not math.isfinite(si_value):
        return "—"
    shown = u.to_display(si_value)
    if shown != 0 and (abs(shown) < 10.0 ** (-u.decimals) * 10 or abs(shown) >= 1e7):
        text = f"{shown:.4g}"
    else:
        text = f"{shown:.{u.decimals}f}"
    return f"{text} {u.label}" if with_unit and u.label else text


def tooltip_note(quantity: str, si_value: float | None = None) -> str:
    """The SI side of a shown value for a tooltip (ω in rad/s beside f in Hz)."""
    u = unit(quantity)
    if u.label == u.si or u.si == "1":
        return "dimensionless" if u.si == "1" else f"unit {u.label}"
    text = f"shown in {u.label}; SI unit {u.si}"
    if si_value is not None and math.isfinite(si_value):
        text += f" ({si_value:.6g} {u.si})"
    return text


def scaled_decimals(quantity: str, decimals: int | None) -> DisplayUnit:
    """The quantity's unit with other decimals (a spin box that needs finer steps)."""
    u = unit(quantity)
    return u if decimals is None else replace(u, decimals=decimals)


class UnitSpinBox(QDoubleSpinBox):
    """A spin box that shows a quantity in its display unit and speaks SI to the code.

    ``si_value()`` / ``set_si_value()`` and the ``si_value_changed`` signal carry SI; the
    number the operator types is the displayed one. The range is given in SI.

    Signals
    -------
    si_value_changed(float)
        The SI value after an edit.
    """

    si_value_changed = Signal(float)

    def __init__(
        self,
        quantity: str,
        si_range: tuple[float, float],
        *,
        decimals: int | None = None,
        tooltip: str = "",
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.quantity = quantity
        self.display_unit = scaled_decimals(quantity, decimals)
        self.base_tooltip = tooltip
        u = self.display_unit
        self.setDecimals(u.decimals)
        low, high = (u.to_display(v) for v in si_range)
        self.setRange(min(low, high), max(low, high))
        self.setSuffix(f" {u.label}" if u.label else "")
        self.setStepType(QAbstractSpinBox.StepType.AdaptiveDecimalStepType)
        self.setKeyboardTracking(False)  # one edit per finished entry, not per digit
        self.valueChanged.connect(self._on_display_value)
        self._update_tooltip()

    def si_value(self) -> float:
        """The value in SI."""
        return self.display_unit.to_si(self.value())

    def set_si_value(self, si_value: float) -> None:
        """Show an SI value (emits ``si_value_changed`` as a typed edit would)."""
        self.setValue(self.display_unit.to_display(si_value))

    def show_si_value(self, si_value: float) -> None:
        """Show an SI value without emitting (a model-to-widget update)."""
        blocked = self.blockSignals(True)
        try:
            self.setValue(self.display_unit.to_display(si_value))
        finally:
            self.blockSignals(blocked)
        self._update_tooltip()

    def _on_display_value(self, _value: float) -> None:
        self._update_tooltip()
        self.si_value_changed.emit(self.si_value())

    def _update_tooltip(self) -> None:
        note = tooltip_note(self.quantity, self.si_value())
        self.setToolTip(f"{self.base_tooltip}\n{note}" if self.base_tooltip else note)
