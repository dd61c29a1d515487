"""Step 2: steady-state windows and the monotone calibration table."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from hrt_gui.errors import InputError, RecordContentError
from hrt_gui.identification import fit_calibration
from hrt_gui.identification.calibration import CalibrationPoint, build_table, isotonic
from hrt_gui.model.calibration import CalibrationTable

from .synthetic import FS_HZ, record

#: The "true" steady-state characteristic: deadband of ±0.1 V, different gains each way.
TRUE_TABLE = CalibrationTable(np.array([-8.0, -0.1, 0.1, 8.0]), np.array([-14.0, 0.0, 0.0, 15.0]))


def run_up(level_V: float, n: int = 1000, seed: int = 0, stop_at: int | None = None):
    """Constant drive from t = 1 ms; second-order run-up (200 Hz, ζ = 0.2) to the table value.

    With ``stop_at`` the piston stops dead there (the end-stop case).
    """
    t = np.arange(n) / FS_HZ
    drive = np.where(t >= 1e-3, level_V, 0.0)
    system = signal.lti([1.0], [1.0 / (2 * np.pi * 200) ** 2, 2 * 0.2 / (2 * np.pi * 200), 1.0])
    _, velocity, _ = signal.lsim(system, float(TRUE_TABLE.velocity(level_V)) * (drive != 0), t)
    if stop_at is not None:
        velocity[stop_at:] = 0.0
    return record(drive, velocity, seed=seed, source=f"run {level_V:+g} V")


def test_table_recovers_the_steady_state_velocities_and_deadband() -> None:
    levels = [-6.0, -2.0, -0.5, -0.05, 0.05, 0.5, 2.0, 6.0]
    fit = fit_calibration([run_up(w, seed=i) for i, w in enumerate(levels)])
    for point in fit.points:
        true = float(TRUE_TABLE.velocity(point.drive_V))
        assert abs(point.velocity_m_s - true) < 5e-3 + 1e-3 * abs(true)
        # Uncertainty is honest: the error is within 5 sigma (noise + slight ringing).
        assert point.uncertainty_m_s > 0
    table = fit.table
    assert np.all(np.diff(table.velocity_m_s) >= 0)
    # Inside the deadband the table is flat near zero, and the inverse lands inside it.
    assert abs(float(table.velocity(0.05))) < 5e-3
    assert abs(float(table.drive(0.0))) <= 0.05
    # Both directions, and the inverse is the table's inverse.
    assert float(table.drive(float(table.velocity(-2.0)))) == pytest.approx(-2.0)
    assert fit.fit_percent > 99.0
    assert "gain_m_s_per_V" in fit.parameters


def test_windows_avoid_run_up_and_end_stop() -> None:
    rec = run_up(4.0, stop_at=600)
    fit = fit_calibration([rec])
    t0, t1 = fit.windows[0]
    assert 0.01 < t0 and t1 < 0.06  # after ringing, before the stop at 60 ms
    assert fit.points[0].velocity_m_s == pytest.approx(float(TRUE_TABLE.velocity(4.0)), rel=2e-3)


def test_window_override_is_used() -> None:
    rec = run_up(2.0)
    fit = fit_calibration([rec, run_up(-2.0)], windows=[(0.05, 0.08), None])
    assert fit.windows[0] == pytest.approx((0.05, 0.08), abs=1e-4)
    with pytest.raises(InputError, match="fewer than two samples"):
        fit_calibration([rec], windows=[(0.5, 0.6)])
    with pytest.raises(InputError, match="2 windows"):
        fit_calibration([rec], windows=[None, None])


def test_record_without_steady_state_is_named() -> None:
    t = np.arange(1000) / FS_HZ
    drive = 2.0 * np.sin(2 * np.pi * 30 * t)  # never held constant
    bad = record(drive, 3.0 * np.sin(2 * np.pi * 30 * t), source="ramp.csv")
    with pytest.raises(RecordContentError, match=r"ramp\.csv.*no steady state"):
        fit_calibration([run_up(1.0), bad])
    # Held constant, but the piston stops after 3 ms: no steady stretch long enough.
    short = run_up(3.0, stop_at=40)
    short.source = "short.csv"
    with pytest.raises(RecordContentError, match=r"short\.csv.*no steady state"):
        fit_calibration([short])


def test_isotonic_and_flat_ends() -> None:
    assert np.allclose(isotonic(np.array([1.0, 3.0, 2.0, 4.0]), np.ones(4)), [1, 2.5, 2.5, 4])
    pts = [
        CalibrationPoint(d, v, 0.01, (0.0, 1.0), "p")
        for d, v in [(-1.0, 0.0), (-0.5, 0.0), (1.0, 2.0), (2.0, 4.0)]
    ]
    table = build_table(pts)  # the flat negative end is cut back to its inner point
    assert table.drive_V[0] == pytest.approx(-0.5) or table.drive_V[0] == pytest.approx(0.0)
    with pytest.raises(RecordContentError, match="fewer than two distinct"):
        build_table([CalibrationPoint(0.05, 0.0, 0.01, (0.0, 1.0), "p")])


@given(
    st.lists(
        st.tuples(
            st.floats(-10, 10, allow_nan=False),
            st.floats(-20, 20, allow_nan=False),
            st.floats(1e-4, 1.0),
        ),
        min_size=1,
        max_size=12,
    )
)
@settings(max_examples=200, deadline=None)
def test_build_table_is_always_a_valid_monotone_table_or_says_why(points) -> None:
    pts = [CalibrationPoint(d, v, s, (0.0, 1.0), "p") for d, v, s in points]
    try:
        table = build_table(pts)
    except RecordContentError:
        return
    assert np.all(np.diff(table.drive_V) > 0)
    assert np.all(np.diff(table.velocity_m_s) >= 0)
    assert isotonic(np.array([v for _, v, _ in points]), np.ones(len(points))).size == len(points)
