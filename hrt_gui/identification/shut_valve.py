"""Step 3 of Section 4.3: actuator eigenfrequency and damping from a shut-valve test.

"Accelerate the piston and shut the valve when the cylinder is in mid-position. The
resulting oscillations can be used to adjust ω₂ and ζ₂₀." With the spool closed the
valve passes no flow, ``x_v = 0`` and ``C_p = 0`` (eq. 12), so eq. 16 reduces to the free
response of ``s² + 2ζ₂₀ω₂ s + ω₂²``: the moving mass rings on the oil columns,

    v(τ) = e^{−ζω τ} (a cos ω_d τ + b sin ω_d τ) + c,   ω_d = ω sqrt(1 − ζ²),

which is fitted by nonlinear least squares (:func:`scipy.optimize.least_squares`, with
the analytic Jacobian) to the measured velocity (or position) from the instant the
spool has closed. Uncertainties come from the Jacobian, inflated for the correlation
of the residuals of filtered LVDT data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from hrt_gui.errors import InputError, RecordContentError
from hrt_gui.identification._records import initial_drive, measured_velocity, record_name
from hrt_gui.identification.results import (
    FitResult,
    RecordFit,
    jacobian_uncertainties,
    residual_correlation_length,
)
from hrt_gui.model.linear_plant import valve_output
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray, Record
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report

#: The spool counts as closed once the modelled spool stays within this fraction of
#: its opening before the shut instant.
CLOSED_FRACTION = 0.01


@dataclass(frozen=True)
class ShutValveFit(FitResult):
    """Result of :func:`fit_shut_valve`.

    Attributes
    ----------
    omega2, zeta20
        Fitted actuator eigenfrequency (rad/s) and closed-valve damping.
    shut_time_s
        Instant the valve was commanded shut (or, from the motion, began to close).
    shut_detected_from
        ``"drive"``, ``"motion"`` or ``"given"``.
    fit_window_s
        (start, end) of the fitted free oscillation, s.
    """

    omega2: float = math.nan
    zeta20: float = math.nan
    shut_time_s: float = math.nan
    shut_detected_from: str = ""
    fit_window_s: tuple[float, float] = (math.nan, math.nan)


def damped_oscillation(
    tau_s: FloatArray, omega: float, zeta: float, a: float, b: float, c: float
) -> FloatArray:
    """Free response of eq. 16 with x_v = 0: ``e^{−ζωτ}(a cos ω_d τ + b sin ω_d τ) + c``.

    ``ω_d = ω sqrt(1 − ζ²)`` is the damped frequency.
    """
    wd = omega * math.sqrt(max(1.0 - zeta * zeta, 1e-12))
    env = np.exp(-zeta * omega * tau_s)
    return env * (a * np.cos(wd * tau_s) + b * np.sin(wd * tau_s)) + c


def _oscillation_jacobian(tau: FloatArray, p: FloatArray) -> FloatArray:
    omega, zeta, a, b, _ = p
    root = math.sqrt(max(1.0 - zeta * zeta, 1e-12))
    wd = omega * root
    env = np.exp(-zeta * omega * tau)
    cos, sin = np.cos(wd * tau), np.sin(wd * tau)
    osc = a * cos + b * sin
    dosc_dwd = tau * (-a * sin + b * cos)
    d_omega = env * (-zeta * tau * osc + root * dosc_dwd)
    d_zeta = env * (-omega * tau * osc + (-omega * zeta / root) * dosc_dwd)
    return np.column_stack((d_omega, d_zeta, env * cos, env * sin, np.ones_like(tau)))


def find_shut_instant(record: Record, source: str, min_after_s: float = 0.0) -> tuple[int, str]:
    """Sample index at which the valve is shut, and how it was found.

    From the drive: the last jump of the drive onto a final level near zero (within
    10 % of its peak), held to the end of the record. From the motion, if the drive
    does not show it: the first instant after the velocity peak at which the trend of
    the velocity has fallen to half its peak.

    Raises
    ------
    RecordContentError
        If neither the drive nor the motion shows a shut instant, or the record ends
        less than ``min_after_s`` after it.
    """
    drive = record.drive_V
    peak = float(np.max(np.abs(drive)))
    final = float(drive[-1])
    index: int | None = None
    how = "drive"
    if peak > 0 and abs(final) <= 0.1 * peak:
        tol = max(0.02 * peak, 1e-6)
        off = np.flatnonzero(np.abs(drive - final) > tol)
        if off.size and off[-1] + 1 < drive.size:
            index = int(off[-1]) + 1
    if index is None:
        how = "motion"
        velocity = measured_velocity(record, 100.0)
        vmax_i = int(np.argmax(np.abs(velocity)))
        vmax = abs(float(velocity[vmax_i]))
        below = np.flatnonzero(np.abs(velocity[vmax_i:]) < 0.5 * vmax)
        if vmax <= 0 or below.size == 0:
            raise RecordContentError(
                "no shut instant: the drive never returns to zero and the velocity"
                " never drops after its peak",
                source,
            )
        index = vmax_i + int(below[0])
    remaining = record.time_s[-1] - record.time_s[index]
    if remaining < min_after_s:
        raise RecordContentError(
            f"no shut-valve oscillation: the record ends {remaining * 1e3:.3g} ms after the"
            f" shut instant at {record.time_s[index]:.6g} s (need {min_after_s * 1e3:.3g} ms)",
            source,
        )
    return index, how


def fit_shut_valve(
    record: Record,
    model: PlantModel,
    *,
    shut_time_s: float | None = None,
    fit_start_s: float | None = None,
    periods: float = 15.0,
    signal: str = "velocity",
    velocity_cutoff_Hz: float = 500.0,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> ShutValveFit:
    """Fit ω₂ and ζ₂₀ to the free oscillation after the valve shuts.

    Parameters
    ----------
    record
        A run that accelerates the piston and then shuts the valve (drive back to its
        null), ideally near mid-stroke.
    model
        Current model: its valve (ω₁, ζ₁, delay) decides when the spool has closed,
        and its ω₂, ζ₂₀ start the fit.
    shut_time_s
        Override the automatically found shut instant, s.
    fit_start_s
        Override the start of the fitted free oscillation, s.
    periods
        Length of the fit window in oscillation periods (cut at the record end).
    signal
        ``"velocity"`` (from the LVDT, zero-phase filtered) or ``"position"``.
    velocity_cutoff_Hz
        Cut-off of the velocity filter.
    progress, cancel
        Progress callback and cancel token.

    Raises
    ------
    RecordContentError
        No shut instant, no motion before it, or too short a record after it.
    """
    if signal not in ("velocity", "position"):
        raise InputError(f"signal must be 'velocity' or 'position', got {signal!r}")
    name = record_name(record, None, "shut-valve")
    check(cancel)
    report(progress, 0.0, "finding the shut instant")
    dt = record.dt_s
    period0 = 2.0 * math.pi / model.omega2
    if shut_time_s is not None:
        shut = int(np.clip(np.searchsorted(record.time_s, shut_time_s), 0, record.n_samples - 1))
        how = "given"
    else:
        shut, how = find_shut_instant(record, name, min_after_s=3.0 * period0)
    velocity = measured_velocity(record, velocity_cutoff_Hz)
    before = velocity[max(0, shut - round(period0 / dt)) : shut + 1]
    if np.max(np.abs(before)) < 1e-3 * max(1.0, float(np.max(np.abs(velocity)))) or (
        np.max(np.abs(velocity)) < 1e-3
    ):
        raise RecordContentError("no motion before the shut instant: nothing to oscillate", name)
    if fit_start_s is not None:
        start = int(np.searchsorted(record.time_s, fit_start_s))
    else:
        start = _spool_closed_index(record, model, shut) + round(0.25 * period0 / dt)
    stop = min(record.n_samples, start + round(periods * period0 / dt))
    n_min = max(8, round(2.0 * period0 / dt))
    if stop - start < n_min:
        raise RecordContentError(
            f"no shut-valve oscillation: only {(stop - start) * dt * 1e3:.3g} ms of record after"
            f" the spool closes (need {n_min * dt * 1e3:.3g} ms)",
            name,
        )
    t = record.time_s[start:stop]
    tau = t - t[0]
    y = velocity[start:stop] if signal == "velocity" else record.position_m[start:stop]
    check(cancel)
    report(progress, 0.3, "fitting the free oscillation")
    p0 = _initial_guess(tau, y, model)
    scale = np.array([p0[0], 0.05, *np.full(3, max(float(np.std(y)), 1e-9))])
    fit = optimize.least_squares(
        lambda p: damped_oscillation(tau, *p) - y,
        p0,
        jac=lambda p: _oscillation_jacobian(tau, p),
        bounds=([0.2 * p0[0], 0.0, -np.inf, -np.inf, -np.inf], [5.0 * p0[0], 0.99, *[np.inf] * 3]),
        x_scale=scale,
        method="trf",
    )
    residual = fit.fun
    sigma = jacobian_uncertainties(fit.jac, residual, residual_correlation_length(residual))
    omega2, zeta20 = float(fit.x[0]), float(fit.x[1])
    response = damped_oscillation(tau, *fit.x)
    report(progress, 1.0, "shut-valve oscillation fitted")
    segment = RecordFit(name, t, y, response)
    return ShutValveFit(
        step="shut_valve",
        parameters={"omega2": omega2, "zeta20": zeta20},
        uncertainties={"omega2": float(sigma[0]), "zeta20": float(sigma[1])},
        fit_percent=segment.fit_percent,
        segments=(segment,),
        source=name,
        details={
            "signal": signal,
            "shut_time_s": float(record.time_s[shut]),
            "shut_detected_from": how,
            "fit_window_s": [float(t[0]), float(t[-1])],
            "mean_position_m": float(np.mean(record.position_m[start:stop])),
            "amplitude": float(math.hypot(fit.x[2], fit.x[3])),
            "offset": float(fit.x[4]),
        },
        omega2=omega2,
        zeta20=zeta20,
        shut_time_s=float(record.time_s[shut]),
        shut_detected_from=how,
        fit_window_s=(float(t[0]), float(t[-1])),
    )


def _spool_closed_index(record: Record, model: PlantModel, shut: int) -> int:
    """First sample after ``shut`` from which the modelled spool stays closed."""
    w0 = initial_drive(record, model.calibration, measured_velocity(record))
    spool = valve_output(model, record.drive_V, record.dt_s, initial_drive_V=w0)
    opening = float(np.max(np.abs(spool[: shut + 1]))) if shut > 0 else 0.0
    final = float(record.drive_V[-1])
    if opening <= 0:
        return shut
    open_after = np.flatnonzero(np.abs(spool[shut:] - final) > CLOSED_FRACTION * opening)
    return shut + (int(open_after[-1]) + 1 if open_after.size else 0)


def _initial_guess(tau: FloatArray, y: FloatArray, model: PlantModel) -> FloatArray:
    """ω from the spectrum's peak, ζ from the decay of the peaks, a, b, c by linear LSQ.

    The spectral peak (zero-padded FFT of the detrended window, searched between 0.3
    and 3 times the model's ω₂) is robust against the noise and quantisation that make
    zero crossings of LVDT position unreliable.
    """
    n = tau.size
    dt = float(tau[1] - tau[0])
    centred = y - np.polyval(np.polyfit(tau, y, 1), tau)
    nfft = 1 << int(np.ceil(np.log2(8 * n)))
    spectrum = np.abs(np.fft.rfft(centred * np.hanning(n), nfft))
    omega_axis = 2.0 * np.pi * np.fft.rfftfreq(nfft, dt)
    band = (omega_axis > 0.3 * model.omega2) & (omega_axis < 3.0 * model.omega2)
    omega = float(omega_axis[band][np.argmax(spectrum[band])]) if np.any(band) else model.omega2
    zeta = max(model.zeta20, 0.01)
    first, last = centred[: n // 3], centred[-(n // 3) :]
    a1, a2 = float(np.max(np.abs(first))), float(np.max(np.abs(last)))
    if a1 > 0 and 0 < a2 < a1:
        span = float(tau[-(n // 6)] - tau[n // 6])
        if span > 0:
            zeta = float(np.clip(math.log(a1 / a2) / (omega * span), 0.001, 0.9))
    wd = omega * math.sqrt(1.0 - zeta * zeta)
    env = np.exp(-zeta * omega * tau)
    basis = np.column_stack((env * np.cos(wd * tau), env * np.sin(wd * tau), np.ones_like(tau)))
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return np.array([omega, zeta, *coef])
