"""Nonlinear forward model of the actuator (Section 3.1 and 5.1, eq. 1–4, 29–31).

State ``(P1, P2, Y, U, X, Ẋ)``: chamber pressures, piston position and velocity, the
normalised spool position and its rate. Inputs: the drive ``W`` (V) and the specimen
force ``F`` (N), both sampled at ``T_s`` and linearly interpolated in between (a
measured or computed force is known only at its samples; linear interpolation keeps the
right-hand side continuous, so the fixed-step integrator keeps its order apart from the
kinks at the samples). Before the first sample both inputs hold their first value.

Equations (``X`` normalised, ``Kv`` at ``X = 1``, ``Ps`` from eq. 31):

* flows, eq. 3 for ``X >= 0`` (supply → chamber 1, chamber 2 → return) and the mirrored
  paths for ``X < 0`` (chamber 1 → return, supply → chamber 2)::

      X >= 0:  Q1 = Kv X √(Ps − P1),   Q2 = Kv X √(P2 − Pr)
      X <  0:  Q1 = Kv X √(P1 − Pr),   Q2 = Kv X √(Ps − P2)

  with a sign-preserving root (reverse flow when a pressure difference changes sign,
  e.g. ``P1 > Ps`` during a hard impact). Within ±``LAMINAR_PA`` (1 bar) of zero the
  root is replaced by the odd cubic that meets it with equal value and slope (a
  laminar-like transition): the pure root has an infinite derivative at zero, which
  would make any integrator's step collapse at each sign change; the flow changed by
  the blend is below ``0.25·Kv·|X|·√(1 bar)`` and only while the difference is < 1 bar;
* chamber pressures, eq. 29a–b with ``V1 = V10 + A1 Y``, ``V2 = V20 − A2 Y`` (eq. 30);
* piston, eq. 29c: ``M U̇ = P1 A1 − P2 A2 − F``;
* spool, eq. 4: ``Ẍ = ω₁² (W(t − δ)/W_fs − X) − 2ζ₁ω₁ Ẋ``.

No cavitation or end-stop model: pressures may leave [0, Ps] if the inputs demand it.

Integrator, chosen by measurement (``benchmarks/bench_model.py`` re-measures the same
case): a 70 ms test logged at 10 kHz on the reference machine (start at Y = −0.19 m,
2.5 V drive step at 2 ms → ≈5 m/s, a 50 kN force plateau from 43 to 46.7 ms); error =
max |U − U_ref| over the record against ``solve_ivp(Radau, rtol=1e-10)`` on the same
right-hand side (:func:`make_rhs`), whose own accuracy floor is ≈7e-10 m/s. Times on the
development machine (2 cores), numba-compiled, including the Python wrapper:

=========================  ========  =============  ==========
integrator                 step      max |ΔU| m/s   time
=========================  ========  =============  ==========
RK4                        5 µs      6.7e-10        2.4 ms
RK4                        10 µs     3.1e-9         1.2 ms
RK4                        20 µs     4.8e-8         0.63 ms
RK4                        50 µs     1.9e-6         0.28 ms
RK4                        100 µs    3.1e-5         0.15 ms
semi-implicit Euler        2 µs      1.9e-3         2.9 ms
semi-implicit Euler        10 µs     9.3e-3         0.63 ms
semi-implicit Euler        100 µs    9.2e-2         0.11 ms
solve_ivp LSODA rtol 1e-6  adaptive  1.7e-5         8.8 ms
=========================  ========  =============  ==========

Classical RK4 at a fixed step that divides the logging interval wins by orders of
magnitude: the fastest dynamics (valve ω₁ = 880 rad/s, actuator ω₂ ≈ 1400 rad/s, the
pressure-sum mode up to ~10⁴ s⁻¹) are not stiff at these steps, so an implicit method
buys nothing, and RK4's fourth order reaches 1e-6 m/s with ~1/1000 of the work the
first-order semi-implicit (symplectic) Euler scheme would need for the same error. The
default step, 20 µs, keeps the error ~300× below LSODA's at rtol 1e-6 and still leaves
RK4's stability limit (≈ 2.8/|λ|, |λ| ≲ 10⁴ s⁻¹ here) five times away.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hrt_gui._jit import njit
from hrt_gui.errors import InputError
from hrt_gui.model.parameters import MachineParameters
from hrt_gui.record import FloatArray

#: Half-width (Pa) of the laminar transition of the sign-preserving orifice root.
LAMINAR_PA = 1.0e5

#: Default internal step (s) of the fixed-step integrator (see the module docstring).
DEFAULT_INTERNAL_STEP_S = 20e-6

#: Smallest chamber volume, as a fraction of the mid-stroke volume, that a result may reach.
MIN_VOLUME_FRACTION = 0.02

#: Integrator names accepted by :func:`simulate_nonlinear`.
METHODS = ("rk4", "semi-implicit-euler")


@dataclass(frozen=True)
class NonlinearResponse:
    """Sampled response of the nonlinear model (SI units; spool normalised to [-1, 1])."""

    time_s: FloatArray
    P1_Pa: FloatArray
    P2_Pa: FloatArray
    position_m: FloatArray
    velocity_m_s: FloatArray
    spool: FloatArray
    acceleration_m_s2: FloatArray


def parameter_vector(params: MachineParameters) -> FloatArray:
    """Machine parameters in the order the compiled kernels expect."""
    return np.array(
        [
            params.A1,
            params.A2,
            params.M,
            params.B,
            params.V10,
            params.V20,
            params.Ps0,
            params.Pr,
            params.cl,
            params.d_acc,
            params.Kv,
            params.omega1,
            params.zeta1,
        ]
    )


@njit
def signed_root(difference: float) -> float:
    """Sign-preserving square root with a C¹ laminar blend within ±LAMINAR_PA (eq. 3)."""
    d0 = 1.0e5  # LAMINAR_PA (numba needs the literal)
    if difference >= d0:
        return math.sqrt(difference)
    if difference <= -d0:
        return -math.sqrt(-difference)
    ratio = difference / d0
    # f(d) = (d/√d0)(5/4 − (d/d0)²/4): odd, f(±d0) = ±√d0, f'(±d0) = 1/(2√d0).
    return difference / math.sqrt(d0) * (1.25 - 0.25 * ratio * ratio)


@njit
def orifice_roots(
    opening_positive: bool, P1: float, P2: float, Ps: float, Pr: float
) -> tuple[float, float]:
    """Orifice roots ``(g1, g2)`` of the active flow path, eq. 3 (``X >= 0``) or its mirror.

    ``X >= 0``: supply → chamber 1 and chamber 2 → return; ``X < 0``: chamber 1 →
    return and supply → chamber 2. The flows are ``Q1 = Kv X g1``, ``Q2 = Kv X g2``.
    """
    if opening_positive:
        return signed_root(Ps - P1), signed_root(P2 - Pr)
    return signed_root(P1 - Pr), signed_root(Ps - P2)


@njit
def valve_flows(
    spool: float, P1: float, P2: float, Ps: float, Pr: float, Kv: float
) -> tuple[float, float]:
    """Orifice flows (Q1 into chamber 1, Q2 out of chamber 2), eq. 3 and its mirror."""
    g1, g2 = orifice_roots(spool >= 0.0, P1, P2, Ps, Pr)
    return Kv * spool * g1, Kv * spool * g2


@njit
def pressure_rates(
    A1: float,
    A2: float,
    B: float,
    V10: float,
    V20: float,
    cl: float,
    P1: float,
    P2: float,
    Y: float,
    U: float,
    Q1: float,
    Q2: float,
) -> tuple[float, float]:
    """Chamber pressure rates ``(Ṗ1, Ṗ2)``, eq. 29a–b, with the volumes of eq. 30.

    Scalar arguments on purpose: the compiled callers unpack their parameter vector
    element by element; reading the array in here (or unpacking a slice) measured
    30–60 % slower in the RK4 loop of :func:`_integrate`.
    """
    leak = cl * (P1 - P2)
    dP1 = B / (V10 + A1 * Y) * (Q1 - A1 * U - leak)  # eq. 29a, V1 = V10 + A1 Y
    dP2 = B / (V20 - A2 * Y) * (A2 * U + leak - Q2)  # eq. 29b, V2 = V20 - A2 Y
    return dP1, dP2


@njit
def _sample(values: FloatArray, index: float) -> float:
    """Linear interpolation at a fractional sample index, ends held."""
    n = values.size
    if index <= 0.0:
        return values[0]
    if index >= n - 1:
        return values[n - 1]
    i = int(index)
    frac = index - i
    return values[i] + frac * (values[i + 1] - values[i])


@njit
def rhs(
    t: float,
    P1: float,
    P2: float,
    Y: float,
    U: float,
    X: float,
    Xdot: float,
    p: FloatArray,
    drive_norm: FloatArray,
    force: FloatArray,
    ts: float,
    delay: float,
) -> tuple[float, float, float, float, float, float]:
    """Time derivatives of the state (eq. 4, 29–31); ``drive_norm`` is W / W_fs."""
    A1, A2, M, B, V10, V20, Ps0, Pr, cl, d_acc, Kv, w1, z1 = (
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
        p[11],
        p[12],
    )
    Q1, Q2 = valve_flows(X, P1, P2, Ps0 - d_acc * Y, Pr, Kv)  # eq. 3, 31
    dP1, dP2 = pressure_rates(A1, A2, B, V10, V20, cl, P1, P2, Y, U, Q1, Q2)  # eq. 29a-b, 30
    dU = (P1 * A1 - P2 * A2 - _sample(force, t / ts)) / M  # eq. 29c
    w = _sample(drive_norm, (t - delay) / ts)
    dXdot = w1 * w1 * (w - X) - 2.0 * z1 * w1 * Xdot  # eq. 4
    return dP1, dP2, U, dU, Xdot, dXdot


@njit
def _integrate(
    p: FloatArray,
    drive_norm: FloatArray,
    force: FloatArray,
    ts: float,
    delay: float,
    n_sub: int,
    state0: FloatArray,
    method: int,
) -> FloatArray:
    """Fixed-step integration, logging the state at every sample (row k at t = k·T_s)."""
    n = drive_norm.size
    out = np.empty((n, 6))
    s0, s1, s2, s3, s4, s5 = state0[0], state0[1], state0[2], state0[3], state0[4], state0[5]
    h = ts / n_sub
    for k in range(n):
        out[k, 0] = s0
        out[k, 1] = s1
        out[k, 2] = s2
        out[k, 3] = s3
        out[k, 4] = s4
        out[k, 5] = s5
        if k == n - 1:
            break
        for j in range(n_sub):
            t = k * ts + j * h
            if method == 0:  # classical RK4
                a0, a1, a2, a3, a4, a5 = rhs(
                    t, s0, s1, s2, s3, s4, s5, p, drive_norm, force, ts, delay
                )
                hh = 0.5 * h
                b0, b1, b2, b3, b4, b5 = rhs(
                    t + hh,
                    s0 + hh * a0,
                    s1 + hh * a1,
                    s2 + hh * a2,
                    s3 + hh * a3,
                    s4 + hh * a4,
                    s5 + hh * a5,
                    p,
                    drive_norm,
                    force,
                    ts,
                    delay,
                )
                c0, c1, c2, c3, c4, c5 = rhs(
                    t + hh,
                    s0 + hh * b0,
                    s1 + hh * b1,
                    s2 + hh * b2,
                    s3 + hh * b3,
                    s4 + hh * b4,
                    s5 + hh * b5,
                    p,
                    drive_norm,
                    force,
                    ts,
                    delay,
                )
                d0, d1, d2, d3, d4, d5 = rhs(
                    t + h,
                    s0 + h * c0,
                    s1 + h * c1,
                    s2 + h * c2,
                    s3 + h * c3,
                    s4 + h * c4,
                    s5 + h * c5,
                    p,
                    drive_norm,
                    force,
                    ts,
                    delay,
                )
                w6 = h / 6.0
                s0 += w6 * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
                s1 += w6 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
                s2 += w6 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
                s3 += w6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
                s4 += w6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
                s5 += w6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5)
            else:  # semi-implicit (symplectic) Euler: spool, then piston, then pressures
                a0, a1, a2, a3, a4, a5 = rhs(
                    t, s0, s1, s2, s3, s4, s5, p, drive_norm, force, ts, delay
                )
                s5 += h * a5
                s4 += h * s5
                s3 += h * a3
                s2 += h * s3
                a0, a1, a2, a3, a4, a5 = rhs(
                    t, s0, s1, s2, s3, s4, s5, p, drive_norm, force, ts, delay
                )
                s0 += h * a0
                s1 += h * a1
    return out


def initial_state(
    params: MachineParameters,
    drive_V: float,
    force_N: float,
    position_m: float = 0.0,
    velocity_m_s: float = 0.0,
) -> FloatArray:
    """Start state: spool at rest at the initial drive, pressures balancing the force.

    The pressures satisfy the force balance ``P1 A1 − P2 A2 = F`` (eq. 1 with U̇ = 0) and
    the symmetric-operation rule ``P1 + P2 = Ps + Pr`` of eq. 5 (exact for a symmetric
    actuator in steady motion, and a neutral choice at rest where the closed valve
    leaves the level undetermined).
    """
    Ps = params.Ps0 - params.d_acc * position_m
    total = Ps + params.Pr
    # Solve P1 A1 − P2 A2 = F, P1 + P2 = total.
    P1 = (force_N + params.A2 * total) / (params.A1 + params.A2)
    P2 = total - P1
    return np.array([P1, P2, position_m, velocity_m_s, drive_V / params.drive_full_scale, 0.0])


def _check_stroke(params: MachineParameters, position_m: FloatArray, ts: float) -> None:
    """Refuse a result whose chamber volume (eq. 30) nearly vanished or that diverged.

    The model has no end stops; below :data:`MIN_VOLUME_FRACTION` of the mid-stroke
    volume the oil stiffness (and so the integrator's stiffness) grows without bound and
    the result means nothing.
    """
    v_min = MIN_VOLUME_FRACTION * 0.5 * (params.V10 + params.V20)
    bad = ~np.isfinite(position_m)
    bad |= params.V10 + params.A1 * position_m <= v_min
    bad |= params.V20 - params.A2 * position_m <= v_min
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"the piston left the stroke (a chamber volume of eq. 30 reached zero) at"
            f" t = {k * ts:.6g} s; start nearer the other end or shorten the drive"
        )


def simulate_nonlinear(
    params: MachineParameters,
    drive_V: FloatArray,
    force_N: FloatArray,
    sample_time_s: float,
    *,
    initial_position_m: float = 0.0,
    initial_velocity_m_s: float = 0.0,
    internal_step_s: float | None = None,
    method: str = "rk4",
) -> NonlinearResponse:
    """Simulate the nonlinear actuator model (eq. 1–4, 29–31) for a drive and a force.

    Parameters
    ----------
    params
        Machine description.
    drive_V, force_N
        Drive (V) and specimen force (N, positive resists motion), sampled at
        ``sample_time_s``; linearly interpolated between samples.
    sample_time_s
        Sample (logging) interval, s; the response is returned at the same samples.
    initial_position_m, initial_velocity_m_s
        Piston start state; the spool starts at rest at ``drive_V[0]`` and the
        pressures as in :func:`initial_state`.
    internal_step_s
        Integrator step, s; rounded down to divide ``sample_time_s``. Default
        :data:`DEFAULT_INTERNAL_STEP_S`.
    method
        ``"rk4"`` (default) or ``"semi-implicit-euler"`` (kept for the measurements).

    Returns
    -------
    NonlinearResponse
    """
    ts = float(sample_time_s)
    if not (math.isfinite(ts) and ts > 0):
        raise InputError(f"sample time must be positive, got {sample_time_s!r}")
    drive = np.ascontiguousarray(drive_V, dtype=np.float64)
    force = np.ascontiguousarray(force_N, dtype=np.float64)
    if drive.ndim != 1 or drive.size < 1 or force.shape != drive.shape:
        raise InputError("drive and force must be one-dimensional arrays of equal length")
    if not (np.all(np.isfinite(drive)) and np.all(np.isfinite(force))):
        raise InputError("drive and force must be finite")
    if method not in METHODS:
        raise InputError(f"unknown integrator {method!r} (expected one of {', '.join(METHODS)})")
    step = DEFAULT_INTERNAL_STEP_S if internal_step_s is None else float(internal_step_s)
    if not (math.isfinite(step) and step > 0):
        raise InputError(f"internal step must be positive, got {internal_step_s!r}")
    n_sub = max(1, math.ceil(ts / step - 1e-9))
    state0 = initial_state(
        params, float(drive[0]), float(force[0]), initial_position_m, initial_velocity_m_s
    )
    p = parameter_vector(params)
    out = _integrate(
        p,
        drive / params.drive_full_scale,
        force,
        ts,
        float(params.delay),
        n_sub,
        state0,
        METHODS.index(method),
    )
    _check_stroke(params, out[:, 2], ts)
    P1, P2 = out[:, 0], out[:, 1]
    acceleration = (P1 * params.A1 - P2 * params.A2 - force) / params.M  # eq. 29c
    return NonlinearResponse(
        time_s=np.arange(drive.size) * ts,
        P1_Pa=P1.copy(),
        P2_Pa=P2.copy(),
        position_m=out[:, 2].copy(),
        velocity_m_s=out[:, 3].copy(),
        spool=out[:, 4].copy(),
        acceleration_m_s2=acceleration,
    )


def make_rhs(
    params: MachineParameters,
    drive_V: FloatArray,
    force_N: FloatArray,
    sample_time_s: float,
) -> Callable[[float, FloatArray], FloatArray]:
    """The same right-hand side as ``f(t, state)``, for :func:`scipy.integrate.solve_ivp`.

    Used by the tests and benchmarks so that reference integrators solve *the same
    equations* (state order ``P1, P2, Y, U, X, Ẋ``).
    """
    p = parameter_vector(params)
    drive = np.ascontiguousarray(drive_V, dtype=np.float64) / params.drive_full_scale
    force = np.ascontiguousarray(force_N, dtype=np.float64)
    ts, delay = float(sample_time_s), float(params.delay)

    def f(t: float, state: FloatArray) -> FloatArray:
        return np.array(
            rhs(
                t,
                state[0],
                state[1],
                state[2],
                state[3],
                state[4],
                state[5],
                p,
                drive,
                force,
                ts,
                delay,
            )
        )

    return f
