"""Nonlinear inverse model (eq. 32–34): round trip through the forward model, closed forms."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.model.nonlinear import make_rhs, simulate_nonlinear
from hrt_gui.model.nonlinear_inverse import (
    demand_motion,
    gaussian_sigma_samples,
    inverse_for_motion,
    inverse_nonlinear,
    measured_force,
    measured_motion,
    smooth_with_derivatives,
)

TS = 1e-4


def _smoothstep(x: np.ndarray) -> np.ndarray:
    return 0.5 - 0.5 * np.cos(np.pi * np.clip(x, 0.0, 1.0))


def _smoothstep_rate(x: np.ndarray, width_s: float) -> np.ndarray:
    inside = (x > 0) & (x < 1)
    return np.where(inside, 0.5 * np.pi * np.sin(np.pi * np.clip(x, 0, 1)), 0.0) / width_s


def _forward_case(machine, ts: float = TS):
    """A drive with a run-up and a pre-emptive bump, and a 50 kN impact (smooth edges)."""
    t = np.arange(0.0, 0.07 + ts / 2, ts)
    drive = 2.5 * _smoothstep((t - 2e-3) / 5e-3) + 0.8 * _smoothstep((t - 40e-3) / 3e-3) * (
        1 - _smoothstep((t - 48e-3) / 3e-3)
    )
    rise, fall = _smoothstep((t - 43e-3) / 1e-3), _smoothstep((t - 46e-3) / 1e-3)
    force = 50e3 * rise * (1 - fall)
    force_rate = 50e3 * (
        _smoothstep_rate((t - 43e-3) / 1e-3, 1e-3) * (1 - fall)
        - rise * _smoothstep_rate((t - 46e-3) / 1e-3, 1e-3)
    )
    response = simulate_nonlinear(
        machine, drive, force, ts, initial_position_m=-0.19, internal_step_s=5e-6
    )
    return t, drive, force, force_rate, response


def _inner(t: np.ndarray, machine) -> np.ndarray:
    # Valid region: after the run-up transient of the drive start, and before the end
    # where the advance by δ has no future samples.
    return (t > 3e-3) & (t < t[-1] - machine.delay - 1e-3)


def _inverse(machine, t, position, velocity, acceleration, jerk, force, force_rate):
    """:func:`inverse_nonlinear` with the datasheet's valve (ω₁, ζ₁, δ of eq. 4)."""
    return inverse_nonlinear(
        machine,
        t,
        position,
        velocity,
        acceleration,
        jerk,
        force,
        force_rate,
        omega1=machine.omega1,
        zeta1=machine.zeta1,
        delay=machine.delay,
    )


def test_round_trip_with_exact_derivatives(machine) -> None:
    t, drive, force, force_rate, response = _forward_case(machine)
    # Jerk from the model's own state derivatives: Ü = (A1 Ṗ1 − A2 Ṗ2 − Ḟ)/M (eq. 29c).
    rhs = make_rhs(machine, drive, force, TS)
    states = np.vstack(
        [
            response.P1_Pa,
            response.P2_Pa,
            response.position_m,
            response.velocity_m_s,
            response.spool,
            np.zeros_like(t),
        ]
    )
    rates = np.array([rhs(tk, states[:, k]) for k, tk in enumerate(t)]).T
    jerk = (machine.A1 * rates[0] - machine.A2 * rates[1] - force_rate) / machine.M
    result = _inverse(
        machine,
        t,
        response.position_m,
        response.velocity_m_s,
        response.acceleration_m_s2,
        jerk,
        force,
        force_rate,
    )
    inner = _inner(t, machine)
    assert result.valid.all()
    np.testing.assert_allclose(result.spool, response.spool, atol=2e-4)
    np.testing.assert_allclose(result.P1_Pa, response.P1_Pa, rtol=2e-3)
    # Measured 0.0045 V (0.2 % of the 2.5 V drive): the central differences of X.
    np.testing.assert_allclose(result.drive_V[inner], drive[inner], atol=0.01)


def test_round_trip_with_numerically_differentiated_inputs(machine) -> None:
    t, drive, force, _, response = _forward_case(machine)
    jerk = np.gradient(response.acceleration_m_s2, TS)
    force_rate = np.gradient(force, TS)
    result = _inverse(
        machine,
        t,
        response.position_m,
        response.velocity_m_s,
        response.acceleration_m_s2,
        jerk,
        force,
        force_rate,
    )
    inner = _inner(t, machine)
    error = np.abs(result.drive_V - drive)[inner]
    # Measured 0.054 V at the force edges (1 ms rise sampled at 10 kHz), 0.01 V elsewhere.
    assert error.max() < 0.08
    assert np.median(error) < 0.005


def test_steady_motion_gives_the_eq7_drive(machine) -> None:
    params = dataclasses.replace(machine, d_acc=0.0)
    n, velocity = 300, 6.0
    t = np.arange(n) * TS
    zeros = np.zeros(n)
    result = inverse_nonlinear(
        params,
        t,
        -0.1 + velocity * t,
        np.full(n, velocity),
        zeros,
        zeros,
        zeros,
        zeros,
        omega1=1.0e3,
        zeta1=0.7,
        delay=1e-3,
    )
    # Closed form eq. 7 at F = 0: X = A U / (Kv sqrt((Ps − Pr)/2)).
    spool = params.area * velocity / (params.Kv * np.sqrt(0.5 * params.pressure_drop))
    np.testing.assert_allclose(result.spool, spool, rtol=1e-9)
    np.testing.assert_allclose(result.drive_V[5:-5], spool * params.drive_full_scale, rtol=1e-9)


def test_saturating_demand_is_flagged_invalid(machine) -> None:
    n = 200
    t = np.arange(n) * TS
    zeros = np.zeros(n)
    # 30 m/s needs X > 1 on this 20 m/s machine.
    result = _inverse(machine, t, -0.2 + 30 * t, np.full(n, 30.0), zeros, zeros, zeros, zeros)
    assert not result.valid.any()


def test_demand_motion_is_consistent(machine) -> None:
    n = 1000
    target = np.where(np.arange(n) * TS > 0.02, 5.0, 0.0)
    motion = demand_motion(target, TS, -0.19, 200.0)
    assert motion.position_m[0] == pytest.approx(-0.19)
    # Y is the integral of U: the smoothing keeps the area of the step (5 m/s from 20 ms).
    assert motion.position_m[-1] == pytest.approx(-0.19 + 5.0 * ((n - 1) * TS - 0.02), abs=1e-3)
    # U̇ is the derivative of U (finite differences as the reference).
    np.testing.assert_allclose(
        np.gradient(motion.velocity_m_s, TS)[50:-50],
        motion.acceleration_m_s2[50:-50],
        atol=0.01 * np.max(np.abs(motion.acceleration_m_s2)),
    )
    assert motion.velocity_m_s[-100] == pytest.approx(5.0, abs=1e-6)
    assert np.max(np.abs(motion.jerk_m_s3)) > 0


def test_measured_motion_and_force_smoothing_reduce_noise() -> None:
    rng = np.random.default_rng(0)
    n = 2000
    t = np.arange(n) * TS
    position = 5.0 * t + rng.normal(0, 2e-6, n)
    motion = measured_motion(position, TS, 300.0)
    assert np.std(motion.velocity_m_s[200:-200] - 5.0) < 0.01
    _force, rate = measured_force(
        1e4 * np.sin(2 * np.pi * 20 * t) + rng.normal(0, 50, n), TS, 100.0
    )
    # Closed form: the Gaussian's gain at 20 Hz with -3 dB at 100 Hz is 2^-(20/100)².
    expected = 2 ** -(0.2**2) * 1e4 * 2 * np.pi * 20 * np.cos(2 * np.pi * 20 * t)
    assert np.max(np.abs(rate - expected)[200:-200]) < 0.03 * np.max(np.abs(expected))


def test_bad_inputs_are_refused(machine) -> None:
    t = np.arange(10) * TS
    z = np.zeros(10)
    with pytest.raises(InputError):
        inverse_nonlinear(machine, t, z, z, z, z[:-1], z, z, omega1=1.0, zeta1=1.0, delay=0.0)
    bad = z.copy()
    bad[3] = np.nan
    with pytest.raises(InputError, match="jerk"):
        inverse_nonlinear(machine, t, z, z, z, bad, z, z, omega1=1.0, zeta1=1.0, delay=0.0)


@pytest.mark.parametrize("cutoff_Hz", [150.0, 900.0])
def test_gaussian_smoothing_matches_scipy_ndimage(cutoff_Hz) -> None:
    from scipy.ndimage import gaussian_filter1d

    x = np.cumsum(np.random.default_rng(0).normal(size=3000))
    smoothed = smooth_with_derivatives(x, TS, cutoff_Hz, 3)
    sigma = gaussian_sigma_samples(cutoff_Hz, TS)
    for order in range(4):
        # Reference: scipy.ndimage's Gaussian derivative filters (direct convolution).
        expected = gaussian_filter1d(x, sigma, order=order, mode="nearest") / TS**order
        np.testing.assert_allclose(smoothed[order], expected, atol=1e-12 * np.max(np.abs(expected)))


def test_inverse_drive_makes_the_forward_model_track_the_demand(machine) -> None:
    # Section 5.2: "the output is a drive signal that maintains the demand motion under
    # the influence of the measured force". Reference: the forward model (eq. 29–31).
    n = 701
    t = np.arange(n) * TS
    motion = demand_motion(np.where(t > 0.005, 4.0, 0.0), TS, -0.19, 150.0)
    raw = np.interp(t, [0, 0.043, 0.044, 0.0466, 0.0467, 1], [0, 0, 50e3, 50e3, 0, 0])
    force, force_rate = measured_force(raw, TS, 500.0)
    result = inverse_for_motion(
        machine,
        t,
        motion,
        force,
        force_rate,
        omega1=machine.omega1,
        zeta1=machine.zeta1,
        delay=machine.delay,
    )
    assert result.valid.all()
    forward = simulate_nonlinear(machine, result.drive_V, force, TS, initial_position_m=-0.19)
    during = (t > 0.01) & (t < 0.06)  # through the impact; not the last δ of the record
    # Measured 0.011 m/s (0.3 % of 4 m/s); a constant drive loses ~1.6 m/s.
    assert np.max(np.abs(forward.velocity_m_s - motion.velocity_m_s)[during]) < 0.03
    constant = simulate_nonlinear(
        machine, np.full(n, result.drive_V[300]), force, TS, initial_position_m=-0.19
    )
    assert np.max(np.abs(constant.velocity_m_s - motion.velocity_m_s)[during]) > 0.3
