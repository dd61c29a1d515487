"""Forward linear plant model of Figure 3 (eq. 16, 18–19, 21–25).

The signal path, sample by sample at ``T_s``::

    w ─ D(z) ─ V(z) ─ calibration table ─ × r(c₁F) ─┐
                                                     ├─ A(z) ─ u
    F ─ force gain (eq. 21) ─ × 1/ω₂² ──────────(−)──┘

* ``D(z) = z^{-T_d}`` is the valve dead time (eq. 24–25),
* ``V(z)`` the pole-mapped valve (eq. 23) acting on the drive in volts, so that its
  output is the spool position expressed as the steady-state drive it corresponds to,
* the calibration table converts that to the zero-load steady-state velocity ``x_v``
  (eq. 13, or the measured look-up table of Section 3.3),
* ``r(c₁F)`` is the load factor of eq. 18–19,
* ``A(z)`` the pole-mapped actuator (eq. 22) with ζ₂ = ζ₂₁|U| + ζ₂₀ at the operating
  velocity (eq. 15).

The force path. Eq. 16 is ``u = (ω₂² x_v − (s + 2ζ₂ω₂)/M · f) / (s² + 2ζ₂ω₂ s + ω₂²)``:
both inputs share the actuator denominator. ``A(z)`` is the discrete image of
``ω₂²/(s² + 2ζ₂ω₂ s + ω₂²)`` with unity DC gain, so the force term is written as
``A(z)[(1/ω₂²)·(s + 2ζ₂ω₂)/M · f]`` with the numerator discretised by Euler (eq. 21).
Both inputs then pass through the *same* ``A(z)``, which is what the block diagram shows
and what keeps the model a single second-order filter (one :func:`scipy.signal.lfilter`
pass). The measured force ``F`` itself (not ``c₁F``) drives the force path: ``c₁`` only
scales the static load seen by ``r`` (eq. 19), as in Figure 3.
"""

from __future__ import annotations

import math

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.model.discrete import delay_samples, force_gain, pole_mapped
from hrt_gui.model.linear import force_factor
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray


def _as_signal(name: str, values: object, n: int | None = None) -> FloatArray:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 1 or array.size < 1:
        raise InputError(f"{name} must be a non-empty one-dimensional array")
    if n is not None and array.size != n:
        raise InputError(f"{name} has {array.size} samples, expected {n}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name} contains non-finite values")
    return array


def _check_sample_time(sample_time_s: float) -> float:
    ts = float(sample_time_s)
    if not (np.isfinite(ts) and ts > 0):
        raise InputError(f"sample time must be positive, got {sample_time_s!r}")
    return ts


def valve_output(
    model: PlantModel,
    drive_V: FloatArray,
    sample_time_s: float,
    *,
    initial_drive_V: float | None = None,
    spool_rate_V_s: float = math.inf,
) -> FloatArray:
    """Drive through ``D(z)`` and ``V(z)`` (eq. 23–25), in steady state at the initial drive.

    Returns the spool position expressed in drive volts (unity steady-state gain). With a
    finite ``spool_rate_V_s`` (the pilot-flow limit,
    :attr:`~hrt_gui.model.plant_model.PlantModel.spool_rate_per_s` times the drive full
    scale) the output moves at most that fast: each sample's step of ``V(z)`` is clipped,
    as the model-based method's forecast plant does
    (:mod:`hrt_gui.learning.model_based.coupled_linear`).
    """
    ts = _check_sample_time(sample_time_s)
    drive = _as_signal("drive_V", drive_V)
    w0 = float(drive[0] if initial_drive_V is None else initial_drive_V)
    td = delay_samples(model.delay, ts)
    delayed = np.empty_like(drive)
    # D(z): the drive before t = 0 is the initial drive (steady state), eq. 24.
    delayed[: min(td, drive.size)] = w0
    delayed[td:] = drive[: max(drive.size - td, 0)]
    valve = pole_mapped(model.omega1, model.zeta1, ts)
    if not math.isfinite(spool_rate_V_s):
        return valve.filter(delayed, initial_value=w0)
    # A sample loop: the clip is a nonlinearity inside the recursion, no lfilter pass.
    max_step = float(spool_rate_V_s) * ts
    out = np.empty_like(delayed)
    x1 = x2 = w0
    for i, w in enumerate(delayed):
        x = valve.b * w - valve.a1 * x1 - valve.a2 * x2
        x = min(max(x, x1 - max_step), x1 + max_step)
        out[i] = x
        x2, x1 = x1, x
    return out


def simulate_linear(
    model: PlantModel,
    drive_V: FloatArray,
    force_N: FloatArray,
    sample_time_s: float,
    operating_velocity_m_s: float,
    *,
    c1: float | None = None,
    initial_drive_V: float | None = None,
    spool_rate_V_s: float = math.inf,
) -> FloatArray:
    """Velocity response (m/s) of the linear plant model of Figure 3.

    Parameters
    ----------
    model
        Identified plant model (valve, actuator, calibration table, machine areas).
    drive_V
        Drive signal, V, sampled at ``sample_time_s``.
    force_N
        Specimen force, N, same samples (positive resists the motion).
    sample_time_s
        Sample interval ``T_s``, s.
    operating_velocity_m_s
        Velocity at which ζ₂ is evaluated (eq. 15) and, when ``c1`` is None, c₁.
    c1
        Load influence factor of eq. 19; default ``model.c1_at(operating_velocity_m_s)``.
    initial_drive_V
        Drive before the record starts; default ``drive_V[0]``. The model starts in
        steady state at this drive and the initial force.
    spool_rate_V_s
        Largest rate of the valve's output in drive volts per second (:func:`valve_output`);
        default none, as in the paper's eq. 4.

    Returns
    -------
    numpy.ndarray
        Velocity, m/s, one value per sample.
    """
    ts = _check_sample_time(sample_time_s)
    drive = _as_signal("drive_V", drive_V)
    force = _as_signal("force_N", force_N, drive.size)
    c1_value = model.c1_at(operating_velocity_m_s) if c1 is None else float(c1)
    machine = model.machine
    zeta2 = model.zeta2(operating_velocity_m_s)

    spool_V = valve_output(
        model, drive, ts, initial_drive_V=initial_drive_V, spool_rate_V_s=spool_rate_V_s
    )
    # Calibration table and load factor r(c₁F), eq. 13, 18–19.
    xv = model.calibration.velocity(spool_V)
    xv *= force_factor(force, c1_value, machine.area, machine.pressure_drop)
    # Force path of eq. 16 over the same denominator, numerator by Euler (eq. 21).
    xv -= force_gain(force, zeta2, model.omega2, machine.M, ts) / model.omega2**2
    # A(z), eq. 22; its input is constant before t = 0, so it starts in steady state.
    w0 = float(drive[0] if initial_drive_V is None else initial_drive_V)
    steady_input = float(
        model.calibration.velocity(w0)
        * force_factor(force[0], c1_value, machine.area, machine.pressure_drop)
        - 2.0 * zeta2 * force[0] / (machine.M * model.omega2)
    )
    return pole_mapped(model.omega2, zeta2, ts).filter(xv, initial_value=steady_input)
