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
