"""Property: whatever a drive writer puts on disk is safe, read back independently.

Arbitrary drives (smooth, noisy, stepped, huge, non-finite), previous drives, profiling
windows (anywhere, also covering the start or the end), limits (any full scale, user
limits, slew limits), templates (V/mV, int16/float32), drive metadata and ``--clip`` go
through every writer: :func:`~hrt_gui.learning.safety.gate.write_checked_drive` (CLI
``iterate``/``drive``/``warm-start`` and GUI export call it), the iteration history and
its restore, and ``hrt convert --drive``. An RPC III file is decoded with the independent
``rpc3-file`` package, a CSV with the project's reader. What was written must be finite,
within the limits, bit-identical to the previous drive's file outside the window and
without a step at the window edges; what was refused must have raised
:class:`~hrt_gui.errors.UnsafeDriveError` and left no file.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from hrt_gui.cli import main
from hrt_gui.errors import UnsafeDriveError
from hrt_gui.io.csv_records import drive_to_csv_text, read_drive_csv
from hrt_gui.io.drives import read_drive
from hrt_gui.io.rpc3 import DEFAULT_INT_FULL_SCALE, build_header, read_rpc3
from hrt_gui.learning.history import IterationHistory
from hrt_gui.learning.safety.checks import DriveLimits
from hrt_gui.learning.safety.gate import write_checked_drive
from hrt_gui.record import DriveSignal

rpc3 = pytest.importorskip("rpc3")
__import__("rpc3.rpc3")

#: (suffix, data type, channel unit, header source): "template" = the previous drive's
#: file (or a header in that unit for a first drive), "fresh" = a header made from the
#: machine's full scale.
FORMATS = [
    (".csv", "CSV", "V", "fresh"),
    (".drv", "SHORT_INTEGER", "V", "fresh"),
    (".drv", "FLOATING_POINT", "V", "fresh"),
    (".drv", "SHORT_INTEGER", "V", "template"),
    (".rsp", "SHORT_INTEGER", "mV", "template"),
    (".drv", "FLOATING_POINT", "mV", "template"),
]
VOLTS_PER_UNIT = {"V": 1.0, "mV": 1e-3}
#: Relative precision of rpc3-file's float32 engineering values.
F32 = 2.0**-23


def independent_read(path: Path) -> np.ndarray:
    """The drive in a file, V: rpc3-file for RPC III, the CSV reader for CSV."""
    if path.suffix == ".csv":
        return read_drive_csv(path).drive_V
    rpc3.rpc3.progressbar = False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # it warns about a partly filled last group
        channels, params = rpc3.read(str(path))
    assert params["TIME_TYPE"] == "DRIVE"
    return np.asarray(channels[0].data, dtype=np.float64) * VOLTS_PER_UNIT[channels[0].unit]


def _header(unit: str, data_type: str, full_scale_V: float, dt_s: float) -> dict[str, str]:
    fs_in_unit = full_scale_V / VOLTS_PER_UNIT[unit]
    return build_header(
        1,
        dt_s,
        time_type="DRIVE",
        data_type=data_type,
        descriptors=["servo command"],
        units=[unit],
        scales=[fs_in_unit / DEFAULT_INT_FULL_SCALE],
    )


@st.composite
def cases(draw: st.DrawFn) -> dict:
    n = draw(st.integers(2, 400))
    dt = draw(st.sampled_from([1e-5, 1e-4, 2.5e-4]))
    full_scale = draw(st.floats(0.05, 50.0))
    user_limit = draw(st.none() | st.floats(0.01, 60.0))
    slew_fs_per_s = draw(st.none() | st.floats(10.0, 1e5))
    duration = (n - 1) * dt
    edges = [draw(st.floats(-0.5 * duration - dt, 1.5 * duration + dt)) for _ in range(2)]
    return {
        "n": n,
        "dt": dt,
        "format": draw(st.sampled_from(FORMATS)),
        "limits": DriveLimits(
            full_scale,
            user_limit_V=user_limit
            if user_limit is None
            else draw(st.sampled_from([user_limit, round(user_limit, 1) or 0.1])),
            max_slew_V_s=None if slew_fs_per_s is None else slew_fs_per_s * full_scale,
            full_scale_confirmed=full_scale > 10.0,
        ),
        "previous_level": draw(st.floats(-1.0, 1.0)),
        "has_previous": draw(st.booleans()),
        "window": None if draw(st.integers(0, 5)) == 0 else (min(edges), max(edges)),
        "change": draw(st.sampled_from(["none", "bump", "limit", "noise", "step", "huge", "nan"])),
        "size": draw(st.floats(0.0, 2.0)),
        "clip": draw(st.booleans()),
        "metadata": draw(st.sampled_from([{}, {"drive_full_scale_V": "330000"}, {"a": "b"}])),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


def _previous(case: dict, folder: Path) -> tuple[DriveSignal, Path | None]:
    """The previous drive as read back from its file (written through the gate)."""
    suffix, data_type, unit, origin = case["format"]
    limits = case["limits"]
    time_s = np.arange(case["n"]) * case["dt"]
    level = 0.9 * case["previous_level"] * limits.amplitude_V
    drive = DriveSignal(time_s, np.full(time_s.size, level))
    path = folder / f"previous{suffix}"
    template = None
    if origin == "template" and suffix != ".csv":
        template = _header(unit, data_type, limits.full_scale_V, case["dt"])
    write_checked_drive(
        path,
        drive,
        None,
        None,
        limits,
        template=template,
        float32=data_type == "FLOATING_POINT",
    )
    return read_drive(path), path


def _new_drive(case: dict, base: np.ndarray, time_s: np.ndarray) -> DriveSignal:
    rng = np.random.default_rng(case["seed"])
    amplitude = case["limits"].amplitude_V * case["size"]
    inside = np.ones(time_s.size, bool)
    if case["window"] is not None:
        inside = (time_s >= case["window"][0]) & (time_s <= case["window"][1])
    change = np.zeros(time_s.size)
    idx = np.flatnonzero(inside)
    kind = case["change"]
    if idx.size and kind == "bump":
        phase = np.linspace(0.0, np.pi, idx.size + 2)[1:-1]
        change[idx] = amplitude * np.sin(phase) ** 2
    elif idx.size and kind == "limit":
        # Up to exactly the amplitude limit: safe in volts, maybe not once rounded.
        limit = case["limits"].amplitude_V
        phase = np.linspace(0.0, np.pi, idx.size + 2)[1:-1]
        change[idx] = (1.5 * limit - base[idx]) * np.sin(phase) ** 2
        change[idx] = np.minimum(base[idx] + change[idx], limit) - base[idx]
    elif kind == "noise":
        change = amplitude * rng.standard_normal(time_s.size) * np.where(inside, 1.0, 0.01)
    elif kind == "step":
        change[time_s.size // 2 :] = amplitude
    elif kind == "huge":
        change[rng.integers(time_s.size)] = 1e6 * (1 + amplitude)
    drive = DriveSignal(time_s, base + change, dict(case["metadata"]))
    if kind == "nan":
        drive.drive_V[rng.integers(time_s.size)] = rng.choice([np.nan, np.inf, -np.inf])
    return drive


def _assert_safe_on_disk(
    path: Path,
    case: dict,
    written: DriveSignal,
    previous_path: Path | None,
) -> None:
    limits = case["limits"]
    values = independent_read(path)
    n = case["n"]
    assert values.size == n
    assert np.all(np.isfinite(values))
    rounding = 2.0 * F32 * limits.amplitude_V  # rpc3-file's float32 view of the counts
    assert np.max(np.abs(values)) <= limits.amplitude_V * (1 + 1e-9) + rounding
    np.testing.assert_allclose(values, written.drive_V, rtol=2 * F32, atol=1e-300)
    if limits.max_slew_V_s is not None and n > 1:
        slew = np.max(np.abs(np.diff(values))) / case["dt"]
        assert slew <= limits.max_slew_V_s * (1 + 1e-9) + 2 * rounding / case["dt"]
    _, data_type, unit, _ = case["format"]
    if data_type == "SHORT_INTEGER":
        # The int16 scale is the machine's full scale, whatever the drive's metadata says.
        scale = float(read_rpc3(path).header["SCALE.CHAN_1"]) * VOLTS_PER_UNIT[unit]
        assert scale * DEFAULT_INT_FULL_SCALE == pytest.approx(limits.full_scale_V, rel=1e-8)
    if previous_path is None or case["window"] is None:
        return
    before = independent_read(previous_path)
    time_s = np.arange(n) * case["dt"]
    start, end = case["window"]
    inside = (time_s >= start) & (time_s <= end)
    # Outside the window: the very values of the previous drive's file.
    np.testing.assert_array_equal(values[~inside], before[~inside])
    idx = np.flatnonzero(inside)
    if idx.size:
        for edge in (idx[0], idx[-1]):
            assert abs(values[edge] - before[edge]) <= limits.edge_step_V * (1 + 1e-9) + rounding


def _check_restore(history: IterationHistory, index: int, path: Path) -> None:
    """Restoring a stored drive to another format goes through the gate again.

    A drive that was safe as exact CSV may be refused as int16 or float32, when rounding
    to the file's resolution would take a sample at the limit over it.
    """
    try:
        back, _ = history.restore(index, path)
    except UnsafeDriveError:
        event("history: restore refused")
        assert not path.exists()
        return
    np.testing.assert_allclose(independent_read(path), back.drive_V, rtol=2 * F32)
    stored = read_drive_csv(history.folder / history.entry(index).drive_file)
    amplitude = history.limits.amplitude_V
    assert np.max(np.abs(back.drive_V)) <= amplitude * (1 + 1e-9)
    # Restored as int16 at the machine's full scale: within half a count of the stored drive.
    half_count = 0.5 * history.limits.full_scale_V / DEFAULT_INT_FULL_SCALE
    np.testing.assert_allclose(back.drive_V, stored.drive_V, rtol=0, atol=half_count * (1 + 1e-6))


def _through_gate(case: dict, folder: Path, writer: str) -> None:
    suffix, data_type, _, origin = case["format"]
    previous, previous_path = _previous(case, folder)
    if not case["has_previous"]:
        previous, previous_path = None, None
    time_s = np.arange(case["n"]) * case["dt"]
    base = np.zeros(case["n"]) if previous is None else previous.drive_V
    drive = _new_drive(case, base, time_s)
    window = case["window"] if previous is not None else None
    out = folder / f"out{suffix}"
    template = folder / f"previous{suffix}" if origin == "template" and suffix != ".csv" else None
    history = None
    if writer == "history":
        history = IterationHistory(folder / "history", case["limits"])
        if previous is not None:
            history.add_drive(previous)
        out = history.folder / f"drive_{len(history.entries):03d}.csv"
    try:
        if history is not None:
            entry, _ = history.add_drive(
                drive, parent=None if previous is None else 0, window=window, clip=case["clip"]
            )
            assert history.folder / entry.drive_file == out
            written = read_drive_csv(out)
            _check_restore(history, entry.index, folder / f"restored{suffix}")
        else:
            written, _ = write_checked_drive(
                out,
                drive,
                previous,
                window,
                case["limits"],
                clip=case["clip"],
                template=template,
                float32=data_type == "FLOATING_POINT",
            )
    except UnsafeDriveError:
        event(f"{writer}: refused")
        assert not out.exists()
        return
    event(f"{writer}: written, {case['change']}")
    if history is not None:
        case = {**case, "format": (".csv", "CSV", "V", "fresh")}
        previous_path = None if previous is None else history.folder / "drive_000.csv"
    _assert_safe_on_disk(out, {**case, "window": window}, written, previous_path)


SETTINGS = settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)


@SETTINGS
@given(case=cases())
def test_whatever_the_gate_writes_is_safe_on_disk(case: dict) -> None:
    with tempfile.TemporaryDirectory() as folder:
        _through_gate(case, Path(folder), "gate")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=cases())
def test_whatever_the_history_writes_is_safe_on_disk(case: dict) -> None:
    with tempfile.TemporaryDirectory() as folder:
        _through_gate(case, Path(folder), "history")


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=cases())
def test_whatever_convert_writes_is_safe_on_disk(case: dict) -> None:
    # hrt convert --drive: no previous drive; full scale from --full-scale (confirmed when
    # above 10 V), checked for finiteness, amplitude and the default slew limit.
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        suffix, data_type, _, _ = case["format"]
        time_s = np.arange(case["n"]) * case["dt"]
        drive = _new_drive({**case, "window": None}, np.zeros(case["n"]), time_s)
        if not np.all(np.isfinite(drive.drive_V)):
            return  # a CSV cannot hold NaN (the reader refuses it): covered above
        source = folder / "in.csv"
        source.write_text(drive_to_csv_text(drive))
        out = folder / f"out{suffix}"
        full_scale = case["limits"].full_scale_V
        args = ["convert", "--drive", str(source), "-o", str(out), "--full-scale", repr(full_scale)]
        if full_scale > 10.0:
            args += ["--confirm-full-scale", repr(full_scale)]
        if data_type == "FLOATING_POINT":
            args.append("--float32")
        code = main(args)
        if code != 0:
            event("convert: refused")
            assert code == 2 and not out.exists()
            return
        event("convert: written")
        limits = DriveLimits(
            full_scale, max_slew_V_s=1e4 * full_scale, full_scale_confirmed=full_scale > 10
        )
        convert_case = {**case, "limits": limits, "window": None}
        fmt = (suffix, data_type, "V", "fresh")
        written = DriveSignal(time_s, independent_read(out))
        _assert_safe_on_disk(out, {**convert_case, "format": fmt}, written, None)
