"""The ``hrt`` command under hostile input: one line on stderr, never a traceback.

Each test reproduces one way a command used to fail (silent overwrite, traceback,
unbounded time or memory) and checks that it is now refused with one line naming what is
wrong, exit status 2 for bad input and 1 for an environment failure.
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.io.csv_records import drive_to_csv_text, write_record_csv
from hrt_gui.io.model_file import write_model
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.record import Record
from tests.learning.helpers import make_model, rig_record


def run(argv: list[str], capsys) -> tuple[int, str]:
    """Exit status and stderr of ``hrt argv`` (argparse errors exit through SystemExit)."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


def assert_one_line(err: str, *fragments: str) -> None:
    assert "Traceback" not in err, err
    assert err.count("\n") == 1, err
    for fragment in fragments:
        assert fragment in err, err


@pytest.fixture
def model_path(tmp_path) -> Path:
    path = tmp_path / "model.json"
    write_model(path, make_model(c1=0.7))
    return path


@pytest.fixture
def files(tmp_path, model_path) -> dict[str, Path]:
    """A valid model, drive, record and target profile (no simulation involved)."""
    model = make_model(c1=0.7)
    drive = constant_drive(model, 3.0, 0.08, 10_000.0)
    record = rig_record(drive, model, rate_Hz=20_000.0)
    paths = {
        "model": model_path,
        "drive": tmp_path / "d0.csv",
        "record": tmp_path / "r0.csv",
        "profile": tmp_path / "profile.csv",
    }
    paths["drive"].write_text(drive_to_csv_text(drive), encoding="utf-8")
    write_record_csv(paths["record"], record)
    paths["profile"].write_text("time_s,velocity_m_s\n0,3\n0.05,3\n")
    return paths


def _model_text(**changes: object) -> str:
    data = json.loads(
        (Path(__file__).parents[2] / "hrt_gui" / "data" / "demo_model.json").read_text()
    )
    data.update(changes)
    return json.dumps(data)


# --- finding 10: writers replace existing files only with --force --------------------


def test_simulate_refuses_to_replace_an_existing_record(tmp_path, capsys) -> None:
    existing = tmp_path / "R0.csv"
    existing.write_text("keep me\n")
    argv = ["simulate", "specimen", "--velocity", "5", "--breaking-force", "5e4"]
    code, err = run([*argv, "-o", str(existing)], capsys)
    assert code == 2
    assert_one_line(err, "R0.csv", "--force")
    assert existing.read_text() == "keep me\n"
    code, err = run(["simulate", "shut-valve", "-o", str(existing), "--force"], capsys)
    assert code == 0, err
    assert existing.read_text().startswith("# machine: ")


@pytest.mark.parametrize("procedure", ["calibration", "square-wave", "sample-data"])
def test_simulate_refuses_a_non_empty_output_folder(tmp_path, capsys, procedure) -> None:
    folder = tmp_path / "out"
    folder.mkdir()
    (folder / "old.csv").write_text("keep me\n")
    code, err = run(["simulate", procedure, "-o", str(folder)], capsys)
    assert code == 2
    assert_one_line(err, "not empty", "--force")
    assert sorted(p.name for p in folder.iterdir()) == ["old.csv"]


def test_every_writer_refuses_an_existing_output(tmp_path, files, capsys) -> None:
    existing = tmp_path / "out.csv"
    existing.write_text("keep me\n")
    model, drive, record = str(files["model"]), str(files["drive"]), str(files["record"])
    lines = [
        f"drive constant --model {model} --velocity 3 --duration 0.05 --rate 1e4",
        f"drive profile --model {model} --profile {files['profile']} --rate 1e4",
        f"iterate --model {model} --drive {drive} --record {record} --velocity 3 --c1 0.7",
        f"warm-start --model {model} --drive {drive} --record {record} --velocity 3"
        " --breaking-force 5e4",
        f"convert {record}",
        "simulate shut-valve",
    ]
    commands = [line.split() for line in lines]
    for argv in commands:
        code, err = run([*argv, "-o", str(existing)], capsys)
        assert code == 2, (argv, err)
        assert_one_line(err, "out.csv", "--force")
        assert existing.read_text() == "keep me\n"
    identify = ["identify", "--calibration", record, "--shut-valve", record]
    code, err = run([*identify, "--square-wave", record, "-o", str(existing)], capsys)
    assert code == 2
    assert_one_line(err, "--force")


def test_bench_plot_folder_must_be_empty_without_force(tmp_path, capsys) -> None:
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "old.png").write_bytes(b"x")
    code, err = run(["bench", "table1", "--plot", str(tmp_path / "figures")], capsys)
    assert code == 2
    assert_one_line(err, "not empty")


# --- finding 11: one-line errors instead of tracebacks ------------------------------


def test_output_that_is_a_folder(tmp_path, files, capsys) -> None:
    folder = tmp_path / "a_folder"
    folder.mkdir()
    argv = ["drive", "constant", "--model", str(files["model"]), "--velocity", "3"]
    code, err = run([*argv, "--duration", "0.05", "--rate", "1e4", "-o", str(folder)], capsys)
    assert code == 2
    assert_one_line(err, "a_folder", "is a folder")
    code, err = run(["simulate", "shut-valve", "-o", str(folder), "--force"], capsys)
    assert code == 2
    assert_one_line(err, "is a folder")


def test_read_only_folder_is_refused_before_any_work(tmp_path, files, capsys, monkeypatch):
    # Tests may run as root, for whom chmod does not make a folder read-only: what
    # os.access reports is what check_output goes by.
    import hrt_gui.cli.common as common

    folder = tmp_path / "locked"
    folder.mkdir()
    monkeypatch.setattr(common.os, "access", lambda path, mode: Path(path) != folder)
    argv = ["drive", "constant", "--model", str(files["model"]), "--velocity", "3"]
    code, err = run(
        [*argv, "--duration", "0.05", "--rate", "1e4", "-o", str(folder / "d.csv")], capsys
    )
    assert code == 2
    assert_one_line(err, "locked", "not writable")
    assert list(folder.iterdir()) == []


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root ignores modes")
def test_read_only_folder_for_real(tmp_path, files, capsys) -> None:
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        argv = ["simulate", "shut-valve", "-o", str(folder / "r.csv")]
        code, err = run(argv, capsys)
    finally:
        folder.chmod(0o755)
    assert code == 2
    assert_one_line(err, "not writable")


def test_failing_write_is_one_line_naming_the_target(tmp_path, files, capsys, monkeypatch):
    import hrt_gui.io.atomic as atomic

    def full_disk(fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(atomic.os, "fsync", full_disk)
    out = tmp_path / "out" / "d1.csv"
    out.parent.mkdir()
    argv = ["drive", "constant", "--model", str(files["model"]), "--velocity", "3"]
    code, err = run([*argv, "--duration", "0.05", "--rate", "1e4", "-o", str(out)], capsys)
    assert code == 1  # the arguments were fine; the disk was not
    assert_one_line(err, f"hrt: error: {out}: cannot write file (no space left on the device)")
    assert list(out.parent.iterdir()) == []  # no partial file, no temp file


def test_unexpected_exception_is_logged_not_shown(tmp_path, files, capsys, monkeypatch):
    import hrt_gui.signals.filters as filters  # metrics_cmd.run imports it when it runs

    def broken(*args, **kwargs):
        raise RuntimeError("broken\nin two lines")

    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    monkeypatch.setattr(filters, "record_velocity", broken)
    code, err = run(["metrics", "--record", str(files["record"]), "--velocity", "3"], capsys)
    assert code == 1
    assert_one_line(err, "hrt: internal error: RuntimeError: broken in two lines (details in ")
    logs = list((tmp_path / "state" / "hrt_gui").glob("internal-error-*.log"))
    assert len(logs) == 1
    text = logs[0].read_text()
    assert "Traceback" in text and "RuntimeError: broken" in text
    assert str(logs[0]) in err


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ("[" * 100_000 + "]" * 100_000, "nested deeper than"),
        ('{"a": ' * 40 + "1" + "}" * 40, "nested deeper than"),
        (_model_text().replace('"omega1": 778.4789945518697', '"omega1": ' + "7" * 400), "400"),
        (_model_text().replace('"omega1": 778.4789945518697', '"omega1": ' + "7" * 5000), "5000"),
        (
            _model_text().replace('"omega1": 778.4789945518697', '"omega1": 1' + "0" * 400 + ".0"),
            "",
        ),
        (_model_text(omega2=1e-300), "omega2"),
        (_model_text(zeta1=-1.0), "zeta1"),
        (_model_text(delay=5.0), "delay"),
        ('{"schema_version": 1, "omega1": NaN}', "NaN"),
        ("[1, 2, 3]", "JSON object"),
    ],
)
def test_bad_model_files(tmp_path, capsys, content, fragment) -> None:
    path = tmp_path / "model.json"
    path.write_text(content)
    argv = ["drive", "constant", "--model", str(path), "--velocity", "3", "--duration", "0.05"]
    code, err = run([*argv, "--rate", "1e4", "-o", str(tmp_path / "d.csv")], capsys)
    assert code == 2
    assert_one_line(err, "model.json", fragment)
    assert not (tmp_path / "d.csv").exists()


def test_omega2_tiny_is_refused_by_name(tmp_path, capsys) -> None:
    path = tmp_path / "model.json"
    path.write_text(_model_text(omega2=1e-300))
    argv = ["drive", "constant", "--model", str(path), "--velocity", "3", "--duration", "0.05"]
    code, err = run([*argv, "--rate", "1e4", "-o", str(tmp_path / "d.csv")], capsys)
    assert code == 2
    assert_one_line(err, "key 'omega2'", "outside the plausible range [1, 1e+06] rad/s")


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ("A1 = " + "9" * 400, "400 digits"),
        ("A1 = " + "9" * 5000, "malformed TOML"),
        ("x = " + "[" * 5000 + "]" * 5000, ""),
        ("A1 = 1e-300", "key 'A1'"),
        ("A1 = inf", "key 'A1'"),
        ("A1 = 'text'", "key 'A1'"),
    ],
)
def test_bad_machine_description_for_identify(tmp_path, files, capsys, content, fragment):
    path = tmp_path / "machine.toml"
    path.write_text(content + "\n")
    record = str(files["record"])
    argv = ["identify", "--machine", str(path), "--calibration", record, "--shut-valve", record]
    code, err = run([*argv, "--square-wave", record, "-o", str(tmp_path / "m.json")], capsys)
    assert code == 2
    assert_one_line(err, "machine.toml", fragment)


@pytest.mark.parametrize(
    ("section", "line", "fragment"),
    [
        ("actuator", "B = 1e-300", "key 'B'"),
        ("test", "internal_step = 1e-12", "key 'internal_step'"),
        ("actuator", "M = " + "9" * 400, "400 digits"),
        ("valve", "omega1 = " + "9" * 5000, "malformed TOML"),
    ],
)
def test_bad_truth_files_for_simulate(tmp_path, capsys, section, line, fragment) -> None:
    shipped = Path(__file__).parents[2] / "hrt_gui" / "machine" / "data" / "virtual_machine.toml"
    lines = shipped.read_text().splitlines()
    key = line.split("=")[0].strip()
    lines = [ln for ln in lines if not ln.startswith(f"{key} ")]
    at = lines.index(f"[{section}]") + 1
    lines.insert(at, line)
    path = tmp_path / "truth.toml"
    path.write_text("\n".join(lines) + "\n")
    argv = ["simulate", "shut-valve", "--machine", str(path), "-o", str(tmp_path / "r.csv")]
    code, err = run(argv, capsys)
    assert code == 2
    assert_one_line(err, "truth.toml", fragment)
    assert not (tmp_path / "r.csv").exists()


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ("[]", "must hold a JSON object, not a list"),
        ('{"entries": {}}', "key 'entries'"),
        ('{"entries": [' + "[" * 50 + "]" * 50 + "]}", "nested deeper"),
        ('{"schema_version": ' + "1" * 400 + ', "entries": []}', "400 digits"),
        ('{"entries": [{"index": 0, "parent": null, "drive_file": "../x.csv"}]}', "drive_file"),
        ('{"entries": [{"index": 0, "parent": 3, "drive_file": "d.csv"}]}', "parent"),
        ('{"entries": [{"index": 5, "parent": null, "drive_file": "d.csv"}]}', "index"),
        (
            '{"entries": [{"index": 0, "parent": null, "drive_file": "d.csv",'
            ' "metrics": {"e_max_m_s": 1e999}}]}',
            "metrics.e_max_m_s",
        ),
        (
            '{"entries": [{"index": 0, "parent": null, "drive_file": "d.csv",'
            ' "window": [0.05, 0.01]}]}',
            "window",
        ),
    ],
)
def test_bad_history_index_through_iterate(tmp_path, files, capsys, content, fragment):
    history = tmp_path / "history"
    history.mkdir()
    (history / "history.json").write_text(content)
    model, drive, record = str(files["model"]), str(files["drive"]), str(files["record"])
    argv = ["iterate", "--model", model, "--drive", drive, "--record", record, "--velocity", "3"]
    argv += ["--c1", "0.7", "--history", str(history), "-o", str(tmp_path / "d1.csv")]
    code, err = run(argv, capsys)
    assert code == 2
    assert_one_line(err, "history.json", fragment)


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--duration", "1e6", "--rate", "1e4"], "argument --duration"),
        (["--duration", "0.05", "--rate", "1e9"], "argument --rate"),
        (["--duration", "0.05", "--rate", "1e12"], "argument --rate"),
        (["--duration", "0.05", "--rate", "1e300"], "argument --rate"),
        (["--duration", "0.05", "--rate", "nan"], "argument --rate"),
        (["--duration", "0.05", "--rate", "1" * 5000], "argument --rate"),
    ],
)
def test_drive_constant_argument_ranges(tmp_path, files, capsys, argv, fragment) -> None:
    base = ["drive", "constant", "--model", str(files["model"]), "--velocity", "3"]
    code, err = run([*base, *argv, "-o", str(tmp_path / "d.csv")], capsys)
    assert code == 2
    assert_one_line(err, fragment)


def test_simulate_duration_and_rate_ranges(tmp_path, capsys) -> None:
    base = ["simulate", "specimen", "--velocity", "5", "--breaking-force", "5e4"]
    for extra, fragment in (
        (["--duration", "1e6"], "argument --duration"),
        (["--rate", "1e12"], "argument --rate"),
        (["--velocity", "1e300"], "argument --velocity"),
        (["--breaking-force", "-1"], "argument --breaking-force"),
    ):
        code, err = run([*base, *extra, "-o", str(tmp_path / "r.csv")], capsys)
        assert code == 2, extra
        assert_one_line(err, fragment)


def test_metrics_cutoff_range(files, capsys) -> None:
    base = ["metrics", "--record", str(files["record"]), "--velocity", "3"]
    code, err = run([*base, "--cutoff", "1e-9"], capsys)
    assert code == 2
    assert_one_line(err, "argument --cutoff", "outside the allowed range")


# --- finding 12: sizes checked before allocating or reading ------------------------


def test_generated_drive_sample_count_is_checked_before_allocating(tmp_path, files, capsys):
    # 10 s at 10 MHz: both within their own ranges, together 1e8 samples (at 0.01 m/s,
    # so that the 0.1 m travelled stays within the stroke check).
    base = ["drive", "constant", "--model", str(files["model"]), "--velocity", "0.01"]
    code, err = run(
        [*base, "--duration", "10", "--rate", "1e7", "-o", str(tmp_path / "d.csv")], capsys
    )
    assert code == 2
    assert_one_line(err, "1e+08 samples", "50,000,000")


def test_constant_drive_api_refuses_before_allocating() -> None:
    # Allocating 1e15 float64 samples would fail with MemoryError, not InputError.
    from hrt_gui.errors import InputError
    from hrt_gui.learning.paper.initial import constant_drive
    from hrt_gui.machine import VirtualMachine

    with pytest.raises(InputError, match="samples"):
        constant_drive(make_model(), 3.0, 1e6, 1e9)
    with pytest.raises(InputError, match="samples"):
        VirtualMachine.default().constant_drive(3.0, 1e6, 1e9)


def test_sparse_csv_is_refused_without_reading_it(tmp_path, capsys) -> None:
    # A 1.9 GB sparse file takes no disk space; reading it whole took 4.3 GB of memory.
    sparse = tmp_path / "sparse.csv"
    with open(sparse, "wb") as handle:
        handle.write(b"time_s,drive_V,position_m,force_N\n0,0,0,0\n")
        handle.truncate(1_900_000_000)
    code, err = run(["metrics", "--record", str(sparse), "--velocity", "3"], capsys)
    assert code == 2
    assert_one_line(err, "sparse.csv", "NUL bytes")
    from hrt_gui.errors import InputError
    from hrt_gui.io.csv_import import import_csv

    with pytest.raises(InputError, match="NUL bytes"):
        import_csv(sparse)


def test_csv_larger_than_the_cap_is_refused_by_its_size(tmp_path, capsys) -> None:
    from hrt_gui.io.csv_records import MAX_CSV_BYTES

    huge = tmp_path / "huge.csv"
    with open(huge, "wb") as handle:
        handle.truncate(MAX_CSV_BYTES + 1)
    code, err = run(["metrics", "--record", str(huge), "--velocity", "3"], capsys)
    assert code == 2
    assert_one_line(err, "huge.csv", "larger than the")


def test_rows_are_counted_as_read(tmp_path, monkeypatch) -> None:
    import hrt_gui.io.csv_records as csv_records
    from hrt_gui.errors import InputError

    monkeypatch.setattr(csv_records, "MAX_SAMPLES", 1000)
    monkeypatch.setattr(csv_records, "CHUNK_CHARS", 4096)
    path = tmp_path / "long.csv"
    t = np.arange(5000) / 1e4
    write_record_csv(path, Record(t, np.zeros_like(t), t, np.zeros_like(t)))
    with pytest.raises(InputError, match="more than 1,000 data rows") as info:
        csv_records.read_record_csv(path)
    # Refused at the chunk that crossed the limit, not after reading all 5000 rows.
    assert info.value.location is not None
    assert int(info.value.location.removeprefix("before line ")) < 2000


# --- every command, a selection of bad inputs: exit 2, one line, no traceback -------


def _bad_inputs(tmp: Path, files: dict[str, Path]) -> list[list[str]]:
    model, drive, record = str(files["model"]), str(files["drive"]), str(files["record"])
    garbage = tmp / "garbage.csv"
    garbage.write_bytes(b"\xff\xfe\x00binary")
    bad_json = tmp / "bad.json"
    bad_json.write_text('{"schema_version": 1, "omega1": ' + "9" * 5000 + "}")
    folder = tmp / "folder"
    folder.mkdir(exist_ok=True)
    out = str(tmp / "out.csv")
    iterate = f"iterate --model {model} --drive {drive} --record {record} --velocity 3"
    warm = f"warm-start --model {model} --drive {drive} --record {record} --velocity 3"
    identify = f"identify --shut-valve {record} --square-wave {record} -o {tmp}/m.json"
    lines = [
        f"metrics --record {garbage} --velocity 3",
        f"metrics --record {record} --velocity inf",
        f"metrics --record {record} --velocity 3 --threshold -1",
        f"{identify} --calibration {garbage}",
        f"{identify} --calibration {record} --specimen-velocity 1e400",
        f"convert {garbage} -o {out}",
        f"convert {record} -o {folder} --force",
        f"convert {record} -o {tmp}/x.h5 --sample-rate 0",
        f"drive constant --model {bad_json} --velocity 3 --duration 0.05 --rate 1e4 -o {out}",
        f"drive constant --model {model} --velocity 3 --duration -1 --rate 1e4 -o {out}",
        f"drive profile --model {model} --profile {garbage} --rate 1e4 -o {out}",
        f"drive profile --model {model} --profile {record} --rate 1e300 -o {out}",
        f"{iterate} --cutoff 1e-9 -o {out}",
        f"{iterate} --p 1.5 -o {out}",
        f"{iterate} --max-slew 0 -o {out}",
        f"iterate --model {bad_json} --drive {drive} --record {record} --velocity 3 -o {out}",
        f"iterate --model {model} --drive {garbage} --record {record} --velocity 3 -o {out}",
        f"{warm} --breaking-force 1e300 -o {out}",
        f"{warm} --breaking-force 5e4 -o {folder}",
        "bench table1 --iterations 0",
        "bench table1 --iterations " + "1" * 5000,
        f"bench table1 --plot {garbage}",
        f"simulate specimen --velocity 0 --breaking-force 5e4 -o {out}",
        f"simulate specimen --velocity 5 --breaking-force 5e4 --drive {garbage} -o {tmp}/n.csv",
        f"simulate calibration --drives 1,1e300 -o {tmp}/cal",
        f"simulate specimen --velocity 5 --breaking-force 5e4 --specimen-param slack_m=1e300"
        f" -o {tmp}/n.csv",
        f"simulate calibration --rate 1e12 -o {tmp}/cal",
        f"simulate shut-valve --machine {garbage} -o {tmp}/sv.csv",
        f"simulate square-wave --frequency -3 -o {tmp}/sq",
        f"simulate sample-data -o {garbage}",
    ]
    return [line.split() for line in lines]


def test_every_command_answers_bad_input_with_one_line(tmp_path, files, capsys) -> None:
    commands = _bad_inputs(tmp_path, files)
    assert {argv[0] for argv in commands} == {
        "metrics",
        "identify",
        "convert",
        "drive",
        "iterate",
        "warm-start",
        "bench",
        "simulate",
    }
    for argv in commands:
        code, err = run(argv, capsys)
        assert code == 2, (argv[:3], err)
        assert "Traceback" not in err, (argv[:3], err)
        assert err.count("\n") == 1 and "error" in err, (argv[:3], err)
    assert not (tmp_path / "out.csv").exists()
