"""Frequency response of the linear model of Figure 3 with numpy alone (eq. 18–19, 22–25).

``G(z) = D(z)·V(z)·slope·r(c₁F)·A(z)`` on the unit circle, ``z = e^{j2πfT_s}``, from the
closed-form pole-mapped coefficients of :func:`hrt_gui.model.discrete.pole_mapped`:

``G = slope·r · z^{−T_d} · b₁/(1 + a₁₁z⁻¹ + a₁₂z⁻²) · b₂/(1 + a₂₁z⁻¹ + a₂₂z⁻²)``.

Why a hand-written path exists: the start-up time of ``hrt iterate``. The check before the
shot (:mod:`hrt_gui.learning.model_based.forecast`) evaluates this response for the
identified model and the 16 corners of its uncertainty; building those as python-control
transfer functions (:func:`hrt_gui.model.lti.drive_to_velocity_tf`) imports python-control
and through it matplotlib.pyplot, about 0.5 s of the command's start-up
(``python -X importtime``, load average about 1), for arithmetic numpy does directly.
python-control stays the reference implementation: ``tests/model/test_frequency.py`` holds
:func:`drive_to_velocity_response_Hz` equal to
``frequency_response_Hz(drive_to_velocity_tf(...))`` to 1e-10 relative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrt_gui.model.discrete import SecondOrderDiscrete, delay_samples, pole_mapped
from hrt_gui.model.linear import force_factor
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray


@dataclass(frozen=True)
class OperatingPoint:
    """The blocks of ``G(z)`` at an operating point (eq. 18–19, 22–25).

    Attributes
    ----------
    delay_samples
        ``T_d`` of ``D(z) = z^{−T_d}`` (eq. 24–25).
    valve_omega_rad_s, valve_zeta
        ω₁, ζ₁ of ``V(z)`` (eq. 23).
    actuator_omega_rad_s, actuator_zeta
        ω₂ and ``ζ₂ = ζ₂₁|u| + ζ₂₀`` of ``A(z)`` (eq. 22, 15).
    gain
        ``slope · r(c₁F)``: the calibration slope at the operating drive and the load
        factor (eq. 18–19), (m/s)/V per unit of spool velocity.
    """

    delay_samples: int
    valve_omega_rad_s: float
    valve_zeta: float
    actuator_omega_rad_s: float
    actuator_zeta: float
    gain: float


def operating_point(
    model: PlantModel,
    sample_time_s: float,
    operating_velocity_m_s: float,
    force_N: float = 0.0,
    c1: float | None = None,
    **overrides: float,
) -> OperatingPoint:
    """The blocks of the drive → velocity model at an operating point.

    Parameters as :func:`drive_to_velocity_response_Hz`.
    """
    values = {**model.parameters(), **overrides}
    c1_value = model.c1_at(operating_velocity_m_s) if c1 is None else float(c1)
    drive0 = float(model.calibration.drive(operating_velocity_m_s))
    slope = float(model.calibration.slope(drive0))
    r = float(force_factor(force_N, c1_value, model.machine.area, model.machine.pressure_drop))
    return OperatingPoint(
        delay_samples=delay_samples(values["delay"], sample_time_s),
        valve_omega_rad_s=values["omega1"],
        valve_zeta=values["zeta1"],
        actuator_omega_rad_s=values["omega2"],
        actuator_zeta=values["zeta21"] * abs(operating_velocity_m_s) + values["zeta20"],
        gain=slope * r,
    )


def _second_order_response(block: SecondOrderDiscrete, z_inv: np.ndarray) -> np.ndarray:
    """``b/(1 + a₁z⁻¹ + a₂z⁻²)`` at ``z⁻¹`` (eq. 22/23)."""
    return block.b / (1.0 + z_inv * (block.a1 + z_inv * block.a2))


def drive_to_velocity_response_Hz(
    model: PlantModel,
    frequencies_Hz: FloatArray,
    sample_time_s: float,
    operating_velocity_m_s: float,
    force_N: float = 0.0,
    c1: float | None = None,
    **overrides: float,
) -> np.ndarray:
    """Complex response drive → velocity, (m/s)/V, of Figure 3's linear model at frequencies.

    Parameters
    ----------
    model
        Identified plant model.
    frequencies_Hz
        Frequencies, Hz, below Nyquist.
    sample_time_s
        Sample interval ``T_s``, s.
    operating_velocity_m_s
        Velocity at which ζ₂ (eq. 15), the calibration slope and, when ``c1`` is None, c₁
        are taken.
    force_N
        Static force for ``r(c₁F)``, N.
    c1
        Load influence factor of eq. 19; default ``model.c1_at(operating_velocity_m_s)``.
    **overrides
        Replacements for model parameters (omega1, zeta1, delay, omega2, zeta20, zeta21),
        for the perturbed plants of the robustness check.
    """
    point = operating_point(model, sample_time_s, operating_velocity_m_s, force_N, c1, **overrides)
    omega = 2.0 * np.pi * np.atleast_1d(np.asarray(frequencies_Hz, dtype=np.float64))
    z_inv = np.exp(-1j * omega * sample_time_s)
    valve = pole_mapped(point.valve_omega_rad_s, point.valve_zeta, sample_time_s)
    actuator = pole_mapped(point.actuator_omega_rad_s, point.actuator_zeta, sample_time_s)
    delay = np.exp(-1j * omega * sample_time_s * point.delay_samples)  # z^{-T_d} (eq. 24)
    return (
        point.gain
        * delay
        * _second_order_response(valve, z_inv)
        * _second_order_response(actuator, z_inv)
    )
