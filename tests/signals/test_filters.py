"""Velocity estimation and smoothing filters against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from hrt_gui.errors import InputError
from hrt_gui.signals.filters import (
    complementary_velocity,
    smooth_derivatives,
    velocity_from_position,
    zero_phase_lowpass,
)

FS = 10_000.0


def test_velocity_from_position_of_a_slow_sine_is_its_derivative() -> None:
    t = np.arange(5000) / FS
    position = 0.01 * np.sin(2 * np.pi * 20 * t)
    velocity = velocity_from_position(position, FS)  # 500 Hz default cut-off
    expected = 0.01 * 2 * np.pi * 20 * np.cos(2 * np.pi * 20 * t)  # closed form
    inner = slice(200, -200)
    np.testing.assert_allclose(velocity[inner], expected[inner], atol=2e-3 * expected.max())


def test_zero_phase_lowpass_has_no_lag_and_squared_butterworth_gain() -> None:
    t = np.arange(20000) / FS
    f = 300.0
    x = np.sin(2 * np.pi * f * t)
    y = zero_phase_lowpass(x, FS, 500.0)
    # Reference: scipy's Butterworth response, squared by the forward-backward pass.
    sos = signal.butter(4, 500.0 / (FS / 2), output="sos")
    _, h = signal.sosfreqz(sos, worN=[f], fs=FS)
    inner = slice(2000, -2000)
    np.testing.assert_allclose(y[inner], abs(h[0]) ** 2 * x[inner], atol=1e-6)


def test_complementary_filter_passes_a_consistent_pair() -> None:
    t = np.arange(8000) / FS
    velocity = 3.0 + 0.5 * np.sin(2 * np.pi * 40 * t)
    position = 3.0 * t - 0.5 / (2 * np.pi * 40) * np.cos(2 * np.pi * 40 * t)
    acceleration = 0.5 * 2 * np.pi * 40 * np.cos(2 * np.pi * 40 * t)
    estimate = complementary_velocity(position, acceleration, FS)
    inner = slice(500, -500)
    np.testing.assert_allclose(estimate[inner], velocity[inner], atol=5e-3)


def test_smooth_derivatives_of_a_ramp() -> None:
    x = 2.0 * np.arange(3000) / FS
    smoothed, rate, curvature = smooth_derivatives(x, FS, 200.0, 2)
    inner = slice(300, -300)
    np.testing.assert_allclose(rate[inner], 2.0, rtol=1e-6)
    np.testing.assert_allclose(curvature[inner], 0.0, atol=1e-3)
    np.testing.assert_allclose(smoothed[inner], x[inner], atol=1e-9)


def test_cutoff_beyond_nyquist_is_refused() -> None:
    with pytest.raises(InputError, match="Nyquist"):
        zero_phase_lowpass(np.zeros(100), FS, 6000.0)
