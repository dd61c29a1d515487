"""The linear method (Section 4.2) on an independent rig, its window, alignment and safety."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrt_gui.errors import RecordContentError, UnsafeDriveError
from hrt_gui.learning import IterationSettings, constant_drive, iterate
from hrt_gui.learning.alignment.grid import align_record, estimate_offset
from hrt_gui.learning.safety.checks import check_drive, window_mask
from hrt_gui.learning.safety.gate import write_checked_drive
from hrt_gui.learning.settings import default_limits, edge_taper
from hrt_gui.record import Record
from tests.learning.helpers import e_max, rig_record

TARGET = 3.0


@pytest.fixture(scope="module")
def first_run(model):
    drive = constant_drive(model, TARGET, 0.08, 10_000.0)
    return drive, rig_record(drive, model)


def test_three_iterations_reduce_the_error_monotonically(model, first_run) -> None:
    drive, record = first_run
    errors = [e_max(TARGET, record)]
    for _ in range(3):
        result = iterate("linear", model, drive, record, TARGET, IterationSettings(c1=0.7))
        assert result.safety.ok, result.safety.summary()
        drive = result.drive
        record = rig_record(drive, model)
        errors.append(e_max(TARGET, record))
    # Initial dip of the rig (elastic 60 kN specimen at 3 m/s) is about 1 m/s; the paper's
    # expectation after three iterations is 15-20 % of it (Section 2).
    assert errors[0] > 0.3
    assert all(b < a for a, b in itertools.pairwise(errors)), errors
    assert errors[-1] <= 0.25 * errors[0], errors


def test_drive_is_bit_identical_outside_the_window_and_enters_it_smoothly(model, first_run) -> None:
    drive, record = first_run
    result = iterate("linear", model, drive, record, TARGET)
    outside = ~window_mask(drive.time_s, result.window)
    assert np.array_equal(result.drive.drive_V[outside], drive.drive_V[outside])
    assert np.array_equal(result.drive.time_s, drive.time_s)
    assert np.any(result.correction != 0.0)
    change = result.drive.drive_V - drive.drive_V
    inside = np.flatnonzero(~outside)
    assert abs(change[inside[0]]) < 0.01 and abs(change[inside[-1]]) < 0.01
    assert check_drive(result.drive, drive, result.window, default_limits(10.0)).ok


def test_window_is_the_test_widened_by_the_settings(model, first_run) -> None:
    drive, record = first_run
    force = np.interp(drive.time_s, record.time_s, record.force_N)
    loaded = drive.time_s[force > 1000.0]
    default = iterate("linear", model, drive, record, TARGET).window
    assert default[0] == pytest.approx(loaded[0] - 0.010, abs=1e-4)
    assert default[1] == pytest.approx(loaded[-1] + 0.005, abs=1e-4)
    wide = IterationSettings(window_before_s=0.02, window_after_s=0.001)
    window = iterate("linear", model, drive, record, TARGET, wide).window
    assert window[0] == pytest.approx(loaded[0] - 0.020, abs=1e-4)
    assert window[1] == pytest.approx(loaded[-1] + 0.001, abs=1e-4)


def test_a_slow_test_gets_a_positive_correction_before_the_impact(model, first_run) -> None:
    drive, record = first_run
    result = iterate("linear", model, drive, record, TARGET)
    force = np.interp(drive.time_s, record.time_s, record.force_N)
    impact = drive.time_s[np.argmax(force > 1000.0)]
    # The correction is advanced by the valve delay: it rises before the impact.
    before = (drive.time_s > impact - 0.002) & (drive.time_s < impact + 0.0005)
    assert result.correction[before].max() > 0.2


def test_larger_c1_gives_a_larger_correction_under_load(model, first_run) -> None:
    drive, record = first_run
    small = iterate("linear", model, drive, record, TARGET, IterationSettings(c1=0.0))
    large = iterate("linear", model, drive, record, TARGET, IterationSettings(c1=1.0))
    assert np.max(large.correction) > np.max(small.correction)
    assert small.details["c1"] == 0.0 and large.details["c1"] == 1.0


def test_record_rate_and_start_do_not_matter(model) -> None:
    drive = constant_drive(model, TARGET, 0.08, 10_000.0)
    fast = rig_record(drive, model, rate_Hz=20_000.0, pretrigger_s=0.005)
    slow = rig_record(drive, model, rate_Hz=10_000.0, pretrigger_s=0.0, start_position_m=0.05)
    a = iterate("linear", model, drive, fast, TARGET).correction
    b = iterate("linear", model, drive, slow, TARGET).correction
    assert np.max(np.abs(a - b)) < 0.05 * np.max(np.abs(a))


def test_alignment_by_drive_channel_finds_the_offset(model) -> None:
    drive = constant_drive(model, TARGET, 0.08, 10_000.0)
    record = rig_record(drive, model, pretrigger_s=0.005)
    # A logger whose clock starts at its own trigger: shift the whole time axis.
    shifted = Record(
        record.time_s + 0.0123,
        record.drive_V,
        record.position_m,
        record.force_N,
        source="shifted logger",
    )
    # Within half a drive sample (the drive's 0 V -> level step is the only feature).
    assert estimate_offset(shifted, drive) == pytest.approx(0.0123, abs=5e-5)
    aligned = align_record(shifted, drive, align="drive")
    reference = align_record(record, drive)
    assert np.allclose(aligned.velocity_m_s, reference.velocity_m_s, atol=0.05)


def test_records_without_a_test_or_with_the_wrong_sign_are_refused(model, first_run) -> None:
    drive, record = first_run
    empty = Record(record.time_s, record.drive_V, record.position_m, np.zeros(record.n_samples))
    with pytest.raises(RecordContentError, match="no force above the threshold"):
        iterate("linear", model, drive, empty, TARGET)
    flipped = Record(record.time_s, record.drive_V, -record.position_m, record.force_N)
    with pytest.raises(RecordContentError, match="sign conventions"):
        iterate("linear", model, drive, flipped, TARGET)


def test_edge_taper_is_zero_outside_and_rises_gently() -> None:
    t = np.arange(1000) / 10_000.0
    weights = edge_taper(t, (0.02, 0.06), 0.001)
    mask = window_mask(t, (0.02, 0.06))
    assert np.all(weights[~mask] == 0.0)
    assert np.all(weights[mask] > 0.0) and weights[mask].max() == 1.0
    assert weights[mask][0] < 0.03 and np.max(np.abs(np.diff(weights))) < 0.25


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    impact=st.floats(min_value=0.005, max_value=0.07),
    duration=st.floats(min_value=0.0002, max_value=0.02),
    peak=st.floats(min_value=1.5e3, max_value=2e6),
    dip=st.floats(min_value=-50.0, max_value=2.9),
    noise=st.floats(min_value=0.0, max_value=1e-3),
    c1=st.floats(min_value=0.0, max_value=5.0),
    clip=st.booleans(),
)
def test_no_record_makes_the_linear_method_write_an_unsafe_drive(
    tmp_path, model, impact, duration, peak, dip, noise, c1, clip
) -> None:
    # Arbitrary tests (wild forces, velocity dips, LVDT noise, absurd c1) through the
    # public iterate-and-write path: a file appears only if it is safe.
    drive = constant_drive(model, TARGET, 0.08, 10_000.0)
    t = drive.time_s
    loaded = (t >= impact) & (t <= impact + duration)
    velocity = np.where(
        loaded, TARGET - (TARGET - dip) * np.sin(np.pi * (t - impact) / duration), TARGET
    )
    position = np.cumsum(velocity) / 10_000.0
    position += noise * np.random.default_rng(1).standard_normal(t.size)
    record = Record(t, drive.drive_V, position, np.where(loaded, peak, 0.0))
    path = tmp_path / "next.csv"
    path.unlink(missing_ok=True)
    try:
        result = iterate(
            "linear", model, drive, record, TARGET, IterationSettings(c1=c1), clip=clip
        )
        write_checked_drive(
            path,
            result.drive,
            drive,
            result.window,
            default_limits(10.0),
            clip=clip,
            overwrite=True,
        )
    except (UnsafeDriveError, RecordContentError):
        assert not path.exists()
        return
    from hrt_gui.io.csv_records import read_drive_csv

    assert check_drive(read_drive_csv(path), drive, result.window, default_limits(10.0)).ok


def test_a_target_profile_equals_the_same_target_sampled_on_the_grid(model, first_run) -> None:
    drive, record = first_run
    profile_t = np.array([0.0, 0.03, 0.08])
    profile_v = np.array([3.0, 3.0, 3.3])
    sampled = np.interp(drive.time_s, profile_t, profile_v)
    a = iterate("linear", model, drive, record, profile_v, target_time_s=profile_t)
    b = iterate("linear", model, drive, record, sampled)
    assert np.array_equal(a.drive.drive_V, b.drive.drive_V)
    # A rising target asks for more drive than the constant one where they differ.
    constant = iterate("linear", model, drive, record, TARGET)
    assert np.sum(a.correction) > np.sum(constant.correction)
