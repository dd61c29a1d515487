"""``hrt simulate``: records written, bad input gives one line and exit 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.io.csv_records import drive_to_csv_text, read_record_csv
from hrt_gui.record import DriveSignal


def test_specimen_initial_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rec.csv"
    code = main(
        ["simulate", "specimen", "--velocity", "2.5", "--breaking-force", "50e3", "-o", str(out)]
    )
    assert code == 0
    record = read_record_csv(out)
    assert record.sample_rate_Hz == pytest.approx(10_000)
    assert record.time_s[-1] == pytest.approx(0.075)
    assert record.velocity_m_s is None
    assert np.ptp(record.drive_V) == 0  # constant initial drive
    assert record.force_N.max() == pytest.approx(50e3, rel=0.1)
    assert "wrote" in capsys.readouterr().out


def test_specimen_with_drive_and_parameters(tmp_path: Path) -> None:
    drive_path = tmp_path / "drive.csv"
    drive_path.write_text(drive_to_csv_text(DriveSignal.uniform(np.full(701, 1.4), 10_000.0)))
    out = tmp_path / "rec.csv"
    args = ["simulate", "specimen", "--velocity", "2.5", "--breaking-force", "30e3"]
    args += ["--drive", str(drive_path), "--specimen-param", "elongation_at_break_m=0.006"]
    args += ["--specimen-type", "rate-sensitive", "--seed", "3", "-o", str(out)]
    assert main(args) == 0
    record = read_record_csv(out)
    np.testing.assert_allclose(record.drive_V, 1.4)
    assert "rate-sensitive" in record.metadata["specimen"]
    assert "6 mm" in record.metadata["specimen"]


def test_specimen_takes_the_duration_the_drive_was_written_with(tmp_path: Path) -> None:
    """``hrt drive constant --duration 0.09`` writes 900 samples (0 to 0.0899 s); the same
    ``--duration`` names that drive when it is played."""
    drive_path = tmp_path / "drive.csv"
    drive_path.write_text(drive_to_csv_text(DriveSignal.uniform(np.full(900, 1.0), 10_000.0)))
    args = ["simulate", "specimen", "--velocity", "2.5", "--breaking-force", "50e3"]
    out = tmp_path / "r.csv"
    assert main([*args, "--drive", str(drive_path), "--duration", "0.09", "-o", str(out)]) == 0
    assert out.exists()


@pytest.mark.parametrize(
    ("drive_values", "rate", "extra", "message"),
    [
        (np.full(701, 1.0), 5_000.0, ["--rate", "10000"], "sampled at 5000 Hz"),
        (np.full(701, 1.0), 10_000.0, ["--duration", "0.05"], "lasts 0.07 s"),
        (np.full(701, 11.0), 10_000.0, [], "beyond the full scale"),
        (np.full(701, 1.0), 10_000.0, ["--specimen-param", "bogus=1"], "bogus"),
        (np.full(701, 1.0), 10_000.0, ["--specimen-param", "stiffness_N_m=abc"], "not a number"),
    ],
)
def test_specimen_bad_input_exits_2(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    drive_values: np.ndarray,
    rate: float,
    extra: list[str],
    message: str,
) -> None:
    drive_path = tmp_path / "drive.csv"
    drive_path.write_text(drive_to_csv_text(DriveSignal.uniform(drive_values, rate)))
    args = ["simulate", "specimen", "--velocity", "2.5", "--breaking-force", "50e3"]
    code = main([*args, "--drive", str(drive_path), *extra, "-o", str(tmp_path / "r.csv")])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err
    assert err.count("\n") == 1
    assert not (tmp_path / "r.csv").exists()


def test_nan_in_drive_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    drive_path = tmp_path / "drive.csv"
    lines = ["time_s,drive_V"] + [f"{i / 1e4:.4f},{'nan' if i == 5 else 1.0}" for i in range(50)]
    drive_path.write_text("\n".join(lines) + "\n")
    args = ["simulate", "specimen", "--velocity", "2.5", "--breaking-force", "50e3"]
    code = main([*args, "--drive", str(drive_path), "-o", str(tmp_path / "r.csv")])
    assert code == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_procedures_write_directories(tmp_path: Path) -> None:
    assert main(["simulate", "calibration", "--drives", "1,-1", "-o", str(tmp_path / "cal")]) == 0
    files = sorted((tmp_path / "cal").glob("*.csv"))
    assert [f.name for f in files] == ["calibration_00_+1.000V.csv", "calibration_01_-1.000V.csv"]
    assert main(["simulate", "shut-valve", "-o", str(tmp_path / "shut.csv")]) == 0
    assert "shut_time_s" in read_record_csv(tmp_path / "shut.csv").metadata
    assert main(["simulate", "square-wave", "--velocities", "2", "-o", str(tmp_path / "sq")]) == 0
    assert len(list((tmp_path / "sq").glob("*.csv"))) == 1


def test_calibration_drive_beyond_full_scale_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["simulate", "calibration", "--drives", "12", "-o", str(tmp_path / "c")]) == 2
    assert "--drives" in capsys.readouterr().err


def test_unknown_machine_file_key_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    machine = tmp_path / "m.toml"
    machine.write_text('name = "x"\n[valve]\nKv = 1.0\nwhatever = 2\n')
    code = main(
        ["simulate", "shut-valve", "--machine", str(machine), "-o", str(tmp_path / "s.csv")]
    )
    assert code == 2
    assert "whatever" in capsys.readouterr().err
