"""Error metrics of eq. 35 and the velocity filter."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import RecordContentError
from hrt_gui.signals.filters import complementary_velocity, velocity_from_position
from hrt_gui.signals.metrics import velocity_errors


def test_metrics_on_a_hand_computable_signal() -> None:
    t = np.arange(10) * 1e-3
    velocity = np.array([5, 5, 5, 4, 3, 4.5, 5, 5, 5, 5.0])
    force = np.array([0, 0, 500, 2000, 5000, 3000, 900, 0, 0, 0.0])
    m = velocity_errors(t, velocity, 5.0, force)  # samples 3, 4, 5 exceed 1 kN
    assert m.n_samples == 3
    assert m.e_max_m_s == pytest.approx(2.0)
    assert m.e_mean_m_s == pytest.approx((1 + 2 + 0.5) / 3)
    assert (m.window_start_s, m.window_end_s) == pytest.approx((3e-3, 5e-3))


def test_metrics_without_load_names_the_problem() -> None:
    with pytest.raises(RecordContentError, match="no force above the threshold"):
        velocity_errors(np.arange(3.0), np.zeros(3), 1.0, np.zeros(3), source="r.csv")


def test_velocity_filter_recovers_a_ramp_and_has_no_lag() -> None:
    fs = 10_000.0
    t = np.arange(2000) / fs
    position = 0.1 + 4.0 * t + 0.01 * np.sin(2 * np.pi * 20 * t)
    exact = 4.0 + 0.01 * 2 * np.pi * 20 * np.cos(2 * np.pi * 20 * t)
    velocity = velocity_from_position(position, fs, 500.0)
    np.testing.assert_allclose(velocity[100:-100], exact[100:-100], atol=2e-3)


def test_complementary_filter_passes_consistent_signals() -> None:
    fs = 10_000.0
    t = np.arange(4000) / fs
    velocity = 3.0 + np.sin(2 * np.pi * 50 * t)
    position = 3.0 * t - np.cos(2 * np.pi * 50 * t) / (2 * np.pi * 50)
    acceleration = 2 * np.pi * 50 * np.cos(2 * np.pi * 50 * t)
    rng = np.random.default_rng(0)
    noisy_position = position + rng.normal(scale=2e-6, size=t.size)
    estimate = complementary_velocity(noisy_position, acceleration, fs, crossover_Hz=100.0)
    np.testing.assert_allclose(estimate[200:-200], velocity[200:-200], atol=0.05)
