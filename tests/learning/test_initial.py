"""Initial drives from the calibration table (the paper's first run) and target profiles."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.learning.paper.initial import (
    constant_drive,
    profile_drive,
    read_target_profile,
    target_on_grid,
)
from hrt_gui.model.calibration import CalibrationTable
from tests.learning.helpers import make_model


def test_constant_drive_is_the_inverse_table_value_from_t0() -> None:
    # A table with a deadband: 4 m/s needs 0.5 V + 4/2 V = 2.5 V (closed form).
    table = CalibrationTable(np.array([-10.0, -0.5, 0.5, 10.0]), np.array([-19.0, 0.0, 0.0, 19.0]))
    model = make_model().with_updates(calibration=table)
    drive = constant_drive(model, 4.0, 0.05, 10_000.0)
    assert drive.n_samples == 500 and drive.time_s[0] == 0.0
    assert np.all(drive.drive_V == pytest.approx(0.5 + 4.0 * 9.5 / 19.0))
    assert drive.metadata["iteration"] == "0"


@pytest.mark.parametrize(
    ("velocity", "duration", "rate"),
    [(float("nan"), 0.05, 1e4), (2.0, 0.0, 1e4), (2.0, 0.05, -1.0), (2.0, 1e-5, 1e4)],
)
def test_constant_drive_rejects_bad_input(velocity, duration, rate) -> None:
    with pytest.raises(InputError):
        constant_drive(make_model(), velocity, duration, rate)


def test_profile_drive_maps_each_sample(tmp_path) -> None:
    model = make_model()
    path = tmp_path / "p.csv"
    path.write_text("# target\ntime_s,velocity_m_s\n0.01,1\n0.03,3\n")
    t, v = read_target_profile(path)
    drive = profile_drive(model, t, v, 1000.0)
    assert drive.n_samples == 31
    assert drive.drive_V[0] == pytest.approx(float(model.calibration.drive(1.0)))
    assert drive.drive_V[20] == pytest.approx(float(model.calibration.drive(2.0)))
    assert np.allclose(target_on_grid(drive.time_s, t, v)[10:], np.linspace(1, 3, 21))


def test_profile_file_problems_name_the_file(tmp_path) -> None:
    path = tmp_path / "p.csv"
    path.write_text("time_s,speed\n0,1\n1,2\n")
    with pytest.raises(InputError, match="velocity_m_s"):
        read_target_profile(path)
    path.write_text("time_s,velocity_m_s\n0,1\n0,2\n")
    with pytest.raises(InputError, match="does not increase") as info:
        read_target_profile(path)
    assert "p.csv" in str(info.value)
