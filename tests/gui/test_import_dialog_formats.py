"""The import dialog shows TDMS, RPC III and HDF5 files the way it shows CSV: the record
choice, the channels with their units as the preview's columns, mapping, units, flips and
profiles."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.gui.import_dialog import ImportDialog
from hrt_gui.io.import_options import ProfileStore, read_imported
from hrt_gui.io.project import Project, save_project
from hrt_gui.io.records import read_record
from hrt_gui.io.rpc3 import read_rpc3
from tests.io.test_channel_preview import ORIGINAL, TDMS_CHANNELS, write_tdms


def _headers(dialog: ImportDialog) -> list[str]:
    table = dialog.preview_table
    return [table.horizontalHeaderItem(i).text() for i in range(table.columnCount())]


def test_tdms_group_channels_units_mapping_and_profile(qtbot, tmp_path) -> None:
    path = write_tdms(tmp_path / "messung.tdms")
    store = ProfileStore(tmp_path / "profiles.json")
    dialog = ImportDialog(path, store)
    qtbot.addWidget(dialog)
    assert dialog.choices.kind == "group"
    assert [dialog.source_box.itemText(i) for i in range(2)] == ["Kalibrierung", "Versuch 1"]
    assert not dialog.delimiter.isEnabled()  # no CSV layout in a TDMS file
    assert not dialog.can_import  # the calibration group has no record channels
    dialog.source_box.setCurrentText("Versuch 1")
    headers = _headers(dialog)
    for (name, unit), header in zip(TDMS_CHANNELS, headers, strict=True):
        assert header.startswith(f"{name}\n[{unit}]")
    assert "→ position_m" in headers[1] and "(not imported)" in headers[2]
    dialog.rows["drive_V"].column.setCurrentText("Ventilspannung")
    dialog.rows["force_N"].column.setCurrentText("Kraftmessdose")
    dialog.rows["force_N"].flip.setChecked(True)
    assert dialog.rows["force_N"].unit.text() == "kN" and dialog.can_import
    assert "→ −force_N" in _headers(dialog)[2]
    assert "TDMS file (group 'Versuch 1') at 10000 Hz" in dialog.problem_label.text()
    options = dialog.options()
    assert options.group == "Versuch 1"
    original = read_record(ORIGINAL)
    record = read_imported(path, options)
    np.testing.assert_allclose(record.force_N, -original.force_N, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(record.position_m, original.position_m, rtol=1e-12)
    # Saved as a profile, the next export of the same test stand opens with it chosen.
    dialog.profile_name.setText("Prüfstand LabVIEW")
    dialog.save_profile()
    again = ImportDialog(path, store)
    qtbot.addWidget(again)
    assert again.profile_box.currentText() == "Prüfstand LabVIEW"
    assert again.source_box.currentText() == "Versuch 1" and again.can_import
    assert again.options() == options


def test_rpc3_reference_file_through_the_dialog(qtbot, shared_reference) -> None:
    path = shared_reference / "rpc3" / "test1.rsp"
    dialog = ImportDialog(path, ProfileStore(shared_reference / "absent.json"))
    qtbot.addWidget(dialog)
    assert not dialog.source_box.isVisibleTo(dialog)  # one record per file: no choice
    headers = _headers(dialog)
    assert headers[0].startswith("FDO_54xLoc_sh\n[N]") and "[mm]" in headers[4]
    dialog.rows["force_N"].column.setCurrentText("FDO_54xLoc_sh")
    dialog.rows["position_m"].column.setCurrentText("D_23magLo")
    assert dialog.rows["position_m"].unit.text() == "mm"
    dialog.rows["drive_V"].column.setCurrentText("FFG_78zGlob")
    assert not dialog.can_import  # "N" is no drive unit
    dialog.rows["drive_V"].unit.clear()
    qtbot.keyClicks(dialog.rows["drive_V"].unit, "mV")  # typed: the file's unit overridden
    assert dialog.can_import
    record = read_imported(path, dialog.options())
    channels = read_rpc3(path).channels
    np.testing.assert_allclose(record.position_m, channels[4].values * 1e-3)
    np.testing.assert_allclose(record.drive_V, channels[2].values * 1e-3)
    assert record.sample_rate_Hz == pytest.approx(250.0)  # DELTA_T 0.004 s (README)


def test_hdf5_project_record_choice(qtbot, tmp_path) -> None:
    original = read_record(ORIGINAL)
    shifted = read_record(ORIGINAL)
    shifted.force_N = shifted.force_N * 2.0
    path = tmp_path / "projekt.h5"
    records = {"Kalibrierfahrt": ("calibration", original), "Versuch 2": ("specimen", shifted)}
    save_project(path, Project(records=records))
    dialog = ImportDialog(path, ProfileStore(tmp_path / "profiles.json"))
    qtbot.addWidget(dialog)
    assert dialog.choices.kind == "record" and dialog.can_import
    assert _headers(dialog)[3] == "force_N\n[N]\n→ force_N"
    first_cell = dialog.preview_table.item(1, 3).text()
    dialog.source_box.setCurrentText("Versuch 2")
    assert dialog.preview_table.item(1, 3).text() == f"{2 * float(first_cell):.6g}"
    assert "HDF5 file (record 'Versuch 2')" in dialog.problem_label.text()
    dialog.rows["force_N"].flip.setChecked(True)
    options = dialog.options()
    assert options.record_name == "Versuch 2"
    record = read_imported(path, options)
    np.testing.assert_array_equal(record.force_N, -shifted.force_N)
    np.testing.assert_array_equal(record.drive_V, original.drive_V)
