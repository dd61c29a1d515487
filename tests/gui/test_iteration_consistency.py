"""Iteration panel: a record that was not made with its drive turns the banner red and
blocks learning and export until another run is learnt from.

The mismatched record is a run of the 2.5 m/s initial drive on the virtual machine,
imported for the 5 m/s initial drive (the panel's default target); the difference the
banner reports is the gap between the two levels of the model's calibration table.
"""

from __future__ import annotations

from hrt_gui.gui import backend
from hrt_gui.gui.panels.iteration_consistency import PAIR_STYLES
from hrt_gui.io.csv_records import read_drive_csv, write_record_csv

TIMEOUT_MS = 90_000


def _record_of_another_test(panel, tmp_path):
    """A 2.5 m/s test on the virtual machine, saved as a file to import."""
    v = panel.state.values()
    drive = backend.initial_drive(panel.session.model, 2.5, v["duration_s"], v["rate_Hz"])
    record, _ = backend.run_virtual_test(drive, float(v["breaking_force_N"]))
    path = tmp_path / "R_2.5m_s.csv"
    write_record_csv(path, record)
    return path


def test_a_record_of_another_test_blocks_learning_and_export(window, qtbot, dialogs, tmp_path):
    panel = window.panels["iteration"]
    window.tabs.setCurrentWidget(panel)
    assert panel.state.values()["target_velocity_m_s"] == 5.0
    panel.make_initial_drive()
    banner = panel.pair_banner
    assert banner.state == "empty" and banner.isHidden()  # nothing measured yet

    path = _record_of_another_test(panel, tmp_path)
    panel.import_record(path)
    assert banner.state == "refused" and not banner.isHidden()
    assert PAIR_STYLES["refused"][0] in banner.styleSheet()  # the red background
    text = banner.text_label.text()
    assert f"record {path} was not made with drive 0" in text
    # The channel differs by the gap between the calibration table's two levels.
    calibration = window.session.model.calibration
    gap = float(calibration.drive(5.0) - calibration.drive(2.5))
    assert f"drive channel differs by {gap:.3g} V" in text
    assert not panel.buttons.export_button.isEnabled()

    # Export is refused with the reason; no file appears.
    out = tmp_path / "d0.csv"
    assert panel.export(out) is None and not out.exists()
    assert any(title == "Drive not exported" and str(path) in text for _k, title, text in dialogs)
    # So is learning from the pair: nothing goes to the worker, no drive is added.
    runs = len(window.session.iterations)
    panel.fit()
    assert not panel.runner.busy and len(window.session.iterations) == runs
    assert any(title == "Next drive not computed" for _k, title, _t in dialogs)
    panel.controller.warm_start(70e3)
    assert not panel.runner.busy and len(window.session.iterations) == runs

    # Resolved by a new history whose drive is run on the machine: green light again.
    panel.make_initial_drive()
    assert banner.state == "empty" and banner.isHidden()
    panel.run_on_virtual_machine()
    qtbot.waitUntil(lambda: window.session.iterations[0].record is not None, timeout=TIMEOUT_MS)
    qtbot.waitUntil(lambda: not panel.runner.busy, timeout=TIMEOUT_MS)
    assert banner.state == "ok" and banner.isHidden()
    assert panel.controller.pair.max_difference_V <= panel.controller.pair.tolerance_V
    assert panel.buttons.export_button.isEnabled()
    assert panel.export(out) is not None
    assert read_drive_csv(out).n_samples == window.session.iterations[0].drive.n_samples
