"""The identified plant model: what identification produces and learning control uses.

It holds the parameters of Figure 3 (valve eq. 4, actuator eq. 15–16, force factor eq.
18–19) and the calibration table, together with the machine description it started
from. It never contains anything of the virtual machine's truth: it is built only from
a machine description and from fits to records.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from hrt_gui.errors import InputError
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.parameters import MachineParameters

#: Keys of :class:`PlantModel` scalar parameters, with units, in model-file order.
MODEL_PARAMETER_UNITS: dict[str, str] = {
    "omega1": "rad/s",
    "zeta1": "1",
    "delay": "s",
    "omega2": "rad/s",
    "zeta20": "1",
    "zeta21": "s/m",
    "c1": "1",
}

#: Unit of the optional spool rate limit (:attr:`PlantModel.spool_rate_per_s`).
SPOOL_RATE_UNIT = "1/s"


@dataclass(frozen=True)
class PlantModel:
    """Identified linear plant model (Figure 3) with its calibration table.

    Attributes
    ----------
    omega1, zeta1, delay
        Valve eigenfrequency (rad/s), damping and dead time (s), eq. 4.
    omega2, zeta20, zeta21
        Actuator eigenfrequency (rad/s) and damping ζ₂ = ζ₂₁|U| + ζ₂₀ (ζ₂₁ in s/m), eq. 15.
    c1
        Load influence factor of eq. 19 (dimensionless, typically 0–1).
    calibration
        Steady-state drive → velocity table at zero load.
    machine
        The machine description the model started from (areas, mass, pressures are
        used by r(F) of eq. 18 and the force path of eq. 16).
    spool_rate_per_s
        Largest rate of the normalised spool position ``X`` (1/s; full stroke takes
        ``1/spool_rate_per_s`` seconds), the pilot-flow limit the paper's simulator calls
        "limited valve slew rate" (Section 6); ``inf`` when the records show none
        (:mod:`hrt_gui.identification.spool_rate`). The forecast plants of the
        model-based method move the spool at most this fast; the linear inverse of
        eq. 26–28 has no such limit.
    c1_by_velocity
        Optional ``{velocity_m_s: c1}`` from specimen tests at several velocities; when
        present, :meth:`c1_at` interpolates it.
    fits, provenance
        Fit quality per identification step and where the model came from.
    """

    omega1: float
    zeta1: float
    delay: float
    omega2: float
    zeta20: float
    zeta21: float
    c1: float
    calibration: CalibrationTable
    machine: MachineParameters
    spool_rate_per_s: float = math.inf
    c1_by_velocity: dict[float, float] = field(default_factory=dict)
    fits: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for key in MODEL_PARAMETER_UNITS:
            value = getattr(self, key)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
            ):
                raise InputError(f"must be a finite number, got {value!r}", location=f"key '{key}'")
        for key in ("omega1", "zeta1", "omega2"):
            if getattr(self, key) <= 0:
                raise InputError(
                    f"must be positive, got {getattr(self, key)}", location=f"key '{key}'"
                )
        for key in ("delay", "zeta20", "zeta21", "c1"):
            if getattr(self, key) < 0:
                raise InputError(
                    f"must not be negative, got {getattr(self, key)}", location=f"key '{key}'"
                )

        rate = self.spool_rate_per_s
        if isinstance(rate, bool) or not isinstance(rate, int | float) or not rate > 0:
            raise InputError(
                f"must be a positive number or inf, got {rate!r}", location="key 'spool_rate_per_s'"
            )

    def zeta2(self, velocity_m_s: float) -> float:
        """Actuator damping at a velocity, ζ₂ = ζ₂₁|U| + ζ₂₀ (eq. 15)."""
        return self.zeta21 * abs(velocity_m_s) + self.zeta20

    def c1_at(self, velocity_m_s: float) -> float:
        """c₁ for a test velocity: interpolated in ``c1_by_velocity`` if given, else ``c1``."""
        if not self.c1_by_velocity:
            return self.c1
        import numpy as np

        speeds = sorted(self.c1_by_velocity)
        return float(np.interp(abs(velocity_m_s), speeds, [self.c1_by_velocity[s] for s in speeds]))

    def with_updates(self, **changes: Any) -> PlantModel:
        """A copy with some fields replaced (the model is immutable)."""
        return replace(self, **changes)

    def parameters(self) -> dict[str, float]:
        """The scalar parameters by model-file key."""
        return {key: float(getattr(self, key)) for key in MODEL_PARAMETER_UNITS}
