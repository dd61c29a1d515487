"""Step 4: valve and ζ₂₁ from square waves (round trip through the Figure 3 model)."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import RecordContentError
from hrt_gui.identification import fit_square_wave, initial_model
from hrt_gui.identification.square_wave import square_wave_window
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.linear_plant import simulate_linear
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.tasks import CancelToken

from .synthetic import FS_HZ, record

TABLE = CalibrationTable(np.array([-10.0, -0.2, 0.2, 10.0]), np.array([-17.0, 0.0, 0.0, 18.0]))


def square_drive(mean_V: float, n: int = 1200) -> np.ndarray:
    """Mean drive from t = 0 (piston at rest before), ±30 % square at 50 Hz from 40 ms."""
    t = np.arange(n) / FS_HZ
    square = np.where(t >= 0.04, np.sign(np.sin(2 * np.pi * 50 * (t - 0.04) + 1e-9)), 0.0)
    return mean_V * (1.0 + 0.3 * square)


@pytest.fixture(scope="module")
def case():
    start = initial_model(load_reference_machine()).with_updates(
        omega2=1250.0, zeta20=0.03, calibration=TABLE
    )
    truth = start.with_updates(zeta21=0.1, omega1=750.0, zeta1=0.8, delay=1.6e-3)
    records = []
    for i, mean in enumerate((1.5, 3.0, 5.0)):
        drive = square_drive(mean)
        operating = float(TABLE.velocity(mean))  # midpoint of the two levels (linear here)
        v = simulate_linear(
            truth, drive, np.zeros(drive.size), 1 / FS_HZ, operating, initial_drive_V=0.0
        )
        records.append(record(drive, v, seed=i, source=f"square {mean} V"))
    return start, truth, records


def test_round_trip_recovers_valve_delay_and_zeta21(case) -> None:
    start, truth, records = case
    seen = []
    fit = fit_square_wave(records, start, progress=lambda f, m: seen.append(f))
    assert fit.delay == pytest.approx(truth.delay, abs=0.5 / FS_HZ)  # exactly on the grid
    assert fit.omega1 == pytest.approx(truth.omega1, rel=0.01)
    assert fit.zeta1 == pytest.approx(truth.zeta1, rel=0.01)
    assert fit.zeta21 == pytest.approx(truth.zeta21, rel=0.02)
    assert fit.fit_percent > 98.0
    assert all(s.fit_percent > 97.0 for s in fit.segments)
    assert seen and seen[-1] == 1.0 and min(seen) >= 0.0
    assert len(fit.windows) == 3 and fit.windows[0][0] == pytest.approx(0.04, abs=2 / FS_HZ)


def test_cancel_stops_the_fit(case) -> None:
    from hrt_gui.errors import Cancelled

    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        fit_square_wave(case[2], case[0], cancel=token)


def test_square_wave_window_finds_levels() -> None:
    section = square_wave_window(square_drive(2.0), "x")
    assert section.low_V == pytest.approx(1.4) and section.high_V == pytest.approx(2.6)
    assert abs(section.start - 400) <= 1 and section.n_edges == 8  # 80 ms at 100 edges/s


def test_record_that_never_switches_is_named(case) -> None:
    start, _, records = case
    flat = record(np.full(1200, 2.0), np.full(1200, 3.0), source="flat.csv")
    with pytest.raises(RecordContentError, match=r"flat\.csv.*never switches"):
        fit_square_wave([records[0], flat], start)
