"""Property: ``--clip`` (:func:`~hrt_gui.learning.safety.checks.clip_drive`) makes every drive safe.

For any previous drive that is itself safe, any finite new drive (a drive signal holds
only finite samples; the methods' non-finite candidates are tested in test_projection.py),
any profiling window (inside, overlapping the start or the end, covering all,
empty, a single sample) and any limits (full scale, user limit, slew limit, edge-step
limit), the clipped drive passes :func:`~hrt_gui.learning.safety.checks.check_drive`. The slew
limits drawn are 100 V/s to 10 MV/s (per sample 0.01 mV to 1 kV at the rates drawn): the
projection's rounding is ~1e-15 V, far below the check's relative tolerance there.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrt_gui.learning.safety.checks import DriveLimits, check_drive, clip_drive
from hrt_gui.learning.safety.projection import project_drive
from hrt_gui.record import DriveSignal

VALUES = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@st.composite
def cases(draw: st.DrawFn) -> tuple[DriveSignal, DriveSignal, tuple[float, float], DriveLimits]:
    """A safe previous drive, an arbitrary new drive, a window and limits."""
    n = draw(st.integers(min_value=2, max_value=200))
    dt = draw(st.sampled_from([1e-5, 2e-5, 1e-4]))
    full_scale = draw(st.floats(min_value=0.5, max_value=10.0))
    limits = DriveLimits(
        full_scale_V=full_scale,
        user_limit_V=draw(st.none() | st.floats(min_value=0.1, max_value=20.0)),
        max_slew_V_s=draw(st.none() | st.floats(min_value=1e2, max_value=1e7)),
        max_edge_step_V=draw(st.none() | st.floats(min_value=1e-4, max_value=2.0)),
    )
    time_s = draw(st.floats(min_value=-0.01, max_value=0.01)) + dt * np.arange(n)
    raw_previous = np.array(draw(st.lists(VALUES, min_size=n, max_size=n)))
    # A previous drive that passed the checks as a first drive: within the amplitude and
    # slew limits (made so by the projection without a previous drive of its own).
    previous = DriveSignal(time_s, raw_previous)
    previous, first_report = clip_drive(previous, None, None, limits)
    assert first_report.ok, first_report.summary()
    if draw(st.booleans()):
        new = np.array(draw(st.lists(VALUES, min_size=n, max_size=n)))
    else:
        new = previous.drive_V + draw(st.floats(min_value=-30.0, max_value=30.0))
    duration = dt * n
    start = float(time_s[0]) + duration * draw(st.floats(min_value=-0.5, max_value=1.2))
    length = duration * draw(st.floats(min_value=0.0, max_value=1.5))
    return previous, DriveSignal(time_s, new), (start, start + length), limits


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_clip_makes_every_drive_safe(case) -> None:
    previous, new, window, limits = case
    clipped, report = clip_drive(new, previous, window, limits)
    assert report.ok, report.summary()
    # The report of clip_drive is that of check_drive on the result, judged again here.
    assert check_drive(clipped, previous, window, limits).ok


@settings(max_examples=60, deadline=None)
@given(cases())
def test_a_clipped_drive_is_a_fixed_point(case) -> None:
    """Clipping a clipped drive again changes nothing (the projection is idempotent)."""
    previous, new, window, limits = case
    once, _ = clip_drive(new, previous, window, limits)
    again, changes = project_drive(once.drive_V, previous.drive_V, once.time_s, window, limits)
    np.testing.assert_array_equal(again, once.drive_V)
    assert changes == []


def test_an_edge_step_is_faded_not_refused() -> None:
    """A constant 2 V change over the window steps 2 V at both edges: clipping fades it."""
    time_s = 1e-4 * np.arange(1000)
    previous = DriveSignal(time_s, np.full(1000, 1.0))
    new = previous.drive_V.copy()
    window = (0.02, 0.08)
    inside = (time_s >= window[0]) & (time_s <= window[1])
    new[inside] += 2.0
    limits = DriveLimits(full_scale_V=10.0, max_slew_V_s=1e5)
    assert not check_drive(DriveSignal(time_s, new), previous, window, limits).ok
    clipped, report = clip_drive(DriveSignal(time_s, new), previous, window, limits)
    assert report.ok, report.summary()
    assert any("faded" in text for text in report.clipped)
    change = clipped.drive_V - previous.drive_V
    # The middle of the window keeps the whole change; the fade is 1 ms (10 samples).
    assert change[500] == 2.0
    assert change[inside][0] == 0.0 and change[inside][-1] == 0.0
