"""Machine description: the paper's physical quantities in SI units.

A machine description is what an operator knows of a machine from drawings and data
sheets: areas, moving mass, oil volumes, pressures and the valve's data-sheet dynamics.
It is loaded from a TOML file whose keys are the paper's nomenclature::

    A1 = 40.0e-4        # m^2, piston area, chamber 1
    ...

All values are SI: m, m^2, m^3, kg, Pa, s, rad/s, V.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

from hrt_gui.errors import InputError
from hrt_gui.validation import check_known_keys

#: Unit of every machine-description key, for messages, tables and the GUI.
PARAMETER_UNITS: dict[str, str] = {
    "A1": "m²",
    "A2": "m²",
    "M": "kg",
    "B": "Pa",
    "V10": "m³",
    "V20": "m³",
    "Ps0": "Pa",
    "Pr": "Pa",
    "cl": "m³/(s·Pa)",
    "d_acc": "Pa/m",
    "Kv": "m³/(s·√Pa)",
    "drive_full_scale": "V",
    "delay": "s",
    "omega1": "rad/s",
    "zeta1": "1",
}

#: One-line description of every key, for tooltips and the reference file.
PARAMETER_DESCRIPTIONS: dict[str, str] = {
    "A1": "piston area of chamber 1 (eq. 1)",
    "A2": "piston area of chamber 2 (eq. 1)",
    "M": "mass of the moving parts (eq. 1)",
    "B": "effective bulk modulus of the oil (eq. 2)",
    "V10": "volume of chamber 1 at Y = 0 (eq. 30)",
    "V20": "volume of chamber 2 at Y = 0 (eq. 30)",
    "Ps0": "initial supply (accumulator) pressure (eq. 31)",
    "Pr": "return pressure (eq. 3b)",
    "cl": "cross-piston leakage coefficient (eq. 2)",
    "d_acc": "accumulator discharge coefficient (eq. 31)",
    "Kv": "valve constant at normalised spool X = 1 (eq. 3)",
    "drive_full_scale": "drive voltage that opens the spool to X = 1",
    "delay": "valve dead time δ (eq. 4)",
    "omega1": "valve eigenfrequency ω₁ (eq. 4)",
    "zeta1": "valve damping ζ₁ (eq. 4)",
}

_NON_NEGATIVE = {"cl", "d_acc", "delay", "Pr"}


@dataclass(frozen=True)
class MachineParameters:
    """Physical description of a hydraulic high-rate machine (SI units).

    Attributes follow the paper's nomenclature; see :data:`PARAMETER_UNITS`.
    The valve orifice law is ``Q = Kv * X * sqrt(dP)`` (eq. 3) with the spool position
    ``X`` normalised to [-1, 1]; a drive of ``drive_full_scale`` volts gives ``X = 1`` in
    steady state (eq. 4 has unity gain).
    """

    A1: float
    A2: float
    M: float
    B: float
    V10: float
    V20: float
    Ps0: float
    Pr: float
    cl: float
    d_acc: float
    Kv: float
    drive_full_scale: float
    delay: float
    omega1: float
    zeta1: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"must be a number, got {value!r}", location=f"key '{f.name}'")
            if not math.isfinite(value):
                raise InputError("must be finite", location=f"key '{f.name}'")
            if f.name in _NON_NEGATIVE:
                if value < 0:
                    raise InputError(
                        f"must not be negative, got {value}", location=f"key '{f.name}'"
                    )
            elif value <= 0:
                raise InputError(f"must be positive, got {value}", location=f"key '{f.name}'")
        if self.Ps0 <= self.Pr:
            raise InputError(
                f"supply pressure Ps0 = {self.Ps0:g} Pa must exceed"
                f" return pressure Pr = {self.Pr:g} Pa",
                location="key 'Ps0'",
            )

    # -- derived quantities used throughout the linearised model -----------------------
    @property
    def area(self) -> float:
        """Mean piston area ``A`` of the symmetric-actuator linearisation (Section 3.2), m²."""
        return 0.5 * (self.A1 + self.A2)

    @property
    def pressure_drop(self) -> float:
        """``Ps - Pr`` at the initial supply pressure, Pa."""
        return self.Ps0 - self.Pr

    @property
    def stiffness(self) -> float:
        """Oil stiffness coefficient ``k = B / V`` at centre position (eq. 10), Pa/m³."""
        return self.B / (0.5 * (self.V10 + self.V20))

    def to_dict(self) -> dict[str, float]:
        """The parameters as a plain ``{key: value}`` dictionary (TOML/JSON ready)."""
        return {k: float(v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str | Path | None = None) -> MachineParameters:
        """Build from a mapping, naming the offending key on any problem."""
        names = [f.name for f in fields(cls)]
        check_known_keys(data, names, "the machine description", source)
        missing = [n for n in names if n not in data]
        if missing:
            raise InputError("missing key", source, f"key '{missing[0]}'")
        try:
            return cls(**{n: data[n] for n in names})
        except InputError as exc:
            raise InputError(exc.reason, source, exc.location) from None

    @classmethod
    def from_toml(cls, path: str | Path) -> MachineParameters:
        """Load a machine description from a TOML file.

        Raises
        ------
        InputError
            If the file cannot be read or parsed, or a key is unknown, missing or invalid.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise InputError("file not found", path) from None
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read file ({exc})", path) from None
        return cls.from_toml_text(text, source=path)

    @classmethod
    def from_toml_text(cls, text: str, source: str | Path | None = None) -> MachineParameters:
        """Parse TOML text (see :meth:`from_toml`)."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"malformed TOML ({exc})", source) from None
        return cls.from_dict(data, source)

    def to_toml(self) -> str:
        """TOML text with a comment giving the unit and meaning of each key."""
        lines = ["# hrt_gui machine description (SI units)"]
        for key, value in self.to_dict().items():
            lines.append(
                f"{key} = {value!r}  # {PARAMETER_UNITS[key]}, {PARAMETER_DESCRIPTIONS[key]}"
            )
        return "\n".join(lines) + "\n"


def reference_machine_path() -> Path:
    """Path of the shipped reference machine description (100 kN / 20 m/s class)."""
    return Path(str(resources.files("hrt_gui") / "data" / "reference_machine.toml"))


def load_reference_machine() -> MachineParameters:
    """Load the shipped reference machine description."""
    return MachineParameters.from_toml(reference_machine_path())
