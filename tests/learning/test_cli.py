"""``hrt drive`` and ``hrt iterate`` end to end, on records from an independent script."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.io.csv_records import read_drive_csv, write_record_csv
from hrt_gui.io.model_file import write_model
from hrt_gui.learning.history import IterationHistory
from hrt_gui.learning.safety.checks import window_mask
from tests.learning.helpers import e_max, make_model, rig_record

TARGET = 3.0


@pytest.fixture
def model_file(tmp_path):
    model = make_model(c1=0.7)
    path = tmp_path / "model.json"
    write_model(path, model)
    return model, path


def _constant_drive(model_path, drive_path) -> int:
    """``hrt drive constant`` at 3 m/s for 80 ms at 10 kHz; returns the exit code."""
    return main(
        [
            "drive",
            "constant",
            "--model",
            str(model_path),
            "--velocity",
            "3",
            "--duration",
            "0.08",
            "--rate",
            "10000",
            "-o",
            str(drive_path),
        ]
    )


def _iterate_args(model_path, drive_path, record_path) -> list[str]:
    """The start of an ``hrt iterate`` command line at the 3 m/s target."""
    return [
        "iterate",
        "--model",
        str(model_path),
        "--drive",
        str(drive_path),
        "--record",
        str(record_path),
        "--velocity",
        "3",
    ]


def test_drive_constant_writes_the_calibration_level(tmp_path, model_file, capsys) -> None:
    model, path = model_file
    out = tmp_path / "d0.csv"
    args = ["drive", "constant", "--model", str(path), "--velocity", "3", "--duration", "0.08"]
    assert main([*args, "--rate", "10000", "-o", str(out)]) == 0
    drive = read_drive_csv(out)
    assert drive.n_samples == 800 and drive.time_s[0] == 0.0
    assert drive.sample_rate_Hz == pytest.approx(10_000.0)
    assert np.all(drive.drive_V == float(model.calibration.drive(3.0)))
    assert "wrote" in capsys.readouterr().out
    # Never overwrite without --force.
    assert main([*args, "--rate", "10000", "-o", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main([*args, "--rate", "10000", "-o", str(out), "--force"]) == 0


def test_drive_profile_follows_a_time_varying_target(tmp_path, model_file) -> None:
    model, path = model_file
    profile = tmp_path / "target.csv"
    profile.write_text("time_s,velocity_m_s\n0,0\n0.02,2\n0.05,4\n")
    out = tmp_path / "d0.csv"
    assert (
        main(
            [
                "drive",
                "profile",
                "--model",
                str(path),
                "--profile",
                str(profile),
                "--rate",
                "1000",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    drive = read_drive_csv(out)
    assert drive.n_samples == 51
    expected = model.calibration.drive(np.interp(drive.time_s, [0, 0.02, 0.05], [0, 2, 4]))
    assert np.allclose(drive.drive_V, expected)


def test_drive_beyond_full_scale_is_refused(tmp_path, model_file, capsys) -> None:
    # A table measured beyond full scale: a target inside its range reaches the gate.
    from hrt_gui.model.calibration import CalibrationTable

    model, _ = model_file
    wide = CalibrationTable(np.array([-40.0, 0.0, 40.0]), np.array([-80.0, 0.0, 80.0]))
    path = tmp_path / "wide.json"
    write_model(path, model.with_updates(calibration=wide))
    out = tmp_path / "d0.csv"
    code = main(
        [
            "drive",
            "constant",
            "--model",
            str(path),
            "--velocity",
            "60",
            "--duration",
            "0.005",
            "--rate",
            "1000",
            "-o",
            str(out),
        ]
    )
    assert code == 2 and not out.exists()
    err = capsys.readouterr().err
    assert "exceeds full scale" in err and err.count("\n") == 1


def test_iterate_on_records_from_an_independent_script(tmp_path, model_file, capsys) -> None:
    # The rig of tests/learning/helpers.py is not this project's virtual machine: records at
    # 20 kHz, starting 5 ms before the drive, from another start position; drive at 10 kHz.
    model, path = model_file
    drive_path = tmp_path / "d0.csv"
    assert _constant_drive(path, drive_path) == 0
    capsys.readouterr()
    errors = []
    for k in range(3):
        drive = read_drive_csv(drive_path)
        record = rig_record(drive, model, rate_Hz=20_000.0, start_position_m=-0.2 + 0.01 * k)
        errors.append(e_max(TARGET, record))
        record_path = tmp_path / f"r{k}.csv"
        write_record_csv(record_path, record)
        next_path = tmp_path / f"d{k + 1}.csv"
        code = main(
            [
                *_iterate_args(path, drive_path, record_path),
                "--c1",
                "0.7",
                "-o",
                str(next_path),
                "--json",
                "--history",
                str(tmp_path / "history"),
            ]
        )
        assert code == 0, capsys.readouterr().err
        summary = json.loads(capsys.readouterr().out)
        new = read_drive_csv(next_path)
        assert new.n_samples == drive.n_samples
        assert np.array_equal(new.time_s, drive.time_s)
        outside = ~window_mask(drive.time_s, tuple(summary["window_s"]))
        assert np.array_equal(new.drive_V[outside], drive.drive_V[outside])
        assert summary["safety"] == "safe"
        drive_path = next_path
    errors.append(e_max(TARGET, rig_record(read_drive_csv(drive_path), model, rate_Hz=20_000.0)))
    assert errors[1] < 0.6 * errors[0] and errors[3] < 0.3 * errors[0], errors
    # The history folder chains the iterations: drive k+1's parent is drive k.
    history = IterationHistory(tmp_path / "history")
    assert [e.parent for e in history.entries] == [None, 0, 1, 2]
    assert [e.record_file is not None for e in history.entries] == [True, True, True, False]
    assert history[1].metrics["e_max_m_s"] < history[0].metrics["e_max_m_s"]


def test_iterate_keeps_the_user_limit_inside_the_update(tmp_path, model_file, capsys) -> None:
    model, path = model_file
    drive_path = tmp_path / "d0.csv"
    _constant_drive(path, drive_path)
    record = rig_record(read_drive_csv(drive_path), model)
    write_record_csv(tmp_path / "r0.csv", record)
    capsys.readouterr()
    base = [
        *_iterate_args(path, drive_path, tmp_path / "r0.csv"),
        "--limit",
        "1.6",
    ]
    out = tmp_path / "d1.csv"
    # The unconstrained update peaks at 4.7 V (measured): the limit is a constraint of the
    # update, so the safe drive is written (exit 0) with a warning that says what was limited.
    assert main([*base, "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "limits shaped this update" in err and "clipped to ±1.6 V" in err
    assert np.max(np.abs(read_drive_csv(out).drive_V)) <= 1.6
    assert main([*base, "--clip", "--force", "-o", str(out)]) == 0
    assert np.max(np.abs(read_drive_csv(out).drive_V)) <= 1.6


def test_iterate_says_why_nothing_safe_can_follow_an_unsafe_drive(
    tmp_path, model_file, capsys
) -> None:
    model, path = model_file
    drive_path = tmp_path / "d0.csv"
    _constant_drive(path, drive_path)
    level = float(np.max(np.abs(read_drive_csv(drive_path).drive_V)))
    write_record_csv(tmp_path / "r0.csv", rig_record(read_drive_csv(drive_path), model))
    capsys.readouterr()
    out = tmp_path / "d1.csv"
    args = [*_iterate_args(path, drive_path, tmp_path / "r0.csv"), "--limit", f"{level / 2:g}"]
    # The drive learnt from is over the limit outside the window too, where every next
    # drive must equal it: no safe drive exists, and the message says why (exit 2).
    assert main([*args, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no safe drive can follow" in err and "fails the checks itself" in err
    assert "user limit" in err and not out.exists()


def test_iterate_writes_rpc3_by_extension(tmp_path, model_file, capsys) -> None:
    model, path = model_file
    drive_path = tmp_path / "d0.csv"
    _constant_drive(path, drive_path)
    write_record_csv(tmp_path / "r0.csv", rig_record(read_drive_csv(drive_path), model))
    out = tmp_path / "d1.drv"
    assert main([*_iterate_args(path, drive_path, tmp_path / "r0.csv"), "-o", str(out)]) == 0
    from hrt_gui.io.drives import read_drive

    back = read_drive(out)
    assert back.n_samples == 800
    assert np.max(np.abs(back.drive_V - read_drive_csv(drive_path).drive_V)) > 0.1


def test_iterate_combination_branch_follows_the_iteration_index(
    tmp_path, model_file, capsys
) -> None:
    model, path = model_file
    drive_path = tmp_path / "d0.csv"
    _constant_drive(path, drive_path)
    write_record_csv(tmp_path / "r0.csv", rig_record(read_drive_csv(drive_path), model))
    base = [
        *_iterate_args(path, drive_path, tmp_path / "r0.csv"),
        "--method",
        "nonlinear-then-linear",
        "--json",
    ]
    capsys.readouterr()
    assert main([*base, "-o", str(tmp_path / "a.csv")]) == 0
    assert json.loads(capsys.readouterr().out)["method"] == "nonlinear"
    assert main([*base, "--iteration", "2", "-o", str(tmp_path / "b.csv")]) == 0
    assert json.loads(capsys.readouterr().out)["method"] == "linear"
    assert read_drive_csv(tmp_path / "b.csv").metadata["iteration"] == "3"
