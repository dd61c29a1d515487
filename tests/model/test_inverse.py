"""Linear inverse chain (Figure 4, eq. 26–28) against the forward model and closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from hrt_gui.errors import InputError
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.discrete import delay_samples, pole_mapped
from hrt_gui.model.inverse import (
    _inverse_chain,
    advance,
    inverse_actuator,
    inverse_valve,
    linear_inverse_correction,
    lowpass_L_zero_phase,
)
from hrt_gui.model.linear import calibration_gain
from hrt_gui.model.linear_plant import simulate_linear

TS = 1e-4
VELOCITY = 5.0


def _case(plant_model, n: int = 1500):
    """A linear-table model, a 'true' drive, a constant first drive and an impact force."""
    gain = calibration_gain(plant_model.machine)
    model = plant_model.with_updates(calibration=CalibrationTable.linear(gain, 10.0))
    t = np.arange(n) * TS
    w_first = np.full(n, 2.5)
    w_true = 2.5 + 0.6 * np.exp(-(((t - 0.08) / 0.004) ** 2))
    force = (
        60e3 * np.clip(np.sin(np.pi * (t - 0.08) / 0.005), 0, None) * (np.abs(t - 0.0825) < 0.0025)
    )
    return model, t, w_first, w_true, force


def test_correction_recovers_the_drive_of_the_demand(plant_model) -> None:
    model, t, w_first, w_true, force = _case(plant_model)
    # The demand is what the forward model (Figure 3) does with the true drive; the
    # measurement what it does with the first drive, under the same force.
    demand = simulate_linear(model, w_true, force, TS, VELOCITY)
    measured = simulate_linear(model, w_first, force, TS, VELOCITY)
    window = np.ones(t.size, dtype=bool)
    correction = linear_inverse_correction(
        model, demand, measured, force, TS, VELOCITY, window, p=0.0
    )
    # With a linear table Figure 4 is the exact inverse of Figure 3 (the force path
    # cancels in the difference), up to the last T_d samples the advance cannot know.
    td = delay_samples(model.delay, TS)
    np.testing.assert_allclose((w_first + correction)[:-td], w_true[:-td], atol=1e-9)


def test_window_and_zero_phase_low_pass_are_applied(plant_model) -> None:
    model, t, w_first, w_true, force = _case(plant_model)
    demand = simulate_linear(model, w_true, force, TS, VELOCITY)
    measured = simulate_linear(model, w_first, force, TS, VELOCITY)
    window = (t > 0.07) & (t < 0.09)
    correction = linear_inverse_correction(model, demand, measured, force, TS, VELOCITY, window)
    expected = lowpass_L_zero_phase(np.where(window, w_true - w_first, 0.0), 0.7)
    np.testing.assert_allclose(correction, expected, atol=1e-9)
    far = (t < 0.065) | (t > 0.095)
    assert np.all(np.abs(correction[far]) < 1e-9)  # only the decayed tails of L (0.7^50)


def test_window_restricted_evaluation_equals_whole_record_chain(plant_model) -> None:
    # The deadband table of the fixture makes the chain nonlinear; the windowed fast path
    # must still equal the building blocks applied to the whole record.
    rng = np.random.default_rng(7)
    n = 4000
    t = np.arange(n) * TS
    demand = np.full(n, VELOCITY)
    measured = VELOCITY + 0.4 * np.sin(60 * t) + rng.normal(0, 0.01, n)
    force = np.clip(4e4 * np.sin(25 * t), 0, None)
    td = delay_samples(plant_model.delay, TS)
    zeta2, c1 = plant_model.zeta2(VELOCITY), plant_model.c1
    whole = _inverse_chain(plant_model, demand, measured, force, TS, zeta2, c1)
    for window in (t > 0.25, (t > 0.1) & (t < 0.115), t < 0.002, t > t[-1] - 0.0005, force > 1e3):
        expected = lowpass_L_zero_phase(advance(whole, td) * window, 0.7)
        got = linear_inverse_correction(plant_model, demand, measured, force, TS, VELOCITY, window)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))


def test_no_error_or_empty_window_gives_no_correction(plant_model) -> None:
    n = 300
    v = np.full(n, 4.0)
    f = np.full(n, 2e4)
    assert not np.any(linear_inverse_correction(plant_model, v, v, f, TS, 4.0, np.ones(n, bool)))
    assert not np.any(
        linear_inverse_correction(plant_model, v, v + 1, f, TS, 4.0, np.zeros(n, bool))
    )
    with pytest.raises(InputError):
        linear_inverse_correction(plant_model, v, v[:-1], f, TS, 4.0, np.ones(n, bool))


def test_fir_inverses_undo_the_pole_mapped_models() -> None:
    x = np.cumsum(np.random.default_rng(2).normal(size=500))
    for omega, zeta in ((1400.0, 0.4), (880.0, 0.7)):
        forward = pole_mapped(omega, zeta, TS).filter(x, initial_value=x[0])
        np.testing.assert_allclose(inverse_actuator(forward, omega, zeta, TS), x, atol=1e-9)
        np.testing.assert_allclose(inverse_valve(forward, omega, zeta, TS), x, atol=1e-9)


@pytest.mark.parametrize("p", [0.7, 0.3])
def test_L_is_zero_phase_with_squared_magnitude(p) -> None:
    n = 4000
    k = np.arange(n)
    omega = 2 * np.pi * 0.05  # rad/sample
    y = lowpass_L_zero_phase(np.sin(omega * k), p)
    # Closed form of eq. 28 run twice: |L|² = ((1-p)/|1 - p e^{-jω}|)², no phase.
    gain = ((1 - p) / abs(1 - p * np.exp(-1j * omega))) ** 2
    middle = slice(1000, 3000)
    np.testing.assert_allclose(y[middle], gain * np.sin(omega * k[middle]), atol=1e-9)
    assert lowpass_L_zero_phase(np.ones(200), p)[100] == pytest.approx(1.0)
    # And it is scipy's lfilter of eq. 28 run forwards, then backwards, from rest.
    x = np.random.default_rng(5).normal(size=500)
    forward = signal.lfilter([1 - p], [1, -p], x)
    expected = signal.lfilter([1 - p], [1, -p], forward[::-1])[::-1]
    np.testing.assert_allclose(lowpass_L_zero_phase(x, p), expected, rtol=1e-12, atol=1e-14)
