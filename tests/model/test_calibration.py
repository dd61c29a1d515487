"""Calibration table lookup and inverse."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.model.calibration import CalibrationTable


def test_deadband_inverse_and_extrapolation() -> None:
    table = CalibrationTable(np.array([-10, -0.2, 0.2, 10.0]), np.array([-20, 0, 0, 20.0]))
    # Closed form: beyond the deadband the segment from (0.2 V, 0) to (10 V, 20 m/s).
    assert table.drive(5.0) == pytest.approx(0.2 + 5.0 * 9.8 / 20.0)
    assert table.drive(-5.0) == pytest.approx(-0.2 - 5.0 * 9.8 / 20.0)
    assert table.drive(0.0) == pytest.approx(0.0)  # midpoint of the deadband
    velocities = np.array([-30.0, -5.0, 0.5, 25.0])
    np.testing.assert_allclose(table.velocity(table.drive(velocities)), velocities)


@pytest.mark.parametrize(
    ("drive", "velocity"),
    [
        ([0, 0, 1], [0, 1, 2]),
        ([0, 1, 2], [0, -1, 2]),
        ([0, 1, 2], [0, 0, 1]),
        ([0, 1], [0, np.nan]),
    ],
)
def test_invalid_tables_are_refused(drive, velocity) -> None:
    with pytest.raises(InputError):
        CalibrationTable(np.array(drive, float), np.array(velocity, float))


def test_inverse_of_random_tables_is_a_monotone_right_inverse() -> None:
    # Reference: the forward table itself (velocity(drive(u)) = u for every velocity,
    # including a deadband's own value, which maps to its midpoint).
    rng = np.random.default_rng(11)
    for _ in range(200):
        m = int(rng.integers(3, 9))
        drive = np.cumsum(rng.uniform(0.1, 2.0, m))
        rises = rng.uniform(0.1, 2.0, m - 1)
        if m > 3:
            rises[int(rng.integers(1, m - 2))] = 0.0  # an interior flat segment (deadband)
        velocity = np.concatenate(([rng.normal()], rises)).cumsum()
        table = CalibrationTable(drive, velocity)
        u = np.concatenate(
            (rng.uniform(velocity[0] - 3, velocity[-1] + 3, 300), velocity, velocity + 1e-9)
        )
        inverse = table.drive(u)
        np.testing.assert_allclose(table.velocity(inverse), u, atol=1e-9)
        order = np.argsort(u, kind="stable")
        assert np.all(np.diff(inverse[order]) >= -1e-12)
        assert table.drive(u[:7].reshape(7, 1)).shape == (7, 1)
        assert np.ndim(table.drive(float(u[0]))) == 0
