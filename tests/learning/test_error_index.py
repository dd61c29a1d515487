"""Where the model-based forecast reads the last test's model error (error_index.py)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.learning.model_based.error_index import error_source_index, force_span, reindexed
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.model_based.problem import measured_test_span

N = 200
#: Last test: impact at sample 50, fracture at 120, piston at 1 mm per sample throughout.
LAST_SPAN = (50, 120)
LAST_Y = 1e-3 * np.arange(N, dtype=np.float64)
#: The new drive hits 20 samples earlier at the same speed: the same elongation 20 samples
#: earlier, and it breaks at the same elongation (sample 100).
NEW_SPAN = (30, 100)
NEW_Y = LAST_Y + 20e-3


def bump(at: int) -> np.ndarray:
    """A model error of 1.5 m/s at one sample of the last test, zero elsewhere."""
    error = np.zeros(N)
    error[at] = 1.5
    return error


def moved(mode: str, error: np.ndarray) -> np.ndarray:
    source = error_source_index(mode, N, LAST_SPAN, LAST_Y, NEW_SPAN, NEW_Y)
    return reindexed(error, source)


def test_error_at_an_elongation_appears_at_the_new_time_of_that_elongation() -> None:
    # Sample 80 of the last test is 30 mm of elongation after its impact; the new
    # forecast reaches that elongation at sample 60.
    out = moved("elongation", bump(80))
    assert np.flatnonzero(out) == pytest.approx([60])
    assert out[60] == pytest.approx(1.5)


def test_time_index_keeps_the_error_at_the_same_instant() -> None:
    out = moved("time", bump(80))
    assert np.flatnonzero(out) == pytest.approx([80])


def test_run_up_error_stays_at_its_time_and_post_break_follows_the_fracture() -> None:
    run_up = moved("elongation", bump(10))
    assert np.flatnonzero(run_up) == pytest.approx([10])
    # 10 samples after the last fracture (130) is 10 samples after the new one (110).
    after = moved("elongation", bump(130))
    assert np.flatnonzero(after) == pytest.approx([110])


def test_stalled_piston_takes_the_first_sample_at_that_position() -> None:
    y = LAST_Y.copy()
    y[70:90] = y[70]  # stalled under load for 20 samples
    y[90:] -= y[90] - y[70] - 1e-3
    source = error_source_index("elongation", N, LAST_SPAN, y, NEW_SPAN, NEW_Y)
    assert np.all(np.isfinite(source))
    assert np.all(np.diff(source[NEW_SPAN[0] : NEW_SPAN[1] + 1]) >= 0.0)


def test_impact_mode_holds_the_impact_error() -> None:
    error = np.linspace(0.0, 2.0, N)
    out = moved("impact", error)
    assert out[:30] == pytest.approx(error[:30])
    assert out[30:] == pytest.approx(np.full(N - 30, error[50]))


def test_no_test_in_either_run_keeps_the_time_index() -> None:
    source = error_source_index("elongation", N, None, LAST_Y, NEW_SPAN, NEW_Y)
    assert source == pytest.approx(np.arange(N))


def test_force_span_is_first_and_last_sample_above_threshold() -> None:
    force = np.zeros(N)
    force[40:90] = 5e3
    assert force_span(force, 1e3) == (40, 89)
    assert force_span(np.zeros(N), 1e3) is None


def test_unknown_error_index_is_refused_by_name() -> None:
    with pytest.raises(InputError, match="error_index"):
        ModelBasedOptions(error_index="position")
    with pytest.raises(ValueError, match="error index"):
        error_source_index("position", N, LAST_SPAN, LAST_Y, NEW_SPAN, NEW_Y)


def test_the_last_test_ends_at_its_break_not_where_the_load_cell_stops_ringing() -> None:
    # Loaded from sample 50 to the collapse after sample 120, then the load cell rings at
    # 2.5 kHz about zero, above the 1 kN threshold for ~4 ms (10 kHz logging). The error
    # after the fracture is read at the same time since the fracture: the span must end
    # at the break, or that time is counted from the end of the ringing.
    fs = 10e3
    t = np.arange(N) / fs
    force = np.zeros(N)
    force[50:121] = np.linspace(2e3, 60e3, 71)
    after = np.arange(N - 121) / fs
    force[121:] = 20e3 * np.exp(-after / 3e-3) * np.cos(2 * np.pi * 2.5e3 * after)
    aligned = SimpleNamespace(time_s=t, position_m=LAST_Y)
    ringing_end = force_span(force, 1e3)
    assert ringing_end is not None and ringing_end[1] > 150
    span = measured_test_span(aligned, force, slice(0, N), 1e3)
    assert span == (50, 120)
