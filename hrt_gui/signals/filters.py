"""Velocity estimation and smoothing filters (Section 2 and 4.2 of the paper).

Velocity is derived from LVDT position by differentiation followed by a zero-phase
4th-order Butterworth low-pass (the paper uses 300–500 Hz, 500 Hz by default). "Zero
phase" means forward-backward filtering (:func:`scipy.signal.sosfiltfilt`, the paper's
ref. 11): a 4th-order design run forwards and backwards, so the phase cancels and the
magnitude is squared (-6 dB at the cut-off).
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from hrt_gui.errors import InputError
from hrt_gui.record import FloatArray

DEFAULT_VELOCITY_CUTOFF_HZ = 500.0


def _lowpass_sos(cutoff_Hz: float, sample_rate_Hz: float, order: int = 4) -> FloatArray:
    nyquist = 0.5 * sample_rate_Hz
    if not 0.0 < cutoff_Hz < nyquist:
        raise InputError(
            f"cut-off {cutoff_Hz:g} Hz must lie between 0 and the Nyquist frequency {nyquist:g} Hz"
        )
    return signal.butter(order, cutoff_Hz / nyquist, btype="low", output="sos")


def zero_phase_lowpass(
    values: FloatArray, sample_rate_Hz: float, cutoff_Hz: float, order: int = 4
) -> FloatArray:
    """Zero-phase Butterworth low-pass of ``values`` (forward-backward).

    Parameters
    ----------
    values
        Signal samples.
    sample_rate_Hz
        Sample rate, Hz.
    cutoff_Hz
        -3 dB frequency of the single-pass design, Hz.
    order
        Order of the single-pass Butterworth design.
    """
    values = np.asarray(values, dtype=np.float64)
    sos = _lowpass_sos(cutoff_Hz, sample_rate_Hz, order)
    padlen = min(values.size - 1, 3 * (2 * sos.shape[0] + 1) * 4)
    return signal.sosfiltfilt(sos, values, padlen=padlen, padtype="odd")


def derivative(values: FloatArray, sample_rate_Hz: float) -> FloatArray:
    """Central-difference time derivative (one-sided at the ends), units per second."""
    return np.gradient(np.asarray(values, dtype=np.float64), 1.0 / sample_rate_Hz)


def velocity_from_position(
    position_m: FloatArray,
    sample_rate_Hz: float,
    cutoff_Hz: float = DEFAULT_VELOCITY_CUTOFF_HZ,
) -> FloatArray:
    """Velocity (m/s) from LVDT position (m): derivative, then zero-phase Butterworth.

    Differentiation and linear filtering commute, so filtering the derivative equals
    differentiating the filtered position.
    """
    return zero_phase_lowpass(derivative(position_m, sample_rate_Hz), sample_rate_Hz, cutoff_Hz)


def complementary_velocity(
    position_m: FloatArray,
    acceleration_m_s2: FloatArray,
    sample_rate_Hz: float,
    crossover_Hz: float = 100.0,
) -> FloatArray:
    """Velocity from position and acceleration by a zero-phase complementary filter.

    Below ``crossover_Hz`` the velocity follows the differentiated position, above it
    the integrated acceleration (paper refs. 12–13). With ``H`` a zero-phase low-pass,
    ``v = H[dY/dt] + (1 - H)[∫a dt]``; both branches sum to the identity, so a consistent
    pair of signals passes unchanged, while the LVDT's high-frequency noise and the
    accelerometer's drift are each suppressed where the other sensor is better.
    """
    dt = 1.0 / sample_rate_Hz
    acceleration = np.asarray(acceleration_m_s2, dtype=np.float64)
    from_position = derivative(position_m, sample_rate_Hz)
    integrated = np.concatenate(
        ([0.0], np.cumsum(0.5 * (acceleration[1:] + acceleration[:-1])) * dt)
    )
    # Anchor the integral to the position-derived velocity at the start: only the
    # high-passed part of it is used, so the constant does not matter for the result
    # but keeps the filter's edge transients small.
    integrated += from_position[: min(20, from_position.size)].mean()
    low = zero_phase_lowpass(from_position, sample_rate_Hz, crossover_Hz, order=2)
    integrated_low = zero_phase_lowpass(integrated, sample_rate_Hz, crossover_Hz, order=2)
    return low + integrated - integrated_low


def smooth_derivatives(
    values: FloatArray, sample_rate_Hz: float, cutoff_Hz: float, n_derivatives: int = 1
) -> list[FloatArray]:
    """Zero-phase smoothed signal and its first ``n_derivatives`` time derivatives.

    The nonlinear inverse model (eq. 33) needs U, dU/dt, d²U/dt² and dF/dt; raw
    differentiation of measured data amplifies noise by ω per order, so each derivative is
    re-smoothed at ``cutoff_Hz``.
    """
    smoothed = zero_phase_lowpass(values, sample_rate_Hz, cutoff_Hz)
    out = [smoothed]
    current = smoothed
    for _ in range(n_derivatives):
        current = zero_phase_lowpass(derivative(current, sample_rate_Hz), sample_rate_Hz, cutoff_Hz)
        out.append(current)
    return out
