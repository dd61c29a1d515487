"""The shot log view: runs selected and overlaid, specimen edits undoable, watch folder,
CSV export, File → Export report…, and the session's runs through a project file."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from PySide6.QtWidgets import QFileDialog

from hrt_gui.gui import project_bridge
from hrt_gui.gui.shot_log import COLUMNS
from hrt_gui.io.csv_records import record_to_csv_text
from hrt_gui.io.runs import IterationRun, ShotLog
from hrt_gui.learning.safety.gate import write_checked_drive
from hrt_gui.learning.settings import default_limits
from hrt_gui.machine import procedures
from hrt_gui.machine.virtual_machine import VirtualMachine


@pytest.fixture(scope="module")
def machine_shots():
    """Constant-drive shots of the virtual machine at 2.5 and 5 m/s (drive, record)."""
    vm = VirtualMachine.default()
    shots = []
    for velocity in (2.5, 5.0):
        drive = vm.constant_drive(velocity, procedures.DEFAULT_SPECIMEN_DURATION_S, 10_000.0)
        shots.append((drive, procedures.initial_specimen_test(vm, velocity, 50e3)))
    return shots


def _runs(machine_shots) -> list[IterationRun]:
    (d0, r0), (d1, r1) = machine_shots
    return [
        IterationRun(
            0,
            d0,
            r0,
            method="initial",
            e_max_m_s=0.3,
            e_mean_m_s=0.1,
            shot=ShotLog(specimen_id="A"),
        ),
        IterationRun(
            1,
            d1,
            r1,
            method="linear",
            e_max_m_s=0.2,
            e_mean_m_s=0.1,
            parent=0,
            shot=ShotLog(specimen_id="B"),
        ),
        IterationRun(2, d0, method="nonlinear", parent=1),
    ]


def _load(window, runs) -> None:
    for run in runs:
        window.session.add_iteration(run)


def column(key: str) -> int:
    return next(i for i, (_, field) in enumerate(COLUMNS) if field == key)


def test_history_view_overlays_the_selected_runs(window, machine_shots, tmp_path) -> None:
    runs = _runs(machine_shots)
    _load(window, runs)
    view = window.shot_log
    assert view.table.rowCount() == 3
    assert view.table.item(1, column("specimen_id")).text() == "B"
    view.select_runs([0, 1])
    assert view.selected_runs() == [0, 1]
    assert set(view.drive_curves) == {0, 1} and set(view.velocity_curves) == {0, 1}
    for index in (0, 1):
        x, y = view.drive_curves[index].full_data
        np.testing.assert_array_equal(y, runs[index].drive.drive_V)
        x, y = view.velocity_curves[index].full_data
        np.testing.assert_array_equal(x, runs[index].record.time_s)
    # The two velocities are different curves (2.5 and 5 m/s shots).
    v0 = view.velocity_curves[0].full_data[1]
    v1 = view.velocity_curves[1].full_data[1]
    assert np.nanmax(v1) > np.nanmax(v0) + 1.0
    # A run without its record shows its drive only.
    view.select_runs([2])
    assert set(view.drive_curves) == {2} and not view.velocity_curves
    view.select_runs([0, 1])
    window.shot_log_dock.resize(1200, 420)
    view.grab().save(str(tmp_path / "shot_log.png"))
    assert (tmp_path / "shot_log.png").stat().st_size > 0


def test_specimen_edits_go_through_the_undo_stack(window, machine_shots, dialogs) -> None:
    _load(window, _runs(machine_shots))
    view = window.shot_log
    view.table.item(0, column("material")).setText("DP800")
    view.table.item(0, column("nominal_strength_N")).setText("42.5")
    shot = window.session.iterations[0].shot
    assert (shot.material, shot.nominal_strength_N) == ("DP800", 42_500.0)
    assert window.session.dirty
    window.undo_stack.undo()
    assert window.session.iterations[0].shot.nominal_strength_N is None
    window.undo_stack.undo()
    assert window.session.iterations[0].shot.material == ""
    window.undo_stack.redo()
    assert window.session.iterations[0].shot.material == "DP800"
    # A strength that is not a number: one message, nothing changed, nothing pushed.
    count = window.undo_stack.count()
    view.table.item(0, column("nominal_strength_N")).setText("strong")
    assert window.undo_stack.count() == count
    assert window.session.iterations[0].shot.nominal_strength_N is None
    assert "must be a number of newtons" in dialogs.texts()
    assert view.table.item(0, column("nominal_strength_N")).text() == ""


def test_session_runs_round_trip_through_the_project_file(window, machine_shots, tmp_path):
    runs = _runs(machine_shots)
    runs[1].shot = ShotLog("B", "AA6082", 12e3, "n", "op", "2026-12-17T06:00:00+00:00", "f" * 64)
    _load(window, runs)
    path = project_bridge.save_session(window.session, tmp_path / "p.h5")
    parts = project_bridge.load_project_parts(path)
    back = parts["iterations"]
    assert [r.shot for r in back] == [r.shot for r in runs]
    assert [(r.index, r.method, r.parent) for r in back] == [
        (0, "initial", None),
        (1, "linear", 0),
        (2, "nonlinear", 1),
    ]
    assert back[0].e_max_m_s == 0.3 and math.isnan(back[2].e_max_m_s)


def test_watch_folder_takes_the_controllers_records(window, machine_shots, qtbot, tmp_path):
    (drive, record), (_, other) = machine_shots
    window.session.add_iteration(IterationRun(0, drive, method="initial"))
    window.session.set_setting("target_velocity_m_s", 2.5)
    drive_path = tmp_path / "drive.csv"
    write_checked_drive(drive_path, drive, None, None, default_limits(10.0))
    folder = tmp_path / "export"
    folder.mkdir()
    view = window.shot_log
    view.start_watching(folder, drive_path, interval_s=0.05)
    assert view.timer.isActive() and view.watch_box.isChecked()
    (folder / "shot_1.csv").write_text(record_to_csv_text(record))
    with qtbot.waitSignal(view.taken, timeout=20_000) as blocker:
        pass
    assert blocker.args[0].status == "ok", blocker.args[0].message
    run = window.session.iterations[0]
    assert run.record is not None and run.shot.check["status"] == "ok"
    assert view.table.item(0, len(COLUMNS) - 1).text() == "ok"
    (folder / "shot_2.csv").write_text(record_to_csv_text(other))
    with qtbot.waitSignal(view.taken, timeout=20_000) as blocker:
        pass
    assert blocker.args[0].status == "refused"
    assert [role for _, role, _ in window.session.iter_records()].count("refused") == 1
    view.stop_watching()
    assert not view.timer.isActive() and not view.watch_box.isChecked()


def test_shot_log_csv_from_the_view(window, machine_shots, tmp_path) -> None:
    _load(window, _runs(machine_shots))
    window.shot_log.export_csv(tmp_path / "log.csv")
    with open(tmp_path / "log.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["specimen_id"] for r in rows] == ["A", "B", ""]
    assert [r["method"] for r in rows] == ["initial", "linear", "nonlinear"]


def test_file_export_report_writes_the_shot_log_fields(
    window, machine_shots, tmp_path, monkeypatch
):
    runs = _runs(machine_shots)
    runs[0].shot.operator = "M. Weber"
    _load(window, runs)
    target = tmp_path / "report.html"
    monkeypatch.setattr(
        QFileDialog, "getSaveFileName", staticmethod(lambda *a, **k: (str(target), ""))
    )
    action = next(
        a for a in window.menuBar().actions()[0].menu().actions() if a.text() == "Export &report…"
    )
    action.trigger()
    html = target.read_text(encoding="utf-8")
    assert "M. Weber" in html and '<td class="text">B</td>' in html


def test_with_no_run_selected_the_previews_show_the_newest_recorded_run(
    window, machine_shots
) -> None:
    runs = _runs(machine_shots)
    _load(window, runs)
    view = window.shot_log
    view.select_runs([])
    # Run 2 has no record yet: the newest run with one is run 1 (the 5 m/s shot).
    assert set(view.drive_curves) == {1} and set(view.velocity_curves) == {1}
    np.testing.assert_array_equal(view.drive_curves[1].full_data[1], runs[1].drive.drive_V)
    assert "run 1" in view.preview_note.text() and "select" in view.preview_note.text()
    view.select_runs([0])
    assert set(view.velocity_curves) == {0} and view.preview_note.text() == ""
