"""Linear inverse model of Figure 4 (eq. 26–28): the drive correction of the linear ILC.

The chain, for a demand velocity ``u_d``, a measured velocity ``u_m`` and the measured
force ``F``::

    Δw = L ⋆ mask · z^{+T_d} · V⁻¹(z) · 1/r(c₁F) · [cal⁻¹(A⁻¹(z) u_d) − cal⁻¹(A⁻¹(z) u_m)]

* ``A⁻¹(z)`` and ``V⁻¹(z)`` (eq. 26–27) are three-tap FIR filters, the exact inverses of
  the pole-mapped models of :mod:`hrt_gui.model.discrete`. Both velocities pass the
  actuator inverse and the inverse calibration table *separately* "in order to ensure the
  correct operating point for the nonlinear gain" (Section 4.2).
* ``1/r(c₁F)`` undoes the load factor of eq. 18–19.
* ``z^{+T_d}`` advances by the valve dead time (eq. 24–25), the non-causal step that lets
  the correction act before the impact.
* Outside the profiling window the correction is zero, then ``L = (1-p)/(1-pz⁻¹)``
  (eq. 28) is applied forwards and backwards so that it adds no phase lag.

Speed. Only the samples inside the window survive, so the chain is evaluated on the
window (plus the four samples of FIR history and the ``T_d`` of the advance) and ``L`` on
the window plus its decaying tails (until ``p^k`` is below 1e-17 relative, i.e. below
double precision), which gives the same numbers as the whole-record evaluation (a test
holds them equal). For long windows the chain runs as one compiled pass
(:func:`_fused_chain`) and ``L`` in place: built from numpy steps, the chain's
temporaries cost more than its arithmetic. The public building blocks
(:func:`inverse_actuator`, :func:`inverse_valve`, :func:`advance`,
:func:`lowpass_L_zero_phase`) are the readable form and the tests' reference.
"""

from __future__ import annotations

import math

import numpy as np

from hrt_gui._jit import njit
from hrt_gui.errors import InputError
from hrt_gui.model.discrete import SecondOrderDiscrete, delay_samples, pole_mapped, shift
from hrt_gui.model.linear import force_factor
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray

#: Relative size of the L filter's impulse response at which its tails are cut (below
#: double-precision resolution, so the cut is invisible in the result).
_TAIL_TOLERANCE = 1e-17


def _fir_inverse(model: SecondOrderDiscrete, values: FloatArray) -> FloatArray:
    """``(1 + a1 z⁻¹ + a2 z⁻²)/b`` applied to ``values``, constant before the first sample."""
    x = np.asarray(values, dtype=np.float64)
    out = x * (1.0 / model.b)
    n = x.size
    if n == 0:
        return out
    c1, c2 = model.a1 / model.b, model.a2 / model.b
    # In-place slice updates: two temporaries instead of the four of a plain expression.
    out[1:] += c1 * x[:-1]
    out[2:] += c2 * x[:-2]
    # History before the record: the first sample held (steady state maps to itself).
    out[0] += (c1 + c2) * x[0]
    if n > 1:
        out[1] += c2 * x[0]
    return out


def inverse_actuator(
    velocity_m_s: FloatArray, omega2_rad_s: float, zeta2: float, sample_time_s: float
) -> FloatArray:
    """Inverse actuator model ``A⁻¹(z)`` of eq. 26 applied to a velocity.

    Returns the zero-load steady-state velocity ``x_v`` (m/s) that the actuator model
    (eq. 22) turns into ``velocity_m_s``. The velocity is taken as constant before its
    first sample.
    """
    return _fir_inverse(pole_mapped(omega2_rad_s, zeta2, sample_time_s), velocity_m_s)


def inverse_valve(
    spool_V: FloatArray, omega1_rad_s: float, zeta1: float, sample_time_s: float
) -> FloatArray:
    """Inverse valve model ``V⁻¹(z)`` of eq. 27: the drive (V) that gives a spool signal (V)."""
    return _fir_inverse(pole_mapped(omega1_rad_s, zeta1, sample_time_s), spool_V)


def advance(values: FloatArray, samples: int) -> FloatArray:
    """Shift ``samples`` earlier (``z^{+T_d}``, the inverse of eq. 24), holding the last value."""
    return shift(values, -int(samples))


def _tail_length(p: float) -> int:
    """Samples after which ``p^k`` falls below :data:`_TAIL_TOLERANCE`."""
    if p <= 0.0:
        return 1
    return math.ceil(math.log(_TAIL_TOLERANCE) / math.log(p)) + 1


def lowpass_L_zero_phase(values: FloatArray, p: float = 0.7) -> FloatArray:
    """The low-pass ``L = (1-p)/(1-p z⁻¹)`` of eq. 28, run forwards then backwards.

    Forward-backward filtering cancels the phase ("phase compensated", Section 4.2) and
    squares the magnitude; DC gain stays 1. Both passes start from rest, which is exact
    for a correction that is zero outside its window.

    Parameters
    ----------
    values
        Signal to filter.
    p
        Pole, ``0 <= p < 1`` (the paper uses 0.7).
    """
    if not 0.0 <= p < 1.0:
        raise InputError(f"the pole p of L must satisfy 0 <= p < 1, got {p!r}")
    out = np.array(values, dtype=np.float64)  # a copy: filtered in place
    _forward_backward(out, float(p))
    return out


@njit
def _forward_backward(x: FloatArray, p: float) -> None:
    """``y[k] = (1-p) x[k] + p y[k-1]`` from rest, forwards then backwards, in place.

    The same recursion :func:`scipy.signal.lfilter` runs for ``b = [1-p], a = [1, -p]``
    (the tests compare with it); compiled in place, it avoids the reversed copies.
    """
    gain = 1.0 - p
    state = 0.0
    for k in range(x.size):
        state = gain * x[k] + p * state
        x[k] = state
    state = 0.0
    for k in range(x.size - 1, -1, -1):
        state = gain * x[k] + p * state
        x[k] = state


def _inverse_chain(
    model: PlantModel,
    demand: FloatArray,
    measured: FloatArray,
    force: FloatArray,
    ts: float,
    zeta2: float,
    c1: float,
) -> FloatArray:
    """Eq. 26–27 with the calibration inverse and 1/r, from the public building blocks.

    The readable form of the chain before advance and window; :func:`_fused_chain`
    computes the same in one compiled pass and the tests hold the two equal.
    """
    machine = model.machine
    correction = model.calibration.drive(inverse_actuator(demand, model.omega2, zeta2, ts))
    correction -= model.calibration.drive(inverse_actuator(measured, model.omega2, zeta2, ts))
    correction /= force_factor(force, c1, machine.area, machine.pressure_drop)
    return inverse_valve(correction, model.omega1, model.zeta1, ts)


@njit
def _fused_chain(
    demand: FloatArray,
    measured: FloatArray,
    force: FloatArray,
    actuator: FloatArray,
    valve: FloatArray,
    c1: float,
    stall_force: float,
    speeds: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    middle: FloatArray,
    out: FloatArray,
) -> None:
    """:func:`_inverse_chain` in one pass: A⁻¹ (eq. 26) on both velocities, the inverse
    table on both, the difference, ÷ r(c₁F) (eq. 18–19, 1 % floor as in
    :func:`force_factor`), V⁻¹ (eq. 27). ``actuator``/``valve`` hold ``(1/b, a1/b, a2/b)``.

    One pass with one output array, because as separate numpy steps the ten temporary
    arrays (and their page faults) cost more than the arithmetic. Inputs are taken as
    constant before the first sample, as in :func:`_fir_inverse`. The table lookup is
    written out twice: a scalar helper returning (drive, segment), unpacked into an array
    element, measured 25x slower with numba 0.68.
    """
    n = demand.size
    m = speeds.size
    kd = 0
    km = 0
    d1 = d2 = demand[0]
    m1 = m2 = measured[0]
    g1 = g2 = 0.0
    for i in range(n):
        d0 = demand[i]
        m0 = measured[i]
        xd = d0 * actuator[0] + actuator[1] * d1 + actuator[2] * d2
        xm = m0 * actuator[0] + actuator[1] * m1 + actuator[2] * m2
        d2, d1, m2, m1 = d1, d0, m1, m0
        while kd > 0 and xd < speeds[kd]:
            kd -= 1
        while kd < m - 2 and xd >= speeds[kd + 1]:
            kd += 1
        if xd == speeds[kd]:
            wd = middle[kd]
        else:
            slope = (lower[kd + 1] - upper[kd]) / (speeds[kd + 1] - speeds[kd])
            wd = upper[kd] + (xd - speeds[kd]) * slope
        while km > 0 and xm < speeds[km]:
            km -= 1
        while km < m - 2 and xm >= speeds[km + 1]:
            km += 1
        if xm == speeds[km]:
            wm = middle[km]
        else:
            slope = (lower[km + 1] - upper[km]) / (speeds[km + 1] - speeds[km])
            wm = upper[km] + (xm - speeds[km]) * slope
        ratio = 1.0 - c1 * force[i] / stall_force
        if ratio < 0.01:  # beyond stall (eq. 18): large but finite 1/r
            ratio = 0.01
        g0 = (wd - wm) / math.sqrt(ratio)
        if i == 0:
            g1 = g2 = g0
        out[i] = g0 * valve[0] + valve[1] * g1 + valve[2] * g2
        g2, g1 = g1, g0


def _fir_coefficients(model: SecondOrderDiscrete) -> FloatArray:
    return np.array([1.0 / model.b, model.a1 / model.b, model.a2 / model.b])


def linear_inverse_correction(
    model: PlantModel,
    demand_velocity_m_s: FloatArray,
    measured_velocity_m_s: FloatArray,
    force_N: FloatArray,
    sample_time_s: float,
    operating_velocity_m_s: float,
    window_mask: FloatArray,
    *,
    c1: float | None = None,
    p: float = 0.7,
) -> FloatArray:
    """Drive correction (V) of the linear inverse model, Figure 4 / eq. 26–28.

    Parameters
    ----------
    model
        Identified plant model.
    demand_velocity_m_s, measured_velocity_m_s, force_N
        Demand and measured velocity (m/s) and measured force (N) of the previous test,
        sampled at ``sample_time_s``.
    sample_time_s
        Sample interval ``T_s``, s.
    operating_velocity_m_s
        Velocity for ζ₂ (eq. 15) and, when ``c1`` is None, for ``model.c1_at``.
    window_mask
        Boolean profiling window; the correction is zero outside it (before ``L``).
    c1
        Load influence factor (eq. 19); default ``model.c1_at(operating_velocity_m_s)``.
    p
        Pole of the zero-phase low-pass ``L`` (eq. 28).

    Returns
    -------
    numpy.ndarray
        The correction to add to the previous drive, V.
    """
    ts = float(sample_time_s)
    if not (math.isfinite(ts) and ts > 0):
        raise InputError(f"sample time must be positive, got {sample_time_s!r}")
    demand = np.asarray(demand_velocity_m_s, dtype=np.float64)
    measured = np.asarray(measured_velocity_m_s, dtype=np.float64)
    force = np.asarray(force_N, dtype=np.float64)
    mask = np.asarray(window_mask, dtype=bool)
    n = demand.size
    if not (measured.shape == force.shape == mask.shape == (n,)) or n == 0:
        raise InputError("demand, measured velocity, force and window must have equal lengths")
    if not 0.0 <= p < 1.0:
        raise InputError(f"the pole p of L must satisfy 0 <= p < 1, got {p!r}")
    c1_value = model.c1_at(operating_velocity_m_s) if c1 is None else float(c1)
    zeta2 = model.zeta2(operating_velocity_m_s)
    td = delay_samples(model.delay, ts)

    inside = np.flatnonzero(mask)
    if inside.size == 0:
        return np.zeros(n)
    lo, hi = int(inside[0]), int(inside[-1])
    width = hi - lo + 1
    # Samples of the un-advanced correction that the window needs: [lo+T_d, hi+T_d]
    # (clipped to the record; the advance holds the last value), each needing four
    # samples of FIR history (two for A⁻¹, two for V⁻¹).
    start = max(0, min(lo + td, n - 1) - 4)
    stop = min(n, hi + td + 1)
    pre = np.empty(stop - start)
    _fused_chain(
        np.ascontiguousarray(demand[start:stop]),
        np.ascontiguousarray(measured[start:stop]),
        np.ascontiguousarray(force[start:stop]),
        _fir_coefficients(pole_mapped(model.omega2, zeta2, ts)),
        _fir_coefficients(pole_mapped(model.omega1, model.zeta1, ts)),
        c1_value,
        model.machine.area * model.machine.pressure_drop,
        *model.calibration._inverse_knots(),
        pre,
    )
    # Advance by T_d (eq. 24 inverted): segment[i - lo] = pre[min(i + T_d, n - 1)].
    first = lo + td - start
    available = max(0, min(hi, n - 1 - td) - lo + 1)
    if available == width:
        segment = pre[first : first + width]
    else:
        segment = np.empty(width)
        segment[:available] = pre[first : first + available]
        segment[available:] = pre[n - 1 - start]
    if inside.size != width:  # a window with gaps: zero the samples outside it
        segment = segment * mask[lo : hi + 1]
    # L forward-backward (eq. 28) over the window and its decaying tails.
    tail = _tail_length(p)
    a, b = max(0, lo - tail), min(n, hi + 1 + tail)
    out = np.zeros(n)
    out[lo : hi + 1] = segment
    _forward_backward(out[a:b], p)  # in place on the view
    return out
