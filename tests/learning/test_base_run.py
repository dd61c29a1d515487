"""Which run the next iteration learns from (hrt_gui.learning.base_run)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hrt_gui.errors import InputError
from hrt_gui.learning.base_run import base_run_index


def test_best_skips_a_worse_latest_run() -> None:
    # Run 2 was worse than run 1 (scatter): learn from run 1.
    assert base_run_index([1.3, 0.5, 0.9], "best") == 1
    assert base_run_index([1.3, 0.5, 0.9], "latest") == 2
    assert base_run_index([1.3, 0.5, 0.9]) == 2  # the default is the paper's iteration


def test_unmeasured_runs_are_ignored_and_ties_take_the_latest() -> None:
    assert base_run_index([1.3, 0.5, None, math.nan], "latest") == 1
    assert base_run_index([0.5, 1.0, 0.5, None], "best") == 2


def test_bad_input_is_refused() -> None:
    with pytest.raises(InputError, match="no measured run"):
        base_run_index([None, math.nan])
    with pytest.raises(InputError, match="unknown learning base 'first'"):
        base_run_index([1.0], "first")


@given(
    st.lists(st.one_of(st.none(), st.floats(0.0, 10.0)), min_size=1).filter(
        lambda v: any(x is not None for x in v)
    )
)
def test_best_is_a_smallest_measured_error(errors: list[float | None]) -> None:
    index = base_run_index(errors, "best")
    measured = [e for e in errors if e is not None]
    assert errors[index] == min(measured)
    assert all(e is None or e > errors[index] for e in errors[index + 1 :])


def test_best_replays_the_best_runs_drive_once_then_takes_the_latest() -> None:
    # Run 0 is best; run 1 was learnt from it and came out worse: learn from 0 again.
    assert base_run_index([1.0, 1.5], "best", [None, 0]) == 0
    # The replay (run 2, also from run 0) was worse too: the drive is the suspect.
    assert base_run_index([1.0, 1.5, 1.4], "best", [None, 0, 0]) == 2
    # Without the lineage there is no limit.
    assert base_run_index([1.0, 1.5, 1.4], "best") == 0
    assert base_run_index([1.0, 1.5, 1.4], "best", [None, 0, 0], max_replays=2) == 0
