"""The record import dialog: a German export in, a profile saved, the next file in one step."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrt_gui.gui.import_dialog import AUTO_PROFILE, ImportDialog
from hrt_gui.io.import_options import ProfileStore, user_profile_path
from hrt_gui.io.records import read_record
from tests.conftest import REPO_ROOT
from tests.io.german_export import EXPORT_RATE_HZ, HEADER, write_german_export

SAMPLES = REPO_ROOT / "sample_data" / "table1"


@pytest.fixture
def exports(tmp_path):
    """Two exports of the same controller (two different sample runs), and the originals."""
    originals = [
        read_record(SAMPLES / "initial_2.5m_s_50kN.csv"),
        read_record(SAMPLES / "initial_2.5m_s_100kN.csv"),
    ]
    paths = [
        write_german_export(tmp_path / f"versuch_{i}.csv", r, run=i)
        for i, r in enumerate(originals, 1)
    ]
    return paths, originals


def _check_imported(record, original) -> None:
    """SI units, the sign flipped back, 50 kHz; equal to the original where it was sampled."""
    assert record.sample_rate_Hz == pytest.approx(EXPORT_RATE_HZ, rel=1e-9)
    # Every 5th sample of the 50 kHz export is one of the 10 kHz original's (9 digits kept).
    np.testing.assert_allclose(record.time_s[::5], original.time_s, atol=1e-9)
    np.testing.assert_allclose(record.position_m[::5], original.position_m, rtol=1e-8)
    np.testing.assert_allclose(record.force_N[::5], original.force_N, rtol=1e-8, atol=1e-6)
    np.testing.assert_allclose(record.drive_V[::5], original.drive_V, rtol=1e-8)


def test_dialog_detects_and_the_user_corrects(exports, qtbot):
    paths, originals = exports
    dialog = ImportDialog(paths[0])
    qtbot.addWidget(dialog)
    # Latin-1 text: the UTF-8 default cannot read it, and the dialog says what to change.
    assert not dialog.can_import
    assert "encoding" in dialog.problem_label.text()
    dialog.encoding.setCurrentText("latin-1")
    assert not dialog.can_import  # the banner is read as the names row
    dialog.skip_rows.setValue(2)
    assert dialog.can_import
    assert ";".join(dialog.table.names) == HEADER
    assert dialog.table.decimal == "," and dialog.table.units == ["ms", "mm", "kN", "V"]
    assert dialog.rows["position_m"].column.currentText() == "Weg [mm]"
    assert dialog.rows["force_N"].unit.text() == "kN"
    # A wrong unit is refused before importing; the corrected one imports.
    dialog.rows["force_N"].unit.setText("mm")
    dialog.rows["force_N"].unit.textEdited.emit("mm")
    assert not dialog.can_import and "force_N needs N" in dialog.problem_label.text()
    dialog.rows["force_N"].unit.setText("kN")
    dialog.rows["force_N"].unit.textEdited.emit("kN")
    assert dialog.can_import
    dialog.rows["force_N"].flip.setChecked(True)
    header = dialog.preview_table.horizontalHeaderItem(2).text()
    assert header == "Kraft [kN]\n→ −force_N"  # the column, its channel, the flip
    from hrt_gui.io.import_options import read_imported

    _check_imported(read_imported(paths[0], dialog.options()), originals[0])


def test_profile_saved_then_second_file_in_one_step(exports, qtbot, window, monkeypatch, tmp_path):
    paths, originals = exports
    seen: list[ImportDialog] = []

    def first_exec(dialog):
        # What the user does by hand for the first file of a new controller.
        seen.append(dialog)
        assert dialog.profile_box.currentText() == AUTO_PROFILE
        dialog.encoding.setCurrentText("latin-1")
        dialog.skip_rows.setValue(2)
        dialog.rows["force_N"].flip.setChecked(True)
        dialog.profile_name.setText("Prüfstand HRT-100")
        assert dialog.save_profile() is not None
        dialog.grab().save(str(tmp_path / "import_dialog.png"))
        return ImportDialog.DialogCode.Accepted

    monkeypatch.setattr(ImportDialog, "exec", first_exec)
    with qtbot.waitSignal(window.record_imported, timeout=60_000) as signal:
        window.open_path(paths[0])
    _check_imported(window.session.records[signal.args[0]][1], originals[0])
    assert (tmp_path / "import_dialog.png").stat().st_size > 10_000  # a rendered dialog
    stored = json.loads(user_profile_path().read_text(encoding="utf-8"))
    options = stored["profiles"]["Prüfstand HRT-100"]["options"]
    assert options["encoding"] == "latin-1" and options["flip"] == ["force_N"]

    def one_click(dialog):
        # The second file: its profile is already chosen; the user only presses Import.
        seen.append(dialog)
        assert dialog.profile_box.currentText() == "Prüfstand HRT-100"
        assert dialog.can_import
        return ImportDialog.DialogCode.Accepted

    monkeypatch.setattr(ImportDialog, "exec", one_click)
    with qtbot.waitSignal(window.record_imported, timeout=60_000) as signal:
        window.open_path(paths[1])
    assert len(seen) == 2
    _check_imported(window.session.records[signal.args[0]][1], originals[1])


def test_project_profiles_and_project_csv_without_dialog(exports, qtbot, window, monkeypatch):
    paths, _ = exports
    dialog = ImportDialog(paths[0], ProfileStore())
    qtbot.addWidget(dialog)
    dialog.encoding.setCurrentText("latin-1")
    dialog.skip_rows.setValue(2)
    dialog.profile_name.setText("im Projekt")
    dialog.in_project.setChecked(True)
    dialog.save_profile()
    assert "im Projekt" in dialog.store.project_settings()

    def fail(_dialog):
        raise AssertionError("the project's own CSV form needs no dialog")

    monkeypatch.setattr(ImportDialog, "exec", fail)
    with qtbot.waitSignal(window.record_imported, timeout=60_000):
        window.open_path(SAMPLES / "initial_2.5m_s_50kN.csv")


def test_project_profile_is_saved_with_the_project(exports, qtbot, window, monkeypatch, tmp_path):
    from hrt_gui.io.project import load_project

    paths, _ = exports

    def save_in_project(dialog):
        dialog.encoding.setCurrentText("latin-1")
        dialog.skip_rows.setValue(2)
        dialog.profile_name.setText("Projektprofil")
        dialog.in_project.setChecked(True)
        dialog.save_profile()
        return ImportDialog.DialogCode.Accepted

    monkeypatch.setattr(ImportDialog, "exec", save_in_project)
    with qtbot.waitSignal(window.record_imported, timeout=60_000):
        window.open_path(paths[0])
    assert window.projects.save_to(tmp_path / "p.h5")
    stored = load_project(tmp_path / "p.h5").settings["import_profiles"]
    assert (
        ProfileStore(tmp_path / "none.json", stored).get("Projektprofil").options.csv.skip_rows == 2
    )


def test_rpc3_channels_are_mapped_in_the_dialog(qtbot, tmp_path):
    from hrt_gui.io.atomic import atomic_write_bytes
    from hrt_gui.io.import_options import needs_import_choices, read_imported
    from hrt_gui.io.rpc3 import build_header, rpc3_bytes

    original = read_record(SAMPLES / "initial_2.5m_s_50kN.csv")
    # A controller's descriptors: force and stroke are recognised, "CH3" is not.
    columns = [original.force_N * 1e-3, original.position_m * 1e3, original.drive_V]
    header = build_header(
        3,
        original.dt_s,
        data_type="FLOATING_POINT",
        descriptors=["Kraft", "Weg", "CH3"],
        units=["kN", "mm", "V"],
        scales=[1.0, 1.0, 1.0],
    )
    path = tmp_path / "test1.rsp"
    atomic_write_bytes(path, rpc3_bytes(header, columns))
    assert needs_import_choices(path)
    dialog = ImportDialog(path)
    qtbot.addWidget(dialog)
    assert not dialog.can_import and "drive_V" in dialog.problem_label.text()
    assert not dialog.delimiter.isEnabled()  # no CSV layout to choose
    dialog.rows["drive_V"].column.setCurrentText("CH3")
    assert dialog.can_import
    record = read_imported(path, dialog.options())
    np.testing.assert_allclose(record.force_N, original.force_N, rtol=1e-6, atol=1e-3)
    np.testing.assert_allclose(record.drive_V, original.drive_V, rtol=1e-6)
    assert record.sample_rate_Hz == pytest.approx(original.sample_rate_Hz)
