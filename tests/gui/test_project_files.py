"""Project files, recent files, autosave/recovery, drag-and-drop, crash hook, plot export."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from PySide6.QtCore import QMimeData, QPointF, QSettings, Qt, QUrl
from PySide6.QtGui import QDropEvent

from hrt_gui.gui.main_window import MainWindow
from hrt_gui.io.csv_records import write_record_csv

TIMEOUT_MS = 60_000


def new_window(qtbot):
    win = MainWindow()
    win.ask_before_close = False
    qtbot.addWidget(win)
    win.show()
    return win


def test_save_and_load_round_trip(window, qtbot, tmp_path):
    cal = window.panels["calibration"]
    window.tabs.setCurrentWidget(cal)
    with qtbot.waitSignal(cal.fit_finished, timeout=TIMEOUT_MS):
        cal.fit()
    shut = window.panels["shut-valve"]
    window.tabs.setCurrentWidget(shut)
    with qtbot.waitSignal(shut.fit_finished, timeout=TIMEOUT_MS) as blocker:
        shut.fit()
    shut_fit = blocker.args[0]
    it = window.panels["iteration"]
    window.tabs.setCurrentWidget(it)
    it.make_initial_drive()
    with qtbot.waitSignal(it.fit_finished, timeout=TIMEOUT_MS):
        it.run_on_virtual_machine()
    path = tmp_path / "project.h5"
    assert window.projects.save_to(path)
    assert not window.session.dirty and str(path) in window.recent_files()

    other = new_window(qtbot)
    with qtbot.waitSignal(other.project_loaded, timeout=TIMEOUT_MS):
        other.open_project(path)
    a, b = window.session, other.session
    assert list(b.records) == list(a.records)
    for name in a.records:
        assert b.records[name][0] == a.records[name][0]
        np.testing.assert_array_equal(b.records[name][1].position_m, a.records[name][1].position_m)
    assert b.model.parameters() == pytest.approx(a.model.parameters())
    np.testing.assert_allclose(b.model.calibration.velocity_m_s, a.model.calibration.velocity_m_s)
    assert b.setting("calibration_windows") == a.setting("calibration_windows")
    assert len(b.iterations) == 1
    assert b.iterations[0].e_max_m_s == pytest.approx(a.iterations[0].e_max_m_s)
    assert np.isfinite(a.iterations[0].e_max_to_fracture_m_s)
    assert b.iterations[0].e_max_to_fracture_m_s == a.iterations[0].e_max_to_fracture_m_s
    np.testing.assert_array_equal(b.iterations[0].drive.drive_V, a.iterations[0].drive.drive_V)
    # The loaded project draws: its calibration panel shows the saved table.
    other.tabs.setCurrentWidget(other.panels["calibration"])
    np.testing.assert_allclose(
        other.panels["calibration"].table_curve.yData, a.model.calibration.velocity_m_s
    )
    assert other.windowTitle().startswith("hrt-gui — project.h5")
    # The fit summaries travel in the model file and are shown again after loading.
    assert b.model.fits["shut_valve"]["parameters"]["omega2"] == pytest.approx(shut_fit.omega2)
    label = other.panels["shut-valve"].result_box.labels["omega2"].text()
    # Shown as f = ω₂ / 2π in Hz to 3 decimals (gui.units).
    assert label.startswith(f"{shut_fit.omega2 / (2 * np.pi):.3f} Hz")
    other.close()


def test_corrupt_project_gives_a_dialog_not_a_crash(window, qtbot, tmp_path, dialogs):
    bad = tmp_path / "broken.h5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n this is not really HDF5" * 10)
    before = list(window.session.records)
    with qtbot.waitSignal(window.project_failed, timeout=TIMEOUT_MS):
        window.open_project(bad, confirm=False)
    assert len(dialogs) == 1 and "broken.h5" in dialogs.texts()
    assert list(window.session.records) == before  # the open project is untouched
    window.new_project()  # and the window still works
    assert window.session.records == {}


def test_autosave_and_recovery_after_the_owner_died(window, qtbot, tmp_path):
    window.session.set_setting("note", "unsaved work")
    window.projects.autosave()
    autosave = window.projects.store.path
    # The autosave of a test lives in the test's own folder (no other run can remove it).
    assert autosave.exists() and autosave.is_relative_to(tmp_path)
    other = new_window(qtbot)
    assert not other.offer_recovery()  # the owner runs: its work is not offered
    window.projects.store.abandon()  # as a crash would: the lock goes, the file stays
    assert other.offer_recovery()
    assert other.session.setting("note") == "unsaved work"
    assert list(other.session.records) == list(window.session.records)
    assert other.session.dirty and other.session.path is None
    adopted = other.projects.store.path
    assert adopted.exists() and not autosave.exists()  # the recovered work is other's now
    other.close()
    assert not adopted.exists()  # a clean exit leaves nothing to recover


def test_window_state_in_qsettings(window):
    window.tabs.setCurrentIndex(2)
    window.close()
    settings = QSettings()
    assert settings.value("window/geometry") is not None
    assert settings.value("window/tab", type=int) == 2


def test_dropping_a_record_adds_it_to_the_current_step(window, qtbot, tmp_path):
    record = window.session.records_by_role("calibration")[0][1]
    path = tmp_path / "dropped_run.csv"
    write_record_csv(path, record)
    window.tabs.setCurrentWidget(window.panels["square-wave"])
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(path))])
    event = QDropEvent(
        QPointF(10, 10),
        Qt.DropAction.CopyAction,
        mime,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
    )
    with qtbot.waitSignal(window.record_imported, timeout=TIMEOUT_MS):
        window.dropEvent(event)
    assert window.session.records["dropped_run"][0] == "square_wave"
    assert "dropped_run" in window.panels["square-wave"].record_list.all_names()


def test_crash_hook_logs_and_shows_a_dialog(window, monkeypatch, dialogs):
    from hrt_gui.gui import crash

    monkeypatch.setattr(sys, "excepthook", sys.excepthook)
    crash.install_crash_hook()
    try:
        raise RuntimeError("boom")
    except RuntimeError as exc:
        sys.excepthook(type(exc), exc, exc.__traceback__)
    assert any(kind == "exec" and "boom" in text for kind, _t, text in dialogs)
    assert window.isVisible()


@pytest.mark.parametrize("suffix", [".png", ".svg", ".csv"])
def test_plot_export(window, tmp_path, suffix):
    panel = window.panels["square-wave"]
    window.tabs.setCurrentWidget(panel)
    path = panel.overlay.export(tmp_path / f"plot{suffix}")
    assert path.exists() and path.stat().st_size > 100
    if suffix == ".csv":
        lines = path.read_text().splitlines()
        header = lines[0].split(",")
        overlay = panel.overlay.overlays[0]
        assert header[0] == f"{overlay.name} time_s" and len(header) % 2 == 0
        # full data, not the on-screen reduction: one row per sample
        assert len(lines) - 1 == max(o.time_s.size for o in panel.overlay.overlays)
        first = lines[1].split(",")
        assert float(first[1]) == pytest.approx(overlay.measured[0], rel=1e-8, abs=1e-12)


def test_long_curves_get_an_envelope_and_full_detail_when_zoomed(qtbot):
    from hrt_gui.gui.backend import make_overlay
    from hrt_gui.gui.plots import LOD_SAMPLES, OverlayPlot

    plot = OverlayPlot()
    qtbot.addWidget(plot)
    plot.resize(800, 500)
    plot.show()
    n = 4 * LOD_SAMPLES
    t = np.arange(n) * 1e-5
    y = np.sin(2 * np.pi * 3.0 * t)
    y[n // 3] = 5.0  # a single-sample spike must survive the reduction
    plot.set_overlay(make_overlay("long", t, y, 0.5 * y))
    curve = plot.measured_curves[0]
    assert curve.full_data[0].size == n
    assert curve.yData.size <= LOD_SAMPLES + 2
    assert curve.yData.max() == 5.0 and curve.yData.min() == pytest.approx(y.min())
    # Zoom to a range with few samples: the view gets them at full resolution.
    plot.signal_plot.setXRange(t[1000], t[3000], padding=0)
    qtbot.waitUntil(lambda: curve.yData.size < LOD_SAMPLES, timeout=5000)
    shown_t = curve.xData
    assert np.all(np.diff(shown_t) == pytest.approx(1e-5))
    np.testing.assert_array_equal(curve.yData, y[np.searchsorted(t, shown_t[0]) :][: shown_t.size])
