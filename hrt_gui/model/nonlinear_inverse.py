"""Nonlinear inverse model (Section 5, eq. 32–34): drive from demand motion and force.

Given the piston motion ``Y, U, U̇, Ü`` and the force ``F, Ḟ`` as functions of time,
eq. 29 is a Hessenberg index-2 DAE in ``m = (P1, P2)`` and ``n = X`` (eq. 32).
Differentiating the force balance (29c) once and inserting ``Ṗ1, Ṗ2`` from (29a–b) gives
the last row of eq. 33, which is *linear* in ``X`` once the flow path is fixed by the
sign of ``X``::

    Kv X (A1 k1 g1 + A2 k2 g2) = M Ü + Ḟ + (A1² k1 + A2² k2) U + (A1 k1 + A2 k2) c_l (P1 − P2)

with ``k1 = B/V1``, ``k2 = B/V2`` (eq. 30) and ``g1, g2`` the orifice roots of the active
path (eq. 3 for ``X >= 0``, the mirrored path for ``X < 0``; the same sign-preserving
root as the forward model, :func:`hrt_gui.model.nonlinear.orifice_roots`). Both
denominators are positive in the valid region, so the sign of the right-hand side picks
the path. This is the index-1 form (eq. 34): ``X`` is algebraic and ``P1, P2`` are
integrated (RK4, inputs interpolated linearly between samples).

Drift. Only the derivative of the force balance is imposed, so integration error and
slightly inconsistent inputs (``Ḟ`` that is not exactly the derivative of the sampled
``F``) would let ``P1 A1 − P2 A2 − M U̇ − F`` drift. A Baumgarte term replaces the
differentiated constraint ``ġ = 0`` by ``ġ = −λ g`` (``λ`` default ``min(2000, 0.2/T_s)``
s⁻¹), which pulls the pressures back onto the force balance without changing exact
solutions (for which ``g = 0``).

Drive. The spool dynamics (eq. 4) are inverted in continuous time,
``W(t) = W_fs (X + 2ζ₁/ω₁ Ẋ + Ẍ/ω₁²)(t + δ)``, with central-difference derivatives of
the (optionally smoothed) spool signal and a fractional advance by ``δ`` (linear
interpolation, last value held).

The inputs need derivatives; :func:`demand_motion`, :func:`measured_motion` and
:func:`measured_force` provide them by zero-phase Gaussian smoothing with exact
derivative kernels ("may necessitate rather aggressive filtering of measured data",
Section 5.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hrt_gui._jit import njit
from hrt_gui.errors import InputError
from hrt_gui.model.nonlinear import orifice_roots, parameter_vector, pressure_rates
from hrt_gui.model.parameters import MachineParameters
from hrt_gui.record import FloatArray
from hrt_gui.signals.filters import derivative, zero_phase_lowpass


@dataclass(frozen=True)
class NonlinearInverseResult:
    """Solution of the inverse model at the input samples.

    Attributes
    ----------
    time_s
        The input time axis, s.
    P1_Pa, P2_Pa
        Chamber pressures, Pa.
    spool
        Normalised spool position X (eq. 3–4).
    drive_V
        Drive that produces that spool motion (inverse of eq. 4, advanced by δ), V.
        Its last δ repeats the final value: no later data exist to advance from.
    valid
        False where the inverse left its valid region: a denominator of the spool
        equation not positive (pressures beyond supply/return), a negative absolute
        pressure (the oil would cavitate; the model has no cavitation), or ``|X| > 1``
        (valve saturated: the demand cannot be met).
    """

    time_s: FloatArray
    P1_Pa: FloatArray
    P2_Pa: FloatArray
    spool: FloatArray
    drive_V: FloatArray
    valid: FloatArray


class Motion(NamedTuple):
    """Position, velocity, acceleration and jerk on a uniform time axis (SI).

    A named tuple, so ``Y, U, dU, ddU = demand_motion(...)`` works as well.
    """

    position_m: FloatArray
    velocity_m_s: FloatArray
    acceleration_m_s2: FloatArray
    jerk_m_s3: FloatArray


@njit
def _spool(
    p: FloatArray,
    P1: float,
    P2: float,
    Y: float,
    U: float,
    dU: float,
    ddU: float,
    F: float,
    dF: float,
    lam: float,
) -> tuple[float, float, float, bool]:
    """X from the last row of eq. 33 (with Baumgarte term), and Ṗ1, Ṗ2 from eq. 29a–b."""
    A1, A2, M, B, V10, V20, Ps0, Pr, cl, d_acc, Kv = (
        p[0],
        p[1],
        p[2],
        p[3],
        p[4],
        p[5],
        p[6],
        p[7],
        p[8],
        p[9],
        p[10],
    )
    Ps = Ps0 - d_acc * Y  # eq. 31
    k1 = B / (V10 + A1 * Y)  # eq. 30
    k2 = B / (V20 - A2 * Y)
    leak = cl * (P1 - P2)
    balance = P1 * A1 - P2 * A2 - M * dU - F  # eq. 29c residual
    rhs = (
        M * ddU
        + dF
        - lam * balance
        + (A1 * A1 * k1 + A2 * A2 * k2) * U
        + (A1 * k1 + A2 * k2) * leak
    )
    ok = True
    g1, g2 = orifice_roots(rhs >= 0.0, P1, P2, Ps, Pr)  # eq. 3: path from the sign of X
    den = Kv * (A1 * k1 * g1 + A2 * k2 * g2)
    if den <= 0.0:
        ok = False
        den = 1e-30 if den == 0.0 else abs(den)
    X = rhs / den
    if abs(X) > 1.0 or P1 < 0.0 or P2 < 0.0:  # saturated valve, or cavitating chamber
        ok = False
    Q1 = Kv * X * g1
    Q2 = Kv * X * g2
    dP1, dP2 = pressure_rates(A1, A2, B, V10, V20, cl, P1, P2, Y, U, Q1, Q2)  # eq. 29a-b
    return X, dP1, dP2, ok


@njit
def _lerp(values: FloatArray, k: int, frac: float) -> float:
    if frac == 0.0 or k + 1 >= values.size:
        return values[k]
    return values[k] + frac * (values[k + 1] - values[k])


@njit
def _solve(
    p: FloatArray,
    inputs: FloatArray,
    n_sub: int,
    ts: float,
    lam: float,
    P10: float,
    P20: float,
) -> FloatArray:
    """RK4 on (P1, P2) with X algebraic; ``inputs`` rows: Y, U, U̇, Ü, F, Ḟ."""
    n = inputs.shape[1]
    out = np.empty((4, n))
    Yv, Uv, dUv, ddUv, Fv, dFv = inputs[0], inputs[1], inputs[2], inputs[3], inputs[4], inputs[5]
    P1, P2 = P10, P20
    h = ts / n_sub
    for k in range(n):
        X, _, _, ok = _spool(p, P1, P2, Yv[k], Uv[k], dUv[k], ddUv[k], Fv[k], dFv[k], lam)
        out[0, k] = P1
        out[1, k] = P2
        out[2, k] = X
        out[3, k] = 1.0 if ok else 0.0
        if k == n - 1:
            break
        for j in range(n_sub):
            f0 = j / n_sub
            fm = (j + 0.5) / n_sub
            f1 = (j + 1.0) / n_sub
            _, a1, a2, _ = _spool(
                p,
                P1,
                P2,
                _lerp(Yv, k, f0),
                _lerp(Uv, k, f0),
                _lerp(dUv, k, f0),
                _lerp(ddUv, k, f0),
                _lerp(Fv, k, f0),
                _lerp(dFv, k, f0),
                lam,
            )
            Ym, Um, dUm = _lerp(Yv, k, fm), _lerp(Uv, k, fm), _lerp(dUv, k, fm)
            ddUm, Fm, dFm = _lerp(ddUv, k, fm), _lerp(Fv, k, fm), _lerp(dFv, k, fm)
            _, b1, b2, _ = _spool(
                p, P1 + 0.5 * h * a1, P2 + 0.5 * h * a2, Ym, Um, dUm, ddUm, Fm, dFm, lam
            )
            _, c1, c2, _ = _spool(
                p, P1 + 0.5 * h * b1, P2 + 0.5 * h * b2, Ym, Um, dUm, ddUm, Fm, dFm, lam
            )
            _, d1, d2, _ = _spool(
                p,
                P1 + h * c1,
                P2 + h * c2,
                _lerp(Yv, k, f1),
                _lerp(Uv, k, f1),
                _lerp(dUv, k, f1),
                _lerp(ddUv, k, f1),
                _lerp(Fv, k, f1),
                _lerp(dFv, k, f1),
                lam,
            )
            P1 += h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
            P2 += h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
    return out


def inverse_spool(
    time_s: FloatArray,
    spool: FloatArray,
    *,
    omega1: float,
    zeta1: float,
    delay: float,
    drive_full_scale_V: float,
    cutoff_Hz: float | None = None,
) -> FloatArray:
    """Drive (V) that moves the spool along ``spool``: inverse of eq. 4 advanced by δ.

    ``W(t) = W_fs (X + 2ζ₁/ω₁ Ẋ + Ẍ/ω₁²)(t + δ)``; derivatives by central differences of
    ``spool`` (zero-phase low-passed at ``cutoff_Hz`` first, if given).
    """
    t = np.asarray(time_s, dtype=np.float64)
    x = np.asarray(spool, dtype=np.float64)
    fs = (t.size - 1) / (t[-1] - t[0])
    if cutoff_Hz is not None:
        x = zero_phase_lowpass(x, fs, cutoff_Hz)
    dx = derivative(x, fs)
    ddx = derivative(dx, fs)
    undelayed = drive_full_scale_V * (x + 2.0 * zeta1 / omega1 * dx + ddx / omega1**2)
    # Advance by δ (the valve's dead time, eq. 4): W(t) = W_undelayed(t + δ), end held.
    return np.interp(t + delay, t, undelayed)


def inverse_nonlinear(
    params: MachineParameters,
    time_s: FloatArray,
    position_m: FloatArray,
    velocity_m_s: FloatArray,
    acceleration_m_s2: FloatArray,
    jerk_m_s3: FloatArray,
    force_N: FloatArray,
    force_rate_N_s: FloatArray,
    *,
    omega1: float,
    zeta1: float,
    delay: float,
    spool_cutoff_Hz: float | None = None,
    stabilisation_per_s: float | None = None,
    internal_step_s: float | None = None,
    initial_pressures_Pa: tuple[float, float] | None = None,
) -> NonlinearInverseResult:
    """Solve the inverse model (eq. 32–34) for pressures, spool and drive.

    Parameters
    ----------
    params
        Machine description (areas, mass, oil, pressures, valve constant, full scale).
    time_s
        Uniform time axis, s.
    position_m, velocity_m_s, acceleration_m_s2, jerk_m_s3
        Demand (or measured) motion ``Y, U, U̇, Ü``.
    force_N, force_rate_N_s
        Force ``F`` and its rate ``Ḟ``.
    omega1, zeta1, delay
        Valve model (eq. 4), usually from the identified plant model.
    spool_cutoff_Hz
        Optional zero-phase smoothing of X before the inverse spool dynamics.
    stabilisation_per_s
        Baumgarte rate λ (1/s) that holds the force balance; default ``min(2000, 0.2/T_s)``.
    internal_step_s
        Integrator step; default ≈ 20 µs dividing the sample interval.
    initial_pressures_Pa
        (P1, P2) at the first sample; default the force balance with P1 + P2 = Ps + Pr.

    Returns
    -------
    NonlinearInverseResult
    """
    t = np.asarray(time_s, dtype=np.float64)
    names = ("position_m", "velocity_m_s", "acceleration_m_s2", "jerk_m_s3", "force_N")
    arrays = [position_m, velocity_m_s, acceleration_m_s2, jerk_m_s3, force_N, force_rate_N_s]
    columns = [np.asarray(a, dtype=np.float64) for a in arrays]
    if t.ndim != 1 or t.size < 3 or any(c.shape != t.shape for c in columns):
        raise InputError(
            "time, motion and force inputs must be one-dimensional with equal lengths (>= 3)"
        )
    inputs = np.vstack(columns)
    if not np.all(np.isfinite(inputs)):
        row = int(np.flatnonzero(~np.all(np.isfinite(inputs), axis=1))[0])
        label = names[row] if row < len(names) else "force_rate_N_s"
        raise InputError("contains non-finite values", location=label)
    ts = float((t[-1] - t[0]) / (t.size - 1))
    lam = min(2000.0, 0.2 / ts) if stabilisation_per_s is None else float(stabilisation_per_s)
    step = 20e-6 if internal_step_s is None else float(internal_step_s)
    n_sub = max(1, math.ceil(ts / step - 1e-9))
    if initial_pressures_Pa is None:
        Ps = params.Ps0 - params.d_acc * inputs[0, 0]
        load = params.M * inputs[2, 0] + inputs[4, 0]  # eq. 29c at the first sample
        P10 = (load + params.A2 * (Ps + params.Pr)) / (params.A1 + params.A2)
        P20 = Ps + params.Pr - P10
    else:
        P10, P20 = (float(v) for v in initial_pressures_Pa)
    out = _solve(parameter_vector(params), inputs, n_sub, ts, lam, P10, P20)
    drive = inverse_spool(
        t,
        out[2],
        omega1=omega1,
        zeta1=zeta1,
        delay=delay,
        drive_full_scale_V=params.drive_full_scale,
        cutoff_Hz=spool_cutoff_Hz,
    )
    return NonlinearInverseResult(
        time_s=t.copy(),
        P1_Pa=out[0].copy(),
        P2_Pa=out[1].copy(),
        spool=out[2].copy(),
        drive_V=drive,
        valid=out[3] > 0.5,
    )


def inverse_for_motion(
    params: MachineParameters,
    time_s: FloatArray,
    motion: Motion,
    force_N: FloatArray,
    force_rate_N_s: FloatArray,
    *,
    omega1: float,
    zeta1: float,
    delay: float,
) -> NonlinearInverseResult:
    """:func:`inverse_nonlinear` for a :class:`Motion` (eq. 32–34).

    ``motion`` as :func:`demand_motion` or :func:`measured_motion` return it; the other
    arguments as for :func:`inverse_nonlinear` (its defaults for the rest).
    """
    return inverse_nonlinear(
        params,
        time_s,
        motion.position_m,
        motion.velocity_m_s,
        motion.acceleration_m_s2,
        motion.jerk_m_s3,
        force_N,
        force_rate_N_s,
        omega1=omega1,
        zeta1=zeta1,
        delay=delay,
    )


def gaussian_sigma_samples(cutoff_Hz: float, sample_time_s: float) -> float:
    """Standard deviation (samples) of the Gaussian whose magnitude is -3 dB at ``cutoff_Hz``.

    ``|G(f)| = exp(-(2πfσ)²/2) = 1/√2`` gives ``σ = √(ln 2)/(2π f_c)``.
    """
    nyquist = 0.5 / sample_time_s
    if not 0.0 < cutoff_Hz < nyquist:
        raise InputError(
            f"cut-off {cutoff_Hz:g} Hz must lie between 0 and the Nyquist frequency {nyquist:g} Hz"
        )
    return math.sqrt(math.log(2.0)) / (2.0 * math.pi * cutoff_Hz * sample_time_s)


def smooth_with_derivatives(
    values: FloatArray, sample_time_s: float, cutoff_Hz: float, n_derivatives: int
) -> list[FloatArray]:
    """Gaussian-smoothed signal and its exact derivatives (derivative-of-Gaussian kernels).

    Why Gaussian rather than the Butterworth of :mod:`hrt_gui.signals.filters`: it is
    zero-phase, its step response has no overshoot (a smoothed step demand does not move
    backwards before it starts), and each derivative is the exact derivative of the
    smoothed signal, so ``Y, U, U̇, Ü`` (and ``F, Ḟ``) are mutually consistent, which the
    differentiated force balance of eq. 33 relies on. Ends are held (``mode="nearest"``).
    """
    x = np.asarray(values, dtype=np.float64)
    ts = float(sample_time_s)
    sigma = gaussian_sigma_samples(cutoff_Hz, ts)
    radius = max(1, int(4.0 * sigma + 0.5))  # the kernel's support, ±4σ as scipy.ndimage
    offsets = np.arange(-radius, radius + 1, dtype=np.float64)
    kernel = np.exp(-0.5 * (offsets / sigma) ** 2)
    kernel /= kernel.sum()
    # d/dt of the smoothed signal = signal ⋆ d/dt(kernel): Hermite-polynomial factors.
    factors = [
        np.ones_like(offsets),
        -offsets / sigma**2,
        (offsets**2 - sigma**2) / sigma**4,
        -(offsets**3 - 3 * sigma**2 * offsets) / sigma**6,
    ]
    if n_derivatives >= len(factors):
        raise InputError(f"at most {len(factors) - 1} derivatives, asked for {n_derivatives}")
    padded = np.pad(x, radius, mode="edge")  # ends held
    # FFT convolution: with σ of tens of samples (100 kHz logging) a direct convolution
    # of three kernels would take most of the inverse model's time budget.
    from scipy import signal  # scipy.signal: ~1 s to import (scipy.stats), only when used

    return [
        signal.fftconvolve(padded, kernel * factors[k], mode="valid") / ts**k
        for k in range(n_derivatives + 1)
    ]


def demand_motion(
    target_velocity_m_s: FloatArray,
    sample_time_s: float,
    initial_position_m: float,
    cutoff_Hz: float,
) -> Motion:
    """Smooth demand motion (Y, U, U̇, Ü) for a target velocity profile.

    The target (often a step from rest to the test velocity) is smoothed by
    :func:`smooth_with_derivatives` (Gaussian, -3 dB at ``cutoff_Hz``), which also gives
    ``U̇`` and ``Ü``; the position is ``initial_position_m`` plus the trapezoidal
    integral of the smoothed velocity. The cut-off sets how hard the demand accelerates:
    choose it within what the valve can deliver (the inverse flags ``|X| > 1`` invalid).
    """
    ts = float(sample_time_s)
    velocity, acceleration, jerk = smooth_with_derivatives(target_velocity_m_s, ts, cutoff_Hz, 2)
    position = initial_position_m + np.concatenate(
        ([0.0], np.cumsum(0.5 * (velocity[1:] + velocity[:-1])) * ts)
    )
    return Motion(position, velocity, acceleration, jerk)


def measured_motion(position_m: FloatArray, sample_time_s: float, cutoff_Hz: float) -> Motion:
    """Smoothed measured motion (Y, U, U̇, Ü) from LVDT position.

    One Gaussian smoothing (-3 dB at ``cutoff_Hz``) of the position and its exact
    derivatives up to the third (:func:`smooth_with_derivatives`). Each derivative order
    amplifies noise by 2πf, so the cut-off usually has to be well below the 300–500 Hz
    used for velocity alone (the paper's "rather aggressive filtering", Section 5.1).
    """
    position, velocity, acceleration, jerk = smooth_with_derivatives(
        position_m, sample_time_s, cutoff_Hz, 3
    )
    return Motion(position, velocity, acceleration, jerk)


def measured_force(
    force_N: FloatArray, sample_time_s: float, cutoff_Hz: float
) -> tuple[FloatArray, FloatArray]:
    """Smoothed force and its exact rate (F, Ḟ) for the inverse model (Gaussian, zero phase)."""
    force, rate = smooth_with_derivatives(force_N, sample_time_s, cutoff_Hz, 1)
    return force, rate
