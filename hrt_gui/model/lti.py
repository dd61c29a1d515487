"""The linear model of Figure 3 as python-control LTI objects (eq. 4, 14–16, 21–25).

What python-control does here:

* **Continuous models.** :func:`valve_tf` is the spool dynamics of eq. 4, :func:`actuator_tf`
  the linearised actuator of eq. 14/16 with both inputs (``x_v`` and ``f``), as
  :class:`control.TransferFunction` objects.
* **Discretisation.** :func:`matched` is ``control.sample_system(sys, Ts, method="matched")``
  adapted to eq. 22–23. python-control (0.10) maps every pole and zero by ``z = e^{sT_s}``
  and scales the result to the continuous DC gain, as eq. 22–23 require, and it does *not*
  put zeros at ``z = −1`` for the pole excess. It leaves the excess as a pure delay instead:
  ``ω²/(s² + 2ζωs + ω²)`` becomes ``b/(z² + a₁z + a₂) = z⁻²·b/(1 + a₁z⁻¹ + a₂z⁻²)``, two
  samples later than the paper's ``b/(1 + a₁z⁻¹ + a₂z⁻²)``. :func:`matched` multiplies by
  ``z^{n−m}`` (``n`` poles, ``m`` zeros), which gives eq. 22–23 exactly: no finite zeros in
  ``z⁻¹`` and unity steady-state gain.
* **Delay.** A transfer function cannot hold ``e^{−sδ}``. The valve dead time is applied
  after discretisation as the integer delay ``D(z) = z^{−T_d}`` (eq. 24–25,
  :func:`valve_discrete_tf`). A Padé approximant (``control.pade``) is used only when a
  *continuous* model with the delay is asked for (``valve_tf(..., pade_order=n)``, for
  continuous-time analysis); no discrete model of the library goes through it, because
  matched discretisation would map the approximant's right-half-plane zeros to
  non-minimum-phase zeros that the inverse (eq. 26–27) cannot follow.
* **Force path.** The first-order force gain ``(s + 2ζ₂ω₂)/M`` is discretised by Euler as
  eq. 21 says, not by ``matched`` (which would map its zero to ``e^{−2ζ₂ω₂T_s}`` rather than
  the Euler zero ``1/(1 + 2ζ₂ω₂T_s)``), and shares ``A(z)`` as in Figure 3
  (:mod:`hrt_gui.model.linear_plant`).
* **Frequency responses.** :func:`frequency_response_Hz` evaluates any of these on the unit
  circle with ``control.frequency_response``; :func:`convergence_factor` is ``|1 − L·G|`` of
  the check before the shot (:mod:`hrt_gui.learning.model_based.forecast`).

What stays hand-written: :func:`hrt_gui.model.discrete.pole_mapped` computes the same
coefficients in closed form. It is the fast path of every sample-by-sample simulation,
inverse and fit (one call per model evaluation); a test holds it equal to :func:`matched` to
1e-9 and ``python -m benchmarks lti`` measures the difference in speed (docs/model.md).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hrt_gui.model.discrete import delay_samples
from hrt_gui.model.frequency import operating_point
from hrt_gui.model.linear import ActuatorLinearisation
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray

if TYPE_CHECKING:
    # python-control is imported by the functions that build or evaluate a system: it
    # imports matplotlib.pyplot, about half a second, which importing this module (for
    # its names) should not cost.
    import control


def second_order_tf(omega_rad_s: float, zeta: float) -> control.TransferFunction:
    """``ω²/(s² + 2ζωs + ω²)``: unity DC gain, no zeros (the denominators of eq. 4 and 16)."""
    import control

    w = float(omega_rad_s)
    return control.tf([w * w], [1.0, 2.0 * float(zeta) * w, w * w])


def valve_tf(
    omega1_rad_s: float, zeta1: float, delay_s: float = 0.0, pade_order: int | None = None
) -> control.TransferFunction:
    """Continuous spool dynamics ``X/W = ω₁² e^{−sδ}/(s² + 2ζ₁ω₁s + ω₁²)`` (eq. 4).

    Parameters
    ----------
    omega1_rad_s, zeta1
        Valve eigenfrequency (rad/s) and damping.
    delay_s
        Dead time δ, s.
    pade_order
        Order of the Padé approximant of ``e^{−sδ}`` (``control.pade``). Needed when
        ``delay_s > 0``: a rational transfer function cannot hold the exact delay. For
        discrete models use :func:`valve_discrete_tf`, which applies the delay as the
        integer sample delay ``z^{−T_d}``, ``T_d ≈ δ/T_s`` (eq. 24–25).

    Raises
    ------
    ValueError
        If ``delay_s > 0`` without ``pade_order``, or ``delay_s < 0``.
    """
    import control

    valve = second_order_tf(omega1_rad_s, zeta1)
    if delay_s < 0:
        raise ValueError(f"valve delay must not be negative, got {delay_s!r} s")
    if delay_s == 0:
        return valve
    if pade_order is None:
        raise ValueError(
            "a continuous transfer function cannot hold the valve dead time: give pade_order"
            " for an approximant, or use the discrete model (z^-Td, eq. 24-25)"
        )
    num, den = control.pade(float(delay_s), int(pade_order))
    return valve * control.tf(num, den)


def actuator_tf(omega2_rad_s: float, zeta2: float, mass_kg: float) -> control.TransferFunction:
    """Linearised actuator of eq. 16, inputs ``[x_v, f]`` (m/s, N), output ``u`` (m/s).

    ``u = (ω₂² x_v − (s + 2ζ₂ω₂)/M · f)/(s² + 2ζ₂ω₂s + ω₂²)``, which is eq. 14 with
    ``ω₂² = 2kA²/M`` and ``2ζ₂ω₂ = k(AU/(Ps − Pr) + 2c_l)`` (eq. 15).
    """
    import control

    w, z, m = float(omega2_rad_s), float(zeta2), float(mass_kg)
    den = [1.0, 2.0 * z * w, w * w]
    return control.tf([[[w * w], [-1.0 / m, -2.0 * z * w / m]]], [[den, den]])


def linearisation_tf(linearisation: ActuatorLinearisation) -> control.TransferFunction:
    """:func:`actuator_tf` at an operating point from :func:`hrt_gui.model.linear.linearise`."""
    return actuator_tf(linearisation.omega2_rad_s, linearisation.zeta2, linearisation.mass_kg)


def matched(system: control.TransferFunction, sample_time_s: float) -> control.TransferFunction:
    """Pole-zero-matched discretisation in the paper's form (eq. 22–23).

    ``control.sample_system(system, Ts, method="matched")`` times ``z^{n−m}`` (module
    docstring): poles and zeros at ``e^{sT_s}``, the continuous DC gain, and no delay from
    the pole excess.

    Raises
    ------
    ValueError
        If ``system`` is not a continuous SISO transfer function (python-control's matched
        method is SISO only).
    RuntimeError
        If python-control's result has other zeros than the mapped continuous ones (a
        change of its convention, e.g. zeros at ``z = −1`` for the pole excess).
    """
    import control

    if not (system.issiso() and system.isctime(strict=True)):
        raise ValueError("matched discretisation needs a continuous SISO transfer function")
    discrete = control.sample_system(system, sample_time_s, method="matched")
    num = np.trim_zeros(np.atleast_1d(discrete.num[0][0]).astype(float), "f")
    den = np.atleast_1d(discrete.den[0][0]).astype(float)
    if num.size - 1 != system.zeros().size:
        raise RuntimeError(
            "python-control's matched discretisation added zeros; eq. 22-23 need a model"
            " without them"
        )
    excess = den.size - num.size
    return control.tf(np.concatenate((num, np.zeros(excess))), den, sample_time_s)


def pole_mapped_tf(
    omega_rad_s: float, zeta: float, sample_time_s: float
) -> control.TransferFunction:
    """``b/(1 + a₁z⁻¹ + a₂z⁻²)``, the matched image of ``ω²/(s² + 2ζωs + ω²)`` (eq. 22/23).

    The python-control counterpart of the fast path :func:`hrt_gui.model.discrete.pole_mapped`.
    """
    return matched(second_order_tf(omega_rad_s, zeta), sample_time_s)


def series(*systems: control.TransferFunction, gain: float = 1.0) -> control.TransferFunction:
    """``gain`` times SISO transfer functions in series (all of one sampling time).

    The same as ``gain * systems[0] * systems[1] * ...``, with the polynomials multiplied
    once: python-control's operators build an intermediate system per product, which made
    building a plant of the convergence check take about 1.6 times as long.
    """
    import control

    num, den = np.array([float(gain)]), np.array([1.0])
    for system in systems:
        if not system.issiso() or system.dt != systems[0].dt:
            raise ValueError("series() takes SISO transfer functions of one sampling time")
        num = np.polymul(num, system.num[0][0])
        den = np.polymul(den, system.den[0][0])
    return control.tf(num, den, systems[0].dt)


def delay_tf(samples: int, sample_time_s: float) -> control.TransferFunction:
    """``D(z) = z^{−T_d}`` (eq. 24)."""
    import control

    return control.tf([1.0], [1.0] + [0.0] * int(samples), sample_time_s)


def valve_discrete_tf(
    omega1_rad_s: float, zeta1: float, delay_s: float, sample_time_s: float
) -> control.TransferFunction:
    """``D(z)·V(z)``: the valve of eq. 4 discretised, with ``T_d ≈ δ/T_s`` (eq. 23–25)."""
    td = delay_samples(delay_s, sample_time_s)
    return series(delay_tf(td, sample_time_s), pole_mapped_tf(omega1_rad_s, zeta1, sample_time_s))


def force_gain_tf(
    zeta2: float, omega2_rad_s: float, mass_kg: float, sample_time_s: float
) -> control.TransferFunction:
    """Euler force gain ``((1 − z⁻¹)/T_s + 2ζ₂ω₂)/M`` (eq. 21), in 1/(kg·s)."""
    import control

    ts = float(sample_time_s)
    lead = (1.0 / ts + 2.0 * zeta2 * omega2_rad_s) / mass_kg
    return control.tf([lead, -1.0 / (ts * mass_kg)], [1.0, 0.0], ts)


def actuator_discrete_tf(
    omega2_rad_s: float, zeta2: float, mass_kg: float, sample_time_s: float
) -> control.TransferFunction:
    """Discrete actuator of Figure 3, inputs ``[x_v, f]``: ``[A(z), −A(z)·E(z)/ω₂²]``.

    ``A(z)`` is eq. 22 and ``E(z)`` the Euler force gain of eq. 21: the force path of eq. 16
    over the same denominator, as in :func:`hrt_gui.model.linear_plant.simulate_linear`.
    """
    import control

    a = pole_mapped_tf(omega2_rad_s, zeta2, sample_time_s)
    gain = force_gain_tf(zeta2, omega2_rad_s, mass_kg, sample_time_s)
    force = series(a, gain, gain=-1.0 / omega2_rad_s**2)
    return control.tf(
        [[a.num[0][0], force.num[0][0]]], [[a.den[0][0], force.den[0][0]]], sample_time_s
    )


def drive_to_velocity_tf(
    model: PlantModel,
    sample_time_s: float,
    operating_velocity_m_s: float,
    force_N: float = 0.0,
    c1: float | None = None,
    **overrides: float,
) -> control.TransferFunction:
    """Drive → velocity, (m/s)/V, of the linear model of Figure 3 at an operating point.

    ``G(z) = D(z)·V(z)·slope·r(c₁F)·A(z)`` (eq. 18–19, 22–25) with the calibration table's
    slope at the drive of the operating velocity and the load factor at the static force.
    The numpy evaluation of its frequency response, without python-control, is
    :func:`hrt_gui.model.frequency.drive_to_velocity_response_Hz`.

    Parameters
    ----------
    model
        Identified plant model.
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
    return series(
        delay_tf(point.delay_samples, sample_time_s),
        pole_mapped_tf(point.valve_omega_rad_s, point.valve_zeta, sample_time_s),
        pole_mapped_tf(point.actuator_omega_rad_s, point.actuator_zeta, sample_time_s),
        gain=point.gain,
    )


def frequency_response_Hz(system: control.LTI, frequencies_Hz: FloatArray) -> np.ndarray:
    """Complex frequency response of a SISO system at frequencies in Hz.

    Discrete systems are evaluated on the unit circle, ``z = e^{j2πfT_s}``
    (``control.frequency_response``); frequencies must lie below Nyquist.
    """
    import control

    omega = 2.0 * np.pi * np.atleast_1d(np.asarray(frequencies_Hz, dtype=np.float64))
    response = control.frequency_response(system, omega, squeeze=False).complex
    return np.asarray(response[0, 0], dtype=np.complex128)


def convergence_factor(
    update: FloatArray, plant: control.LTI, frequencies_Hz: FloatArray
) -> FloatArray:
    """``|1 − L·G|`` per frequency: how much of the error an update leaves (forecast module).

    Parameters
    ----------
    update
        The update's frequency response ``L`` on ``frequencies_Hz``. Given as values, not
        as an LTI object, because the updates are not causal rational filters: the linear
        one advances by ``z^{T_d}`` and low-passes forwards and backwards (eq. 28), the
        model-based one is a regularised ``conj(G)/|G|²``.
    plant
        The discrete plant ``G`` (e.g. :func:`drive_to_velocity_tf`).
    frequencies_Hz
        Frequency grid, Hz, below Nyquist.
    """
    g = frequency_response_Hz(plant, frequencies_Hz)
    return np.abs(1.0 - np.asarray(update) * g)
