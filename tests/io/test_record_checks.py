"""The block-wise record checks decide exactly as the element-wise ones they replaced."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrt_gui.errors import InputError
from hrt_gui.record import UNIFORM_TIME_RTOL, all_finite, check_time_axis


def reference_check(time_s: np.ndarray) -> float:
    """The element-wise check of the first version of :mod:`hrt_gui.record`."""
    if time_s.ndim != 1 or time_s.size < 2:
        raise InputError("needs at least two samples", None, "column 'time_s'")
    if not np.all(np.isfinite(time_s)):
        row = int(np.flatnonzero(~np.isfinite(time_s))[0])
        raise InputError("time is not finite", None, f"sample {row}")
    steps = np.diff(time_s)
    if np.any(steps <= 0):
        row = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise InputError("time does not increase", None, f"sample {row}")
    dt = (time_s[-1] - time_s[0]) / (time_s.size - 1)
    bad = np.abs(steps - dt) > UNIFORM_TIME_RTOL * dt
    if np.any(bad):
        row = int(np.flatnonzero(bad)[0]) + 1
        raise InputError(
            f"time is not uniformly sampled (step {steps[row - 1]:.6g} s, mean {dt:.6g} s)",
            None,
            f"sample {row}",
        )
    return float(dt)


def _outcome(check, time_s):
    try:
        return check(time_s)
    except InputError as exc:
        return str(exc)


@settings(max_examples=300, deadline=None, database=None)
@given(
    n=st.integers(0, 200_000),
    dt=st.sampled_from([1e-5, 1e-4, 3.3e-3, 1.0]),
    start=st.floats(-10.0, 10.0),
    edits=st.lists(
        st.tuples(
            st.floats(0.0, 1.0),
            st.sampled_from(
                [0.0, 0.5e-3, 0.99e-3, 1.01e-3, 2e-3, -1.0, -2.0, 0.3, np.nan, np.inf, -np.inf]
            ),
        ),
        max_size=3,
    ),
)
def test_time_axis_check_agrees_with_the_reference(n, dt, start, edits) -> None:
    time_s = start + dt * np.arange(n, dtype=np.float64)
    with np.errstate(invalid="ignore"):  # inf - inf makes a NaN sample: a case to check
        for where, relative in edits:
            if n:
                time_s[int(where * (n - 1))] += relative * dt
    assert _outcome(check_time_axis, time_s) == _outcome(reference_check, time_s)


@pytest.mark.parametrize(
    "values",
    [[], [1.0], [1e308, 1e308], [-1e308, -1e308, 5.0], [1.0, np.nan], [np.inf, -np.inf],
     [1e308, 1e308, np.inf], [0.0, -np.inf], [np.nan, np.nan]],
)  # fmt: skip
def test_all_finite_including_overflowing_sums(values) -> None:
    array = np.array(values, dtype=np.float64)
    assert all_finite(array) == bool(np.all(np.isfinite(array)))


@settings(max_examples=200, deadline=None, database=None)
@given(
    n=st.integers(1, 300_000),
    bad=st.lists(
        st.tuples(st.floats(0, 1), st.sampled_from([np.nan, np.inf, -np.inf])), max_size=2
    ),
    scale=st.sampled_from([1.0, 1e300]),
)
def test_all_finite_agrees_with_isfinite(n, bad, scale) -> None:
    array = np.random.default_rng(n).standard_normal(n) * scale
    for where, value in bad:
        array[int(where * (n - 1))] = value
    assert all_finite(array) == bool(np.all(np.isfinite(array)))


@pytest.mark.parametrize("relative", [0.5e-3, 0.99e-3, 1.01e-3, -1.0, -2.0, np.nan])
@pytest.mark.parametrize("where", [1, 65_535, 65_536, 65_537, 150_001, 199_999])
def test_time_axis_check_in_every_block(where, relative) -> None:
    # Defects at block boundaries of the block-wise pass and far into the axis, and a
    # second, smaller defect earlier: the first offending sample is reported.
    time_s = 1e-4 * np.arange(200_000, dtype=np.float64)
    time_s[where] += relative * 1e-4
    assert _outcome(check_time_axis, time_s) == _outcome(reference_check, time_s)
    time_s[where // 2] += 1.2e-3 * 1e-4
    assert _outcome(check_time_axis, time_s) == _outcome(reference_check, time_s)
