"""The numpy response of Figure 3's linear model against python-control, its reference.

Reference values: ``frequency_response_Hz(drive_to_velocity_tf(...))`` of
:mod:`hrt_gui.model.lti` (python-control's ``frequency_response`` of the series of
``D(z)``, ``V(z)``, ``A(z)`` and the gain), to 1e-10 relative.
"""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.model.frequency import drive_to_velocity_response_Hz, operating_point
from hrt_gui.model.lti import drive_to_velocity_tf, frequency_response_Hz

TS_VALUES = (1e-4, 5e-5, 1e-3)


def _grid(ts: float) -> np.ndarray:
    nyquist = 0.5 / ts
    return np.linspace(nyquist / 400, nyquist * (1 - 1e-6), 400)


@pytest.mark.parametrize("ts", TS_VALUES)
@pytest.mark.parametrize(("velocity", "force", "c1"), [(5.0, 0.0, None), (2.5, 50e3, 0.6)])
def test_response_is_python_controls(plant_model, ts, velocity, force, c1) -> None:
    f = _grid(ts)
    expected = frequency_response_Hz(drive_to_velocity_tf(plant_model, ts, velocity, force, c1), f)
    actual = drive_to_velocity_response_Hz(plant_model, f, ts, velocity, force, c1)
    np.testing.assert_allclose(actual, expected, rtol=1e-10)


@pytest.mark.parametrize(
    "overrides",
    [
        {"omega1": 700.0, "delay": 3e-4},
        {"omega2": 900.0, "zeta20": 1.4},  # real actuator poles (ζ₂ > 1)
        {"zeta1": 0.05, "delay": 0.0},
    ],
)
def test_response_of_perturbed_plants_is_python_controls(plant_model, overrides) -> None:
    f = _grid(1e-4)
    system = drive_to_velocity_tf(plant_model, 1e-4, 4.0, 10e3, 0.5, **overrides)
    actual = drive_to_velocity_response_Hz(plant_model, f, 1e-4, 4.0, 10e3, 0.5, **overrides)
    np.testing.assert_allclose(actual, frequency_response_Hz(system, f), rtol=1e-10)


def test_operating_point_takes_the_overrides_and_the_velocity(plant_model) -> None:
    point = operating_point(plant_model, 1e-4, 3.0, 0.0, None, omega1=123.0)
    assert point.valve_omega_rad_s == 123.0
    assert point.actuator_zeta == pytest.approx(plant_model.zeta21 * 3.0 + plant_model.zeta20)
    assert point.delay_samples == round(plant_model.delay / 1e-4)
