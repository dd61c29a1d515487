"""Linearised actuator model and force influence (Section 3.2–3.3, eq. 5–20).

The actuator is linearised for steady motion at velocity ``U`` under static force ``F``
with the piston at centre position; the results are closed-form coefficients that the
discrete models (:mod:`hrt_gui.model.discrete`) and the identification start from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrt_gui.model.parameters import MachineParameters
from hrt_gui.record import FloatArray


def steady_pressures(params: MachineParameters, force_N: float) -> tuple[float, float]:
    """Chamber pressures P1, P2 (Pa) in steady motion under static force (eq. 6)."""
    ps_pr = params.Ps0 + params.Pr
    load = force_N / params.area
    return 0.5 * (ps_pr + load), 0.5 * (ps_pr - load)


def flow_gain(params: MachineParameters, force_N: float = 0.0) -> float:
    """Flow gain ``C_x`` of eq. 9a, ``sqrt((Ps - Pr - F/A) / 2)``, in √Pa.

    Multiplied by ``Kv`` it is the flow per unit normalised spool (the paper writes
    eq. 9a without ``Kv`` and eq. 11 with it; the flow gain in m³/s is ``Kv · C_x``).
    """
    net = params.pressure_drop - force_N / params.area
    if net <= 0:
        raise ValueError(f"force {force_N:g} N stalls the actuator (F/A >= Ps - Pr)")
    return math.sqrt(0.5 * net)


def pressure_gain(params: MachineParameters, velocity_m_s: float, force_N: float = 0.0) -> float:
    """Flow-pressure coefficient ``C_p`` (m³/(s·Pa)), eq. 12 at zero force and eq. 20 under load."""
    net = params.pressure_drop - force_N / params.area
    if net <= 0:
        raise ValueError(f"force {force_N:g} N stalls the actuator (F/A >= Ps - Pr)")
    return (params.area * abs(velocity_m_s) + force_N / params.area * params.cl) / net


def steady_velocity(params: MachineParameters, spool: float, force_N: float = 0.0) -> float:
    """Steady-state velocity (m/s) for a normalised spool position under static force (eq. 7)."""
    return (
        params.Kv * spool * flow_gain(params, force_N) - force_N / params.area * params.cl
    ) / params.area


def calibration_gain(params: MachineParameters) -> float:
    """Zero-load velocity per drive volt, (m/s)/V, from eq. 7/13 with eq. 11."""
    return params.Kv * flow_gain(params, 0.0) / params.area / params.drive_full_scale


def actuator_omega2(params: MachineParameters) -> float:
    """Actuator eigenfrequency ω₂ = sqrt(2 k A² / M) (eq. 15), rad/s."""
    return math.sqrt(2.0 * params.stiffness * params.area**2 / params.M)


def actuator_zeta21(params: MachineParameters) -> float:
    """Velocity coefficient of the damping, ζ₂₁ = sqrt(k M / (8 (Ps - Pr)²)) (eq. 15), s/m."""
    return math.sqrt(params.stiffness * params.M / 8.0) / params.pressure_drop


def actuator_zeta20(params: MachineParameters) -> float:
    """Leakage damping ζ₂₀ = sqrt(k M c_l² / (2 A²)) (eq. 15)."""
    return math.sqrt(params.stiffness * params.M * params.cl**2 / (2.0 * params.area**2))


def damping(zeta20: float, zeta21: float, velocity_m_s: float) -> float:
    """Operating-point damping ζ₂ = ζ₂₁·|U| + ζ₂₀ (eq. 15)."""
    return zeta21 * abs(velocity_m_s) + zeta20


def force_factor(
    force_N: FloatArray | float, c1: float, area_m2: float, pressure_drop_Pa: float
) -> FloatArray:
    """Steady-state velocity factor r(𝓕) with 𝓕 = c₁·F (eq. 18–19).

    ``r = sqrt(1 - c₁ F / (A (Ps - Pr)))``. The argument is clipped at 1 % so that a
    force at or beyond stall gives a large but finite 1/r instead of a NaN; such forces
    are outside the model's validity, and the safety check then limits the drive.
    """
    ratio = 1.0 - c1 * np.asarray(force_N, dtype=np.float64) / (area_m2 * pressure_drop_Pa)
    return np.sqrt(np.clip(ratio, 0.01, None))


@dataclass(frozen=True)
class ActuatorLinearisation:
    """Coefficients of the linear actuator model (eq. 10–16) at one operating point."""

    omega2_rad_s: float
    zeta2: float
    mass_kg: float

    def continuous_tf(
        self,
    ) -> tuple[tuple[list[float], list[float]], tuple[list[float], list[float]]]:
        """Numerators/denominators of eq. 16: (x_v → u) and (f → u), in powers of s."""
        w, z, m = self.omega2_rad_s, self.zeta2, self.mass_kg
        den = [1.0, 2.0 * z * w, w * w]
        return ([w * w], den), ([-1.0 / m, -2.0 * z * w / m], den)


def linearise(params: MachineParameters, velocity_m_s: float) -> ActuatorLinearisation:
    """Physical estimate of the linear actuator model at velocity ``U`` (eq. 15–16)."""
    return ActuatorLinearisation(
        omega2_rad_s=actuator_omega2(params),
        zeta2=damping(actuator_zeta20(params), actuator_zeta21(params), velocity_m_s),
        mass_kg=params.M,
    )
