"""Pole-mapped discretisation of the valve and actuator models (Section 4.1, eq. 21–25).

Each second-order continuous model ``ω²/(s² + 2ζωs + ω²)`` becomes
``b / ((1 - e^{s₁T}z⁻¹)(1 - e^{s₂T}z⁻¹))`` with the same poles and unity steady-state
gain (eq. 22–23). Having no zeros at all, it has no non-minimum-phase zeros, so its
inverse (eq. 26–27) is a stable FIR filter.

The coefficients are computed here in closed form, as the fast path of everything that
discretises once per model evaluation (simulation, inverse, fits, compiled kernels). The
python-control model of the same blocks is :mod:`hrt_gui.model.lti`
(``control.sample_system(method="matched")``, adapted to eq. 22–23); a test holds both
equal to 1e-9 on a grid of (ω, ζ, T_s), and ``python -m benchmarks lti`` measures the
closed form at a few hundred times the speed of the library call (docs/model.md).
"""

from __future__ import annotations

import cmath
from dataclasses import dataclass

import numpy as np

from hrt_gui.record import FloatArray
from hrt_gui.signals import iir


@dataclass(frozen=True)
class SecondOrderDiscrete:
    """``b / (1 + a1 z⁻¹ + a2 z⁻²)`` with unity DC gain (eq. 22/23)."""

    b: float
    a1: float
    a2: float

    @property
    def denominator(self) -> FloatArray:
        """``[1, a1, a2]``: the denominator for :func:`hrt_gui.signals.iir.lfilter`."""
        return np.array([1.0, self.a1, self.a2])

    def filter(self, values: FloatArray, initial_value: float | None = None) -> FloatArray:
        """Apply the forward model; ``initial_value`` starts it in steady state at that level."""
        values = np.asarray(values, dtype=np.float64)
        if initial_value is None:
            return iir.lfilter([self.b], self.denominator, values)
        zi = iir.lfilter_zi([self.b], self.denominator) * initial_value
        return iir.lfilter([self.b], self.denominator, values, zi=zi)[0]

    def inverse(self, values: FloatArray) -> FloatArray:
        """Apply the inverse model ``(1 + a1 z⁻¹ + a2 z⁻²) / b`` (eq. 26/27).

        The signal is assumed constant before its first sample, so a signal in steady
        state maps to itself (no start-up transient).
        """
        values = np.asarray(values, dtype=np.float64)
        if values.size == 0:
            return values.copy()
        padded = np.concatenate((values[:1], values[:1], values))
        return (padded[2:] + self.a1 * padded[1:-1] + self.a2 * padded[:-2]) / self.b


def continuous_poles(omega_rad_s: float, zeta: float) -> tuple[complex, complex]:
    """Poles of ``ω²/(s² + 2ζωs + ω²)``; real and distinct for ζ > 1."""
    root = cmath.sqrt(complex(zeta * zeta - 1.0))
    return (-zeta + root) * omega_rad_s, (-zeta - root) * omega_rad_s


def pole_mapped(omega_rad_s: float, zeta: float, sample_time_s: float) -> SecondOrderDiscrete:
    """Pole-mapped, unity-gain discrete second-order model (eq. 22 or 23).

    Fast path of :func:`hrt_gui.model.lti.pole_mapped_tf` (same coefficients; see the
    module docstring for why both exist).

    Parameters
    ----------
    omega_rad_s
        Undamped eigenfrequency ω, rad/s.
    zeta
        Damping ratio ζ (any non-negative value; ζ ≥ 1 gives real poles).
    sample_time_s
        Sample interval T_s, s.
    """
    s1, s2 = continuous_poles(omega_rad_s, zeta)
    z1, z2 = cmath.exp(s1 * sample_time_s), cmath.exp(s2 * sample_time_s)
    a1 = -(z1 + z2).real
    a2 = (z1 * z2).real
    return SecondOrderDiscrete(b=1.0 + a1 + a2, a1=a1, a2=a2)


def delay_samples(delay_s: float, sample_time_s: float) -> int:
    """Integer dead time T_d ≈ δ / T_s (eq. 24–25), rounded to the nearest sample."""
    return max(0, round(delay_s / sample_time_s))


def force_gain(
    values: FloatArray, zeta2: float, omega2: float, mass_kg: float, sample_time_s: float
) -> FloatArray:
    """Euler-discretised force gain ``((1 - z⁻¹)/T_s + 2ζ₂ω₂) / M`` (eq. 21), applied to force.

    The signal is taken as constant before its first sample.
    """
    values = np.asarray(values, dtype=np.float64)
    difference = np.diff(values, prepend=values[:1])
    return (difference / sample_time_s + 2.0 * zeta2 * omega2 * values) / mass_kg


def shift(values: FloatArray, samples: int) -> FloatArray:
    """Shift a signal ``samples`` later (positive) or earlier (negative), holding the ends."""
    values = np.asarray(values, dtype=np.float64)
    if samples == 0 or values.size == 0:
        return values.copy()
    out = np.empty_like(values)
    if samples > 0:
        samples = min(samples, values.size)
        out[:samples] = values[0]
        out[samples:] = values[: values.size - samples]
    else:
        samples = min(-samples, values.size)
        out[-samples:] = values[-1]
        out[:-samples] = values[samples:]
    return out
