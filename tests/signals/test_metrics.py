"""Error metrics of eq. 35 and the velocity filter."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import RecordContentError
from hrt_gui.signals.filters import complementary_velocity, velocity_from_position
from hrt_gui.signals.metrics import fracture_index, record_errors, trial_errors, velocity_errors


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


def _ringing_fracture(fs: float = 10_000.0):
    """A 50 kN ramp that breaks at 50 ms, then 2.6 kHz load-cell ringing decaying over ~3 ms.

    Velocity error: 0.4 m/s during the loading, 1.5 m/s after the break (the surge).
    """
    t = np.arange(800) / fs
    force = np.where((t >= 0.040) & (t < 0.050), 50e3 * (t - 0.040) / 0.010, 0.0)
    after = t >= 0.050
    # The specimen lets go within one sample; the grip then rings on the load cell.
    since = t[after] - 0.050
    force[after] = -40e3 * np.exp(-since / 0.8e-3) * np.sin(2 * np.pi * 2600 * since)
    velocity = np.where(after, 6.5, 4.6)
    return t, force, velocity


def test_errors_until_fracture_leave_out_the_ringing_after_the_break() -> None:
    t, force, velocity = _ringing_fracture()
    literal = velocity_errors(t, velocity, 5.0, force)
    loading = velocity_errors(t, velocity, 5.0, force, until_fracture=True)
    # eq. 35 counts the ringing lobes above 1 kN after the break (error 1.5 m/s) ...
    assert literal.e_max_m_s == pytest.approx(1.5) and literal.window_end_s > 0.051
    # ... the loading figure stops at the break (last sample 49.9 ms), error 0.4 m/s.
    assert loading.e_max_m_s == pytest.approx(0.4) and loading.e_mean_m_s == pytest.approx(0.4)
    assert loading.window_end_s == pytest.approx(0.0499)
    # The loading starts where eq. 35's window starts: the first sample above 1 kN.
    assert loading.window_start_s == pytest.approx(literal.window_start_s)
    # The running median may hold the edge one sample longer (the first ringing lobes).
    assert fracture_index(force, 10_000.0) in (499, 500)


def test_errors_until_fracture_without_load_names_the_problem() -> None:
    with pytest.raises(RecordContentError, match="no force above the threshold"):
        velocity_errors(
            np.arange(3.0), np.zeros(3), 1.0, np.zeros(3), source="r.csv", until_fracture=True
        )


def test_record_errors_are_eq35_and_the_test_from_hit_to_break() -> None:
    t, force, velocity = _ringing_fracture()
    eq35, test = record_errors(t, velocity, 5.0, force)
    # The figures of the ringing fracture above: 1.5 m/s with the ringing, 0.4 m/s without.
    assert eq35.e_max_m_s == pytest.approx(1.5)
    assert test.e_max_m_s == pytest.approx(0.4)
    # One pair of figures for every caller: those of trial_errors (the one detector).
    errors = trial_errors(t, velocity, 5.0, force)
    assert (eq35, test) == (errors.eq35, errors.hit_to_break)
