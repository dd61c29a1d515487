"""Drive safety: each of the five checks can fail, clipping is reported, and no path that
writes a drive ever writes an unsafe one (property-based, hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hrt_gui.errors import InputError, UnsafeDriveError
from hrt_gui.io.csv_records import read_drive_csv
from hrt_gui.learning.safety.checks import (
    DriveLimits,
    check_drive,
    clip_drive,
    ensure_safe,
    window_mask,
)
from hrt_gui.learning.safety.gate import write_checked_drive
from hrt_gui.record import DriveSignal

RATE = 10_000.0
LIMITS = DriveLimits(full_scale_V=10.0, max_slew_V_s=1e5)


def _drive(values) -> DriveSignal:
    return DriveSignal.uniform(np.asarray(values, dtype=float), RATE)


def _previous(n: int = 400, level: float = 2.0) -> DriveSignal:
    return _drive(np.full(n, level))


WINDOW = (0.01, 0.03)


def _smooth_change(previous: DriveSignal, amplitude: float) -> DriveSignal:
    t = previous.time_s
    mask = window_mask(t, WINDOW)
    bump = np.zeros_like(t)
    phase = (t[mask] - WINDOW[0]) / (WINDOW[1] - WINDOW[0])
    bump[mask] = amplitude * np.sin(np.pi * phase) ** 2
    return _drive(np.where(mask, previous.drive_V + bump, previous.drive_V))


def test_a_smooth_change_inside_the_window_is_safe() -> None:
    previous = _previous()
    report = check_drive(_smooth_change(previous, 3.0), previous, WINDOW, LIMITS)
    assert report.ok, report.summary()
    assert report.summary() == "safe"


@pytest.mark.parametrize(
    ("mutate", "words"),
    [
        (lambda d: d.__setitem__(50, np.nan), "not finite"),
        (lambda d: d.__setitem__(200, 10.5), "exceeds full scale"),
        (lambda d: d.__setitem__(50, d[50] + 1e-12), "outside the profiling window"),
    ],
)
def test_each_check_can_fail(mutate, words) -> None:
    previous = _previous()
    values = _smooth_change(previous, 1.0).drive_V.copy()
    mutate(values)
    report = check_drive(
        DriveSignal(previous.time_s, values) if np.all(np.isfinite(values)) else _raw(values),
        previous,
        WINDOW,
        LIMITS,
    )
    assert not report.ok
    assert words in report.summary()


def _raw(values) -> DriveSignal:
    # DriveSignal refuses NaN on construction; build one the way a buggy method might.
    drive = _drive(np.zeros(len(values)))
    drive.drive_V = np.asarray(values)
    return drive


def test_user_limit_slew_and_window_edge_steps_are_refused() -> None:
    previous = _previous()
    changed = _smooth_change(previous, 4.0)
    tight = DriveLimits(full_scale_V=10.0, user_limit_V=5.0)
    assert "user limit ±5 V" in check_drive(changed, previous, WINDOW, tight).summary()
    jump = previous.drive_V.copy()
    jump[150:] += 0.0
    jump[150] += 5.0  # 5 V in one sample at 10 kHz: 50 kV/s up and down
    slow = DriveLimits(full_scale_V=10.0, max_slew_V_s=1e4)
    assert "slew rate" in check_drive(_drive(jump), previous, WINDOW, slow).summary()
    step = np.where(window_mask(previous.time_s, WINDOW), previous.drive_V + 0.5, previous.drive_V)
    report = check_drive(_drive(step), previous, WINDOW, LIMITS)
    assert "steps by 0.5 V at the profiling-window edge" in report.summary()


def test_length_or_rate_change_is_refused() -> None:
    previous = _previous()
    assert "samples" in check_drive(_previous(399), previous, WINDOW, LIMITS).summary()
    other_rate = DriveSignal.uniform(previous.drive_V, 20_000.0)
    assert "time axis" in check_drive(other_rate, previous, WINDOW, LIMITS).summary()


def test_clip_reports_what_it_changed_and_result_is_safe() -> None:
    previous = _previous()
    values = _smooth_change(previous, 12.0).drive_V.copy()
    values[10] += 1.0  # outside the window
    clipped, report = clip_drive(_drive(values), previous, WINDOW, LIMITS)
    assert report.ok, report.summary()
    text = report.summary()
    assert "clipped to ±10 V" in text and "outside the window restored" in text
    assert np.array_equal(clipped.drive_V[:100], previous.drive_V[:100])


def test_ensure_safe_refuses_unless_asked_to_clip() -> None:
    previous = _previous()
    unsafe = _smooth_change(previous, 12.0)
    with pytest.raises(UnsafeDriveError, match="exceeds full scale"):
        ensure_safe(unsafe, previous, WINDOW, LIMITS)
    safe, report = ensure_safe(unsafe, previous, WINDOW, LIMITS, clip=True)
    assert report.ok and report.clipped
    assert np.max(np.abs(safe.drive_V)) <= 10.0


def test_clipping_cannot_rescue_an_unsafe_previous_drive(tmp_path) -> None:
    previous = _previous(level=11.0)  # the previous drive is itself beyond full scale
    new = _drive(previous.drive_V.copy())
    with pytest.raises(UnsafeDriveError):
        write_checked_drive(tmp_path / "d.csv", new, previous, WINDOW, LIMITS, clip=True)
    assert not (tmp_path / "d.csv").exists()


def test_invalid_limits_are_input_errors() -> None:
    with pytest.raises(InputError):
        DriveLimits(full_scale_V=0.0)
    with pytest.raises(InputError):
        DriveLimits(full_scale_V=10.0, max_slew_V_s=float("nan"))


# -- property: whatever goes in, what is written is safe ------------------------------------
_values = st.one_of(
    st.floats(min_value=-50.0, max_value=50.0),
    st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1e-12]),
)


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    change=arrays(np.float64, 120, elements=_values),
    level=st.floats(min_value=-9.0, max_value=9.0),
    start=st.integers(min_value=0, max_value=119),
    length=st.integers(min_value=0, max_value=119),
    clip=st.booleans(),
    user_limit=st.one_of(st.none(), st.floats(min_value=0.5, max_value=20.0)),
    slew=st.one_of(st.none(), st.floats(min_value=100.0, max_value=1e6)),
    use_window=st.booleans(),
)
def test_no_unsafe_drive_is_ever_written(
    tmp_path, change, level, start, length, clip, user_limit, slew, use_window
) -> None:
    previous = _drive(np.full(120, level))
    t = previous.time_s
    window = (t[start], t[min(119, start + length)]) if use_window else None
    limits = DriveLimits(full_scale_V=10.0, user_limit_V=user_limit, max_slew_V_s=slew)
    new = _raw(previous.drive_V + change)
    path = tmp_path / "out.csv"
    path.unlink(missing_ok=True)
    try:
        write_checked_drive(path, new, previous, window, limits, clip=clip, overwrite=True)
    except UnsafeDriveError:
        assert not path.exists()
        return
    written = read_drive_csv(path)
    report = check_drive(written, previous, window, limits)
    assert report.ok, report.summary()


def test_a_window_between_samples_clips_without_error() -> None:
    previous = _previous(100)
    window = (0.00101, 0.00109)  # no sample of the 10 kHz grid lies inside
    changed = _drive(previous.drive_V + 0.5)
    clipped, report = clip_drive(changed, previous, window, LIMITS)
    assert report.ok and np.array_equal(clipped.drive_V, previous.drive_V)
    assert "outside the window restored" in report.summary()
