"""The nonlinear method (Section 5.2), its velocity variant and the combination."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrt_gui.errors import RecordContentError, UnsafeDriveError
from hrt_gui.io.csv_records import read_drive_csv
from hrt_gui.learning import IterationSettings, constant_drive, iterate
from hrt_gui.learning.methods import resolve_method
from hrt_gui.learning.safety.checks import check_drive, window_mask
from hrt_gui.learning.safety.gate import write_checked_drive
from hrt_gui.learning.settings import default_limits
from hrt_gui.record import Record
from tests.learning.helpers import e_max, rig_record

TARGET = 3.0


@pytest.fixture(scope="module")
def first_run(model):
    drive = constant_drive(model, TARGET, 0.08, 10_000.0)
    return drive, rig_record(drive, model)


def test_nonlinear_inverse_drive_changes_only_inside_the_window(model, first_run) -> None:
    drive, record = first_run
    result = iterate("nonlinear", model, drive, record, TARGET)
    assert result.method == "nonlinear" and result.safety.ok, result.safety.summary()
    outside = ~window_mask(drive.time_s, result.window)
    assert np.array_equal(result.drive.drive_V[outside], drive.drive_V[outside])
    change = result.drive.drive_V - drive.drive_V
    inside = np.flatnonzero(~outside)
    # Smooth entry and exit (the raised-cosine fade), a real change in between.
    assert abs(change[inside[0]]) < 0.02 and abs(change[inside[-1]]) < 0.02
    assert np.max(np.abs(change)) > 0.3
    assert result.details["inverse_invalid_samples"] == 0


def test_nonlinear_first_iteration_reduces_the_error(model, first_run) -> None:
    # The rig is not the nonlinear model (its actuator is eq. 16 with the datasheet's
    # load factor), so one step cannot be perfect, but it must clearly help.
    drive, record = first_run
    result = iterate("nonlinear", model, drive, record, TARGET)
    assert e_max(TARGET, rig_record(result.drive, model)) < 0.5 * e_max(TARGET, record)


def test_velocity_variant_moves_the_drive_with_the_fraction(model, first_run) -> None:
    drive, record = first_run
    plain = iterate("nonlinear", model, drive, record, TARGET).drive.drive_V
    small = iterate(
        "nonlinear-velocity", model, drive, record, TARGET, IterationSettings(velocity_fraction=0.2)
    )
    large = iterate(
        "nonlinear-velocity", model, drive, record, TARGET, IterationSettings(velocity_fraction=0.6)
    )
    assert small.method == "nonlinear-velocity"
    d_small = np.max(np.abs(small.drive.drive_V - plain))
    d_large = np.max(np.abs(large.drive.drive_V - plain))
    assert 0.0 < d_small < d_large


def test_nonlinear_then_linear_switches_after_the_nonlinear_iterations(model, first_run) -> None:
    drive, record = first_run
    settings = IterationSettings(c1=0.5, nonlinear_iterations=2)
    methods = []
    for _ in range(3):
        result = iterate("nonlinear-then-linear", model, drive, record, TARGET, settings)
        methods.append(result.method)
        drive = result.drive
        record = rig_record(drive, model)
    assert methods == ["nonlinear", "nonlinear", "linear"]
    assert resolve_method("nonlinear-then-linear", drive, settings) == "linear"
    assert drive.metadata["iteration"] == "3"


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    impact=st.floats(min_value=0.015, max_value=0.06),
    duration=st.floats(min_value=0.0005, max_value=0.01),
    peak=st.floats(min_value=2e3, max_value=3e5),
    dip=st.floats(min_value=-5.0, max_value=2.9),
    method=st.sampled_from(["nonlinear", "nonlinear-velocity"]),
    clip=st.booleans(),
)
def test_no_record_makes_the_nonlinear_methods_write_an_unsafe_drive(
    tmp_path, model, impact, duration, peak, dip, method, clip
) -> None:
    drive = constant_drive(model, TARGET, 0.08, 10_000.0)
    t = drive.time_s
    loaded = (t >= impact) & (t <= impact + duration)
    phase = np.clip((t - impact) / duration, 0.0, 1.0)
    velocity = np.where(loaded, TARGET - (TARGET - dip) * np.sin(np.pi * phase), TARGET)
    record = Record(t, drive.drive_V, -0.1 + np.cumsum(velocity) / 1e4, np.where(loaded, peak, 0.0))
    path = tmp_path / "next.csv"
    path.unlink(missing_ok=True)
    limits = default_limits(10.0)
    try:
        result = iterate(method, model, drive, record, TARGET, clip=clip)
        write_checked_drive(
            path, result.drive, drive, result.window, limits, clip=clip, overwrite=True
        )
    except (UnsafeDriveError, RecordContentError):
        assert not path.exists()
        return
    assert check_drive(read_drive_csv(path), drive, result.window, limits).ok
