"""Forward linear plant model of Figure 3 against python-control and closed forms."""

from __future__ import annotations

import control
import numpy as np
import pytest

from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.discrete import delay_samples
from hrt_gui.model.linear import calibration_gain, force_factor
from hrt_gui.model.linear_plant import simulate_linear

TS = 1e-4


def _linear_table_model(plant_model):
    gain = calibration_gain(plant_model.machine)
    return plant_model.with_updates(calibration=CalibrationTable.linear(gain, 10.0)), gain


def test_zero_force_response_matches_python_control(plant_model) -> None:
    model, gain = _linear_table_model(plant_model)
    velocity = 5.0
    n = 600
    rng = np.random.default_rng(3)
    drive = np.concatenate(([0.0] * 20, np.cumsum(rng.normal(0, 0.2, n - 20))))
    u = simulate_linear(model, drive, np.zeros(n), TS, velocity, initial_drive_V=0.0)
    # Reference: python-control's matched (pole-mapping) discretisation of eq. 4 and
    # eq. 16, in series with z^-T_d and the calibration gain. python-control writes each
    # block as b/(z² + a1 z + a2), i.e. the paper's b/(1 + a1 z⁻¹ + a2 z⁻²) (eq. 22–23)
    # delayed by two samples, so its output is compared four samples later.
    w1, z1 = model.omega1, model.zeta1
    w2, z2 = model.omega2, model.zeta2(velocity)
    valve = control.sample_system(control.tf([w1**2], [1, 2 * z1 * w1, w1**2]), TS, "matched")
    actuator = control.sample_system(control.tf([w2**2], [1, 2 * z2 * w2, w2**2]), TS, "matched")
    td = delay_samples(model.delay, TS)
    delay = control.tf([1], [1] + [0] * td, TS)
    reference = control.forced_response(gain * delay * valve * actuator, U=drive).outputs
    np.testing.assert_allclose(u[:-4], reference[4:], atol=1e-9)


def test_starts_in_steady_state_and_settles_to_the_force_dc_value(plant_model) -> None:
    velocity, c1 = 5.0, 0.8
    machine = plant_model.machine
    n = 3000
    force = np.full(n, 10e3)
    force[500:] = 40e3
    drive = np.full(n, 2.5)
    u = simulate_linear(plant_model, drive, force, TS, velocity, c1=c1)
    zeta2, w2 = plant_model.zeta2(velocity), plant_model.omega2

    def dc(f: float) -> float:
        # Closed form at DC: x_v·r(c₁F) (eq. 18–19) minus eq. 16's force path at s = 0.
        r = force_factor(f, c1, machine.area, machine.pressure_drop)
        return float(plant_model.calibration.velocity(2.5) * r - 2 * zeta2 * f / (machine.M * w2))

    assert u[0] == pytest.approx(dc(10e3), rel=1e-12)
    assert u[499] == pytest.approx(dc(10e3), rel=1e-12)
    assert u[-1] == pytest.approx(dc(40e3), rel=1e-6)
    assert u[520] < dc(40e3)  # the force path (s + 2ζ₂ω₂)/M overshoots downwards first


def test_default_c1_comes_from_the_model(plant_model) -> None:
    n = 200
    force = np.full(n, 50e3)
    drive = np.full(n, 3.0)
    model = plant_model.with_updates(c1=0.0, c1_by_velocity={2.0: 0.0, 6.0: 1.0})
    at_4 = simulate_linear(model, drive, force, TS, 4.0)  # c1_at(4) = 0.5
    explicit = simulate_linear(model, drive, force, TS, 4.0, c1=0.5)
    np.testing.assert_allclose(at_4, explicit)
