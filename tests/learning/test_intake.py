"""Shot intake: records the virtual machine drops into a watched folder reach the shot log.

The "controller" is the virtual machine writing CSV records into the folder (first a
partial file, then the complete one) between the watcher's polls, in this one process.
The mismatched record is the 5 m/s test offered for the 2.5 m/s drive (their constant
levels differ by the calibration table's 1.3 V, as in tests/learning/test_drive_record_check).
"""

from __future__ import annotations

import math

import pytest

from hrt_gui.errors import InputError
from hrt_gui.io.csv_records import record_to_csv_text
from hrt_gui.io.project import Project, load_project, save_project
from hrt_gui.io.runs import IterationRun
from hrt_gui.learning.intake import ShotIntake
from hrt_gui.learning.safety.gate import write_checked_drive
from hrt_gui.learning.settings import default_limits
from hrt_gui.machine import procedures
from hrt_gui.machine.virtual_machine import VirtualMachine


@pytest.fixture(scope="module")
def shots():
    vm = VirtualMachine.default()
    drive = vm.constant_drive(2.5, procedures.DEFAULT_SPECIMEN_DURATION_S, 10_000.0)
    good = procedures.initial_specimen_test(vm, 2.5, 50e3)
    other = procedures.initial_specimen_test(vm, 5.0, 50e3)
    return drive, good, other


def _setup(tmp_path, drive):
    project_path = tmp_path / "p.h5"
    save_project(
        project_path,
        Project(
            iterations=[IterationRun(0, drive, method="initial")],
            settings={
                "target_velocity_m_s": 2.5,
                "shot_defaults": {"operator": "A. Operator", "material": "AA6082"},
            },
        ),
    )
    drive_path = tmp_path / "drive_000.csv"
    write_checked_drive(drive_path, drive, None, None, default_limits(10.0))
    folder = tmp_path / "export"
    folder.mkdir()
    return project_path, drive_path, folder


def test_records_dropped_by_the_controller_reach_the_shot_log(tmp_path, shots) -> None:
    drive, good, other = shots
    project_path, drive_path, folder = _setup(tmp_path, drive)
    intake = ShotIntake(project_path, folder, drive_path)
    assert intake.poll() == []  # an empty folder
    text = record_to_csv_text(good)
    # The controller writes the record in two steps; half a file is never taken.
    (folder / "shot_1.csv").write_text(text[: len(text) // 2])
    assert intake.poll() == []
    (folder / "shot_1.csv").write_text(text)
    results = []
    for _ in range(4):
        results += intake.poll()
    assert [(r.path.name, r.status, r.run_index) for r in results] == [("shot_1.csv", "ok", 0)]
    run = load_project(project_path).iterations[0]
    assert run.record is not None and run.record.n_samples == good.n_samples
    assert run.shot.check["status"] == "ok"
    assert run.shot.record_source.endswith("shot_1.csv") and run.shot.date_utc
    assert (run.shot.operator, run.shot.material) == ("A. Operator", "AA6082")
    assert run.shot.model_sha256 == "none"  # the project has no model
    assert math.isfinite(run.e_max_m_s) and math.isfinite(run.e_max_to_fracture_m_s)
    assert math.isfinite(run.e_mean_to_fracture_m_s)
    assert str(drive_path) in run.exports

    # The next file is the 5 m/s test: refused, kept aside, the run's record unchanged.
    (folder / "shot_2.csv").write_text(record_to_csv_text(other))
    results = []
    for _ in range(4):
        results += intake.poll()
    assert [(r.status, r.run_index) for r in results] == [("refused", None)]
    project = load_project(project_path)
    assert len(project.iterations) == 1
    assert project.iterations[0].shot.record_source.endswith("shot_1.csv")
    assert [role for role, _ in project.records.values()] == ["refused"]


def test_a_record_for_an_exported_drive_without_a_waiting_run_appends_one(tmp_path, shots) -> None:
    drive, good, _ = shots
    project_path, drive_path, folder = _setup(tmp_path, drive)
    save_project(project_path, Project(settings={"target_velocity_m_s": 2.5}))
    (folder / "shot.csv").write_text(record_to_csv_text(good))
    result = ShotIntake(project_path, folder, drive_path).take(folder / "shot.csv")
    assert (result.status, result.run_index) == ("ok", 0)
    [run] = load_project(project_path).iterations
    assert run.method == "external" and run.record is not None


def test_unreadable_record_is_reported_not_raised(tmp_path, shots) -> None:
    project_path, drive_path, folder = _setup(tmp_path, shots[0])
    (folder / "bad.csv").write_text("time_s,force_N\n0,nan-ish\n")
    result = ShotIntake(project_path, folder, drive_path).take(folder / "bad.csv")
    assert result.status == "error" and "bad.csv" in result.message
    assert load_project(project_path).iterations[0].record is None


def test_missing_project_is_named(tmp_path) -> None:
    with pytest.raises(InputError, match="project file does not exist"):
        ShotIntake(tmp_path / "none.h5", tmp_path)


def test_cli_watch_once_and_shot_log_export(tmp_path, shots, capsys) -> None:
    from hrt_gui.cli import main

    drive, good, other = shots
    project_path, drive_path, folder = _setup(tmp_path, drive)
    (folder / "a_shot.csv").write_text(record_to_csv_text(good))
    argv = ["watch", str(folder), "--project", str(project_path), "--drive", str(drive_path)]
    assert main([*argv, "--once"]) == 0
    assert "a_shot.csv: ok -> run 0" in capsys.readouterr().out
    assert main(["shot-log", str(project_path), "-o", str(tmp_path / "log.csv")]) == 0
    lines = (tmp_path / "log.csv").read_text().splitlines()
    assert len(lines) == 2 and "AA6082" in lines[1] and ",ok," in lines[1]
    # A refused record makes --once exit 1; a missing folder is a usage error (2).
    (folder / "b_shot.csv").write_text(record_to_csv_text(other))
    assert main([*argv, "--once"]) == 1
    out = capsys.readouterr().out
    assert "b_shot.csv: refused" in out and "a_shot.csv: known -> run 0" in out
    assert len(load_project(project_path).iterations) == 1  # a_shot.csv not taken twice
    assert main(["watch", str(tmp_path / "nowhere"), "--project", str(project_path)]) == 2
    assert "watch folder does not exist" in capsys.readouterr().err


def test_records_are_read_with_the_projects_import_profile(tmp_path, shots) -> None:
    """A German controller export (tests/io/german_export.py) read by the project's profile."""
    from hrt_gui.io.csv_import import CsvImportOptions
    from hrt_gui.io.import_options import ImportOptions, ImportProfile
    from tests.io.german_export import HEADER, write_german_export

    drive, good, _ = shots
    project_path, drive_path, folder = _setup(tmp_path, drive)
    options = ImportOptions(
        CsvImportOptions(
            delimiter="semicolon",
            decimal=",",
            skip_rows=2,
            encoding="latin-1",
            columns={"force_N": "Kraft", "time_s": 0},
            units={"Weg [mm]": "mm"},
            flip=("force_N",),
        )
    )
    project = load_project(project_path)
    profile = ImportProfile("HRT", options, tuple(HEADER.split(";")))
    project.settings["import_profiles"] = {"HRT": profile.to_dict()}
    save_project(project_path, project)
    export = write_german_export(folder / "Versuch_1.csv", good)
    result = ShotIntake(project_path, folder, drive_path).take(export)
    assert result.status in ("ok", "warning"), result.message
    run = load_project(project_path).iterations[0]
    # Force back in SI with the tension-positive sign: the flip and kN scaling applied.
    assert run.record.force_N.max() == pytest.approx(good.force_N.max(), rel=1e-6)
    assert math.isfinite(run.e_max_m_s)
    # Without the profile the same file cannot be read.
    bare = tmp_path / "bare"
    bare.mkdir()
    project = load_project(project_path)
    project.settings.pop("import_profiles")
    save_project(project_path, project)
    other = write_german_export(bare / "Versuch_2.csv", good)
    bare_result = ShotIntake(project_path, bare, drive_path).take(other)
    # Auto-detection reads UTF-8: the latin-1 banner is reported, nothing is attached.
    assert bare_result.status == "error" and "encoding" in bare_result.message
    assert load_project(project_path).iterations[0].record.n_samples == run.record.n_samples
