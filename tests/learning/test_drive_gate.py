"""The drive writing gate: what is on disk is what was checked (learning/safety/gate.py).

Each numbered case reproduces a way an unsafe or wrong drive file used to be written;
the files are read back with the project's reader and, for RPC III, the independent
rpc3-file package.
"""

from __future__ import annotations

import ast
import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import hrt_gui
from hrt_gui.cli import main
from hrt_gui.errors import InputError, UnsafeDriveError
from hrt_gui.io.csv_records import drive_to_csv_text, read_drive_csv, write_record_csv
from hrt_gui.io.drives import read_drive
from hrt_gui.io.model_file import read_model, write_model
from hrt_gui.io.rpc3 import DEFAULT_INT_FULL_SCALE, build_header, read_rpc3, rpc3_bytes
from hrt_gui.learning.safety.checks import DriveLimits, check_drive, window_mask
from hrt_gui.learning.safety.gate import write_checked_drive
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.record import DriveSignal
from tests.learning.helpers import make_model, rig_record

LSB_10V = 10.0 / DEFAULT_INT_FULL_SCALE


def rpc3_file_values(path) -> tuple[np.ndarray, dict]:
    """Channel 1 of an RPC III file as read by the independent rpc3-file package."""
    rpc3 = pytest.importorskip("rpc3")
    __import__("rpc3.rpc3")
    rpc3.rpc3.progressbar = False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # it warns about a partly filled last group
        channels, params = rpc3.read(str(path))
    return np.asarray(channels[0].data, dtype=np.float64), params


@pytest.fixture
def model_file(tmp_path):
    model = make_model(c1=0.7)
    path = tmp_path / "model.json"
    write_model(path, model)
    return model, path


def _first_drive(model_path, out) -> None:
    """``hrt drive constant`` at 7 m/s for 60 ms at 10 kHz (0.42 m, within the stroke)."""
    args = ["drive", "constant", "--model", str(model_path), "--velocity", "7"]
    assert main([*args, "--duration", "0.06", "--rate", "10000", "-o", str(out)]) == 0


def _iterate(model_path, drive_path, record_path, out, *extra: str) -> int:
    return main(
        [
            "iterate",
            "--model",
            str(model_path),
            "--drive",
            str(drive_path),
            "--record",
            str(record_path),
            "--velocity",
            "7",
            "--c1",
            "0.7",
            "--json",
            "-o",
            str(out),
            *extra,
        ]
    )


# ------------------------------------------------------------------ 1. convert --drive
def test_1_convert_refuses_a_drive_beyond_full_scale(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,drive_V\n0,0\n0.0001,15\n0.0002,-15\n")
    huge = tmp_path / "huge.csv"
    huge.write_text("time_s,drive_V\n0,0\n0.0001,1e6\n0.0002,0\n")
    for source in (bad, huge):
        for fmt in ("--float32", None):
            out = tmp_path / "bad.drv"
            args = ["convert", "--drive", str(source), "-o", str(out)]
            assert main(args + ([fmt] if fmt else [])) == 2
            err = capsys.readouterr().err
            assert "unsafe drive refused" in err and "exceeds full scale ±10 V" in err
            assert err.count("\n") == 1 and not out.exists()


def test_1_convert_checks_slew_and_uses_the_given_full_scale(tmp_path, capsys) -> None:
    # The default slew limit is 1e4 full scales/s = 1e5 V/s (learning.settings):
    # 0 -> 9 V in 0.1 ms (9e4 V/s) passes, 0 -> 9 V in 10 µs (9e5 V/s) is refused.
    ok = tmp_path / "ok.csv"
    ok.write_text("time_s,drive_V\n0,0\n0.0001,9\n0.0002,9\n")
    steep = tmp_path / "steep.csv"
    steep.write_text("time_s,drive_V\n0,0\n0.00001,9\n0.00002,9\n")
    assert main(["convert", "--drive", str(ok), "-o", str(tmp_path / "ok.drv")]) == 0
    capsys.readouterr()
    back, _ = rpc3_file_values(tmp_path / "ok.drv")
    assert np.max(np.abs(back - [0, 9, 9])) <= 0.5 * LSB_10V * (1 + 1e-6)
    assert main(["convert", "--drive", str(steep), "-o", str(tmp_path / "s.drv")]) == 2
    assert "slew rate" in capsys.readouterr().err
    # A 5 V full scale: 9 V is refused, and the int16 scale is 5 V / 32752.
    out = tmp_path / "fs5.drv"
    assert main(["convert", "--drive", str(ok), "-o", str(out), "--full-scale", "5"]) == 2
    assert "exceeds full scale ±5 V" in capsys.readouterr().err and not out.exists()


# ------------------------------------------------------------------ 2. mV templates
def _mv_template(drive: DriveSignal, path) -> None:
    """An RPC III drive file with its channel in mV (10 V full scale = 10000 mV)."""
    header = build_header(
        1,
        drive.dt_s,
        time_type="DRIVE",
        descriptors=["servo command"],
        units=["mV"],
        scales=[10_000.0 / DEFAULT_INT_FULL_SCALE],
    )
    path.write_bytes(rpc3_bytes(header, [drive.drive_V * 1e3]))


def test_2_iterating_an_mv_drive_writes_millivolts(tmp_path, model_file, capsys) -> None:
    model, path = model_file
    _first_drive(path, tmp_path / "d0.csv")
    d0 = read_drive_csv(tmp_path / "d0.csv")
    _mv_template(d0, tmp_path / "D0_mV.drv")
    previous = read_drive(tmp_path / "D0_mV.drv")
    assert np.max(np.abs(previous.drive_V - d0.drive_V)) <= 0.5 * LSB_10V * (1 + 1e-6)
    write_record_csv(tmp_path / "r0.csv", rig_record(previous, model))
    capsys.readouterr()
    out = tmp_path / "out.drv"
    assert _iterate(path, tmp_path / "D0_mV.drv", tmp_path / "r0.csv", out) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["safety"] == "safe"
    header = read_rpc3(out).header
    assert header["UNITS.CHAN_1"] == "mV"
    theirs_mV, _ = rpc3_file_values(out)
    template_mV, _ = rpc3_file_values(tmp_path / "D0_mV.drv")
    # The values are millivolts: the drive is about 1000 times its volts, not equal to them.
    assert np.max(np.abs(theirs_mV)) == pytest.approx(1e3 * np.max(np.abs(previous.drive_V)), 0.3)
    outside = ~window_mask(previous.time_s, tuple(summary["window_s"]))
    assert outside.sum() > 100
    np.testing.assert_array_equal(theirs_mV[outside], template_mV[outside])


def test_2_unknown_template_units_are_refused(tmp_path) -> None:
    drive = DriveSignal.uniform(np.full(100, 1.0), 1e4)
    header = build_header(
        1, drive.dt_s, time_type="DRIVE", descriptors=["d"], units=["mm"], scales=[1e-3]
    )
    (tmp_path / "t.drv").write_bytes(rpc3_bytes(header, [drive.drive_V]))
    with pytest.raises(InputError, match="must be in V or mV"):
        write_checked_drive(
            tmp_path / "o.drv", drive, None, None, DriveLimits(10.0), template=tmp_path / "t.drv"
        )
    assert not (tmp_path / "o.drv").exists()


# ------------------------------------------------------------------ 3. full scale
def test_3_a_drive_comment_does_not_set_the_full_scale(tmp_path, model_file, capsys) -> None:
    model, path = model_file
    _first_drive(path, tmp_path / "d0.csv")
    text = (tmp_path / "d0.csv").read_text()
    assert "# drive_full_scale_V: 10.0" in text
    (tmp_path / "d0.csv").write_text(
        text.replace("drive_full_scale_V: 10.0", "drive_full_scale_V: 330000")
    )
    d0 = read_drive_csv(tmp_path / "d0.csv")
    assert d0.metadata["drive_full_scale_V"] == "330000"
    write_record_csv(tmp_path / "r0.csv", rig_record(d0, model))
    capsys.readouterr()
    out = tmp_path / "d1.drv"
    assert _iterate(path, tmp_path / "d0.csv", tmp_path / "r0.csv", out) == 0
    summary = json.loads(capsys.readouterr().out)
    assert float(read_rpc3(out).header["SCALE.CHAN_1"]) == pytest.approx(10.0 / 32752, rel=1e-9)
    theirs, _ = rpc3_file_values(out)
    outside = ~window_mask(d0.time_s, tuple(summary["window_s"]))
    # Outside the window: the input drive to within half an int16 count (the CSV holds
    # doubles, the file int16), never 0 V.
    assert np.max(np.abs(theirs[outside] - d0.drive_V[outside])) <= 0.5 * LSB_10V * (1 + 1e-6)
    assert np.unique(np.round(theirs / LSB_10V)).size > 10  # not just two levels
    slew = np.max(np.abs(np.diff(theirs))) * d0.sample_rate_Hz
    assert slew <= 1e5


def test_3_template_full_scale_must_agree_with_the_machine(tmp_path) -> None:
    drive = DriveSignal.uniform(np.full(100, 1.0), 1e4)
    limits20 = DriveLimits(20.0, full_scale_confirmed=True)
    write_checked_drive(tmp_path / "t20.drv", drive, None, None, limits20)
    with pytest.raises(InputError) as caught:
        write_checked_drive(
            tmp_path / "o.drv",
            drive,
            None,
            None,
            DriveLimits(10.0),
            template=tmp_path / "t20.drv",
            machine_source="model.json",
        )
    message = str(caught.value)
    assert "t20.drv" in message and "model.json" in message and "20 V" in message
    assert not (tmp_path / "o.drv").exists()


# ------------------------------------------------------------------ 4. plausibility bound
def _model_with_full_scale(path, full_scale_V: float):
    model = make_model()
    machine = dataclasses.replace(model.machine, drive_full_scale=full_scale_V)
    # The same velocity range as the 10 V machine: only the full scale is implausible.
    slope = float(model.calibration.slope(1.0)) * 10.0 / full_scale_V
    calibration = CalibrationTable.linear(slope, full_scale_V)
    model = dataclasses.replace(model, machine=machine, calibration=calibration)
    write_model(path, model)
    return model


def test_4_an_implausible_full_scale_is_refused_unless_confirmed(tmp_path, capsys) -> None:
    model_path = tmp_path / "model.json"
    _model_with_full_scale(model_path, 1000.0)
    with pytest.raises(InputError, match="above the plausible 10 V"):
        read_model(model_path)
    assert read_model(model_path, confirmed_full_scale_V=1000.0).machine.drive_full_scale == 1000
    base = ["drive", "constant", "--model", str(model_path), "--velocity", "1"]
    base += ["--duration", "0.01", "--rate", "1000", "-o", str(tmp_path / "d.csv")]
    assert main(base) == 2
    err = capsys.readouterr().err
    assert "drive_full_scale" in err and "--confirm-full-scale 1000" in err
    assert main([*base, "--confirm-full-scale", "24"]) == 2  # another value confirms nothing
    assert not (tmp_path / "d.csv").exists()
    capsys.readouterr()
    assert main([*base, "--confirm-full-scale", "1000"]) == 0
    assert np.max(read_drive_csv(tmp_path / "d.csv").drive_V) > 10.0


def test_4_identify_refuses_an_implausible_machine_full_scale(tmp_path, capsys) -> None:
    from hrt_gui.model.parameters import reference_machine_path

    text = reference_machine_path().read_text()
    assert "drive_full_scale = 10.0" in text
    machine = tmp_path / "machine.toml"
    machine.write_text(text.replace("drive_full_scale = 10.0", "drive_full_scale = 1e6"))
    record = tmp_path / "r.csv"
    record.write_text("not read: the machine is refused first\n")
    args = ["identify", "--machine", str(machine), "--calibration", str(record)]
    args += ["--shut-valve", str(record), "--square-wave", str(record)]
    args += ["--specimen", str(record), "-o", str(tmp_path / "m.json")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "machine.toml" in err and "above the plausible 10 V" in err
    assert not (tmp_path / "m.json").exists()


def test_4_drive_limits_refuse_an_unconfirmed_implausible_full_scale() -> None:
    with pytest.raises(InputError, match="plausible"):
        DriveLimits(full_scale_V=1000.0)
    assert DriveLimits(full_scale_V=1000.0, full_scale_confirmed=True).amplitude_V == 1000.0


# ------------------------------------------------------------------ 6. window edges
@pytest.mark.parametrize("where", ["start", "end"])
def test_6_a_window_covering_the_drive_end_still_checks_the_edge(tmp_path, where) -> None:
    time_s = np.arange(1000) / 1e4
    previous = DriveSignal(time_s, np.full(time_s.size, 2.0))
    # A smooth change that is 1 V at the drive's first (or last) sample: the machine goes
    # from rest at 2 V to 3 V at once.
    ramp = np.cos(0.5 * np.pi * time_s / time_s[-1])
    change = ramp if where == "start" else ramp[::-1]
    new = DriveSignal(time_s, previous.drive_V + change)
    window = (-1.0, 0.2)  # covers the whole drive, both ends included
    limits = DriveLimits(10.0, max_slew_V_s=1e5)
    with pytest.raises(UnsafeDriveError, match="steps by 1 V at the profiling-window edge"):
        write_checked_drive(tmp_path / "d.csv", new, previous, window, limits)
    assert not (tmp_path / "d.csv").exists()
    # Fading the change in and out makes the same drive safe.
    faded = DriveSignal(time_s, previous.drive_V + change * np.sin(np.pi * time_s / time_s[-1]))
    written, report = write_checked_drive(tmp_path / "d.csv", faded, previous, window, limits)
    assert report.ok and report.max_edge_step_V < 1e-12
    np.testing.assert_array_equal(read_drive_csv(tmp_path / "d.csv").drive_V, written.drive_V)


def test_6_iterate_with_a_window_before_the_drive_start(tmp_path, model_file, capsys) -> None:
    model, path = model_file
    _first_drive(path, tmp_path / "d0.csv")
    d0 = read_drive_csv(tmp_path / "d0.csv")
    write_record_csv(tmp_path / "r0.csv", rig_record(d0, model))
    capsys.readouterr()
    out = tmp_path / "d1.csv"
    code = _iterate(path, tmp_path / "d0.csv", tmp_path / "r0.csv", out, "--window-before", "1")
    # The window reaches back to t = 0, where the model-based change is 0.74 V (measured):
    # a jump from rest. The update fades it in from zero change at t = 0 (the limits are
    # constraints of the update) and says so; the written drive passes the edge check.
    err = capsys.readouterr().err
    assert code == 0 and out.exists()
    assert "limits shaped this update" in err and "faded in" in err
    d1 = read_drive_csv(out)
    assert d1.drive_V[0] == d0.drive_V[0]
    limits = DriveLimits(float(model.machine.drive_full_scale))
    assert check_drive(d1, d0, (0.0, float(d0.time_s[-1])), limits).max_edge_step_V == 0.0


# ------------------------------------------------------------------ quantisation and clip
def test_clip_survives_quantisation(tmp_path) -> None:
    # A user limit that is not a whole number of counts: the clipped drive, rounded to
    # int16 or float32, must still be within it on disk.
    time_s = np.arange(2000) / 1e4
    previous = DriveSignal(time_s, np.zeros(time_s.size))
    bump = np.sin(np.pi * time_s / time_s[-1]) ** 2
    new = DriveSignal(time_s, 9.0 * bump)
    limits = DriveLimits(10.0, user_limit_V=7.3, max_slew_V_s=2000.0)
    for name, float32 in (("i.drv", False), ("f.drv", True), ("c.csv", False)):
        with pytest.raises(UnsafeDriveError, match="user limit"):
            write_checked_drive(tmp_path / name, new, previous, None, limits, float32=float32)
        written, report = write_checked_drive(
            tmp_path / name, new, previous, None, limits, float32=float32, clip=True
        )
        assert report.ok and report.clipped
        back = (
            read_drive_csv(tmp_path / name).drive_V
            if name.endswith(".csv")
            else rpc3_file_values(tmp_path / name)[0]
        )
        np.testing.assert_allclose(back, written.drive_V, rtol=1e-7, atol=1e-9)
        assert np.max(np.abs(written.drive_V)) <= 7.3
        assert np.max(np.abs(np.diff(written.drive_V))) * 1e4 <= 2000.0 * (1 + 1e-9)


def test_non_finite_and_float32_overflow_are_refused_or_clipped(tmp_path) -> None:
    # DriveSignal refuses NaN when built; an array changed in place afterwards can still
    # hold one, and 1e39 V is finite in float64 but infinite in float32.
    path = tmp_path / "d.drv"
    for value in (np.nan, np.inf, 1e39):
        drive = DriveSignal.uniform(np.zeros(10), 1e4)
        drive.drive_V[3] = value
        with pytest.raises(UnsafeDriveError, match=r"not finite|exceeds full scale"):
            write_checked_drive(path, drive, None, None, DriveLimits(10.0), float32=True)
        assert not path.exists()
        _, report = write_checked_drive(
            path, drive, None, None, DriveLimits(10.0), float32=True, clip=True
        )
        theirs, _ = rpc3_file_values(path)
        assert report.ok and report.clipped and np.all(np.isfinite(theirs))
        assert np.max(np.abs(theirs)) <= 10.0
        path.unlink()


def test_returned_drive_is_what_the_file_holds(tmp_path) -> None:
    drive = DriveSignal.uniform(3.0 * np.sin(np.arange(500) / 30.0), 1e4, {"iteration": "4"})
    written, _ = write_checked_drive(tmp_path / "d.drv", drive, None, None, DriveLimits(10.0))
    theirs, _ = rpc3_file_values(tmp_path / "d.drv")
    # rpc3-file scales the counts in float32: equal to its precision, and the same counts.
    np.testing.assert_allclose(written.drive_V, theirs, rtol=2e-7, atol=0)
    np.testing.assert_array_equal(np.rint(written.drive_V / LSB_10V), np.rint(theirs / LSB_10V))
    assert not np.array_equal(written.drive_V, drive.drive_V)  # int16 rounding happened
    assert written.metadata["iteration"] == "4"
    assert np.array_equal(written.time_s, drive.time_s)


def test_drive_to_csv_text_is_no_way_around_the_gate(tmp_path) -> None:
    # drive_to_csv_text is text only; the CLI reads such a file and refuses to convert it.
    unsafe = DriveSignal.uniform(np.array([0.0, 50.0, 0.0]), 1e4)
    (tmp_path / "u.csv").write_text(drive_to_csv_text(unsafe))
    args = ["convert", "--drive", str(tmp_path / "u.csv"), "-o", str(tmp_path / "u2.csv")]
    assert main(args) == 2
    assert not (tmp_path / "u2.csv").exists()


def test_a_drive_at_its_limit_is_judged_after_rounding(tmp_path) -> None:
    # 7.3 V is 23908.96 counts of 10 V / 32752: int16 rounding makes it 7.30003 V on
    # disk, over the user limit, although the drive in volts is exactly at it.
    drive = DriveSignal.uniform(np.full(50, 7.3), 1e4)
    limits = DriveLimits(10.0, user_limit_V=7.3)
    assert 7.3 / (10.0 / 32752) == pytest.approx(23908.96, abs=0.01)
    with pytest.raises(UnsafeDriveError, match="after rounding to the file's short_integer"):
        write_checked_drive(tmp_path / "d.drv", drive, None, None, limits)
    assert not (tmp_path / "d.drv").exists()
    written, report = write_checked_drive(tmp_path / "d.drv", drive, None, None, limits, clip=True)
    theirs, _ = rpc3_file_values(tmp_path / "d.drv")
    assert report.ok and np.max(theirs) <= 7.3 and np.max(written.drive_V) <= 7.3
    assert np.max(theirs) > 7.3 - 10.0 / 32752  # one count below, not clipped further
    # As CSV the same drive is exact, so nothing needs rounding or clipping.
    written, report = write_checked_drive(tmp_path / "d.csv", drive, None, None, limits)
    assert report.ok and not report.clipped and np.all(written.drive_V == 7.3)


def test_only_the_gate_puts_drive_files_on_disk() -> None:
    # Every writer goes through learning.output.write_checked_drive: the raw byte writer is
    # called nowhere else, and the unchecked writers of old are gone.
    package = Path(hrt_gui.__file__).resolve().parent
    callers: dict[str, set[str]] = {}
    for path in package.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                func = node.func
                name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
                callers.setdefault(name, set()).add(str(path.relative_to(package)))
    assert callers["write_encoded_drive"] == {"learning/safety/gate.py"}
    assert "write_drive" not in callers and "write_drive_csv" not in callers
    assert callers["write_checked_drive"] >= {
        "cli/iterate_cmd.py",
        "cli/drive_cmd.py",
        "cli/warm_start_cmd.py",
        "cli/import_cmd.py",
        "gui/backend.py",
        "learning/history.py",
    }
