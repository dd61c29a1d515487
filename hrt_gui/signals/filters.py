"""Velocity estimation and smoothing filters (Section 2 and 4.2 of the paper).

Velocity is derived from LVDT position by differentiation followed by a zero-phase
4th-order Butterworth low-pass (the paper uses 300–500 Hz, 500 Hz by default). "Zero
phase" means forward-backward filtering (:func:`scipy.signal.sosfiltfilt`, the paper's
ref. 11): a 4th-order design run forwards and backwards, so the phase cancels and the
magnitude is squared (-6 dB at the cut-off). The design and the filtering are scipy's
numbers computed by :mod:`hrt_gui.signals.iir`, which does not import scipy.signal (about
1 s of a command's start-up; that module's docstring says why).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.record import FloatArray, Record
from hrt_gui.signals import iir

DEFAULT_VELOCITY_CUTOFF_HZ = 500.0
#: Highest velocity-filter cut-off as a share of the sample rate: the paper's 500 Hz
#: assumes logging at several kHz, a 1 kHz record gets 450 Hz instead of an error.
MAX_CUTOFF_SHARE = 0.45
#: Description of a velocity read from the record's own velocity channel.
VELOCITY_CHANNEL = "velocity channel"


def velocity_filter_sos(cutoff_Hz: float, rate_Hz: float, order: int = 4) -> FloatArray:
    """Second-order sections of the Butterworth low-pass that smooths velocity (Section 2).

    The one design of the velocity filter; it is cached (designing takes longer than
    filtering a test, and fits and iterations apply the same design hundreds of times).
    Each call returns its own copy of the cached sections (scipy's filters want a
    writable array; a few dozen numbers cost nothing to copy).

    Parameters
    ----------
    cutoff_Hz
        -3 dB frequency of the single-pass design, Hz.
    rate_Hz
        Sample rate, Hz.
    order
        Order of the single-pass design (4 for velocity, eq. 28's ``L`` uses its own).

    Raises
    ------
    InputError
        If the cut-off does not lie between 0 and the Nyquist frequency.
    """
    return _cached_sos(float(cutoff_Hz), float(rate_Hz), int(order)).copy()


@functools.lru_cache(maxsize=64)
def _cached_sos(cutoff_Hz: float, rate_Hz: float, order: int) -> FloatArray:
    nyquist = 0.5 * rate_Hz
    if not 0.0 < cutoff_Hz < nyquist:
        raise InputError(
            f"cut-off {cutoff_Hz:g} Hz must lie between 0 and the Nyquist frequency {nyquist:g} Hz"
        )
    if order % 2:
        # Odd orders pair a real pole (scipy's zpk2sos special case), which no filter of
        # the project needs; scipy.signal designs them.
        from scipy import signal

        return signal.butter(order, cutoff_Hz / nyquist, btype="low", output="sos")
    return iir.butter_lowpass_sos(order, cutoff_Hz / nyquist)


def odd_padlen(sos: FloatArray, n: int) -> int:
    """Edge extension of the forward-backward filter: scipy's default, at most ``n - 1``."""
    return min(n - 1, 3 * (2 * sos.shape[0] + 1) * 4)


def cutoff_for_rate(cutoff_Hz: float, rate_Hz: float) -> float:
    """``cutoff_Hz`` limited to :data:`MAX_CUTOFF_SHARE` of the sample rate, Hz."""
    return min(float(cutoff_Hz), MAX_CUTOFF_SHARE * float(rate_Hz))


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
    sos = velocity_filter_sos(cutoff_Hz, sample_rate_Hz, order)
    return iir.sosfiltfilt(sos, values, padlen=odd_padlen(sos, values.size), padtype="odd")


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


def position_velocity_note(cutoff_Hz: float) -> str:
    """Description of a velocity derived from the LVDT at ``cutoff_Hz``."""
    return f"position (zero-phase Butterworth {cutoff_Hz:g} Hz)"


def record_velocity(
    record: Record,
    cutoff_Hz: float = DEFAULT_VELOCITY_CUTOFF_HZ,
    *,
    channel: bool = True,
    derive: Callable[[FloatArray, float, float], FloatArray] | None = None,
    samples: slice | None = None,
) -> FloatArray:
    """The velocity of a record (m/s) at its own rate: the one rule for every consumer.

    The record's velocity channel when it has one (and ``channel`` is true), else the
    LVDT position differentiated and zero-phase filtered
    (:func:`velocity_from_position`, Sections 2 and 4.2) at ``cutoff_Hz`` limited by
    :func:`cutoff_for_rate`. :func:`record_velocity_source` names which it was.

    Parameters
    ----------
    channel
        False to derive the velocity from the position even when a velocity channel
        exists (the identification fits filter the model like the LVDT velocity, so
        they compare against the LVDT velocity).
    derive
        An implementation of :func:`velocity_from_position` with the same numbers (the
        GUI's compiled one for long records, :mod:`hrt_gui.gui.overlay_kernels`).
    samples
        Only these samples of the record (the filter's edges then lie at the slice's
        ends: a caller keeps a settling margin around what it uses).
    """
    part = slice(None) if samples is None else samples
    if channel and record.velocity_m_s is not None:
        return np.asarray(record.velocity_m_s[part], dtype=np.float64)
    rate = record.sample_rate_Hz
    derive = derive or velocity_from_position
    return derive(record.position_m[part], rate, cutoff_for_rate(cutoff_Hz, rate))


def record_velocity_source(
    record: Record, cutoff_Hz: float = DEFAULT_VELOCITY_CUTOFF_HZ, *, channel: bool = True
) -> str:
    """Where :func:`record_velocity` takes the velocity from, for reports."""
    if channel and record.velocity_m_s is not None:
        return VELOCITY_CHANNEL
    return position_velocity_note(cutoff_for_rate(cutoff_Hz, record.sample_rate_Hz))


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
