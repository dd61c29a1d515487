"""Iteration panel: warm start for a new specimen from the last converged drive."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtWidgets import QDialog

from hrt_gui.gui.panels import iteration_warm
from hrt_gui.learning.model_based.warm_start import reference_force
from hrt_gui.learning.safety.checks import check_drive, window_mask
from hrt_gui.learning.settings import default_limits

TIMEOUT_MS = 90_000


def _idle(panel):
    return not panel.runner.busy


def _converged(window, qtbot):
    """Initial run, one model-based iteration and its run: the 'converged' drive."""
    panel = window.panels["iteration"]
    window.tabs.setCurrentWidget(panel)
    panel.make_initial_drive()
    for step in (panel.run_on_virtual_machine, panel.fit, panel.run_on_virtual_machine):
        count = len(window.session.iterations)
        step()
        assert panel.runner.busy
        qtbot.waitUntil(lambda: _idle(panel), timeout=TIMEOUT_MS)
        assert len(window.session.iterations) >= count
    runs = window.session.iterations
    assert len(runs) == 2 and runs[-1].record is not None
    return panel, runs[-1]


@pytest.mark.parametrize(("mode", "reference_N"), [("model", 50e3), ("scale", None)])
def test_warm_start_gives_a_checked_drive_changed_inside_the_window_only(
    window, qtbot, mode, reference_N
):
    panel, converged = _converged(window, qtbot)
    expected_N = 60e3
    panel.controller.warm_start(expected_N, mode, reference_force_N=reference_N)
    assert panel.runner.busy  # computed in the worker
    assert panel.state.pending() is None
    qtbot.waitUntil(lambda: panel.state.pending() is not None, timeout=TIMEOUT_MS)
    qtbot.waitUntil(lambda: _idle(panel), timeout=TIMEOUT_MS)
    pending = panel.state.pending()
    assert pending.method == "warm-start" and pending.index == converged.index + 1
    window_s = tuple(pending.settings["window_s"])
    # Independent safety check of the drive against the converged one.
    full_scale = window.session.model.machine.drive_full_scale
    report = check_drive(pending.drive, converged.drive, window_s, default_limits(full_scale))
    assert report.ok, report.summary()
    inside = window_mask(pending.drive.time_s, window_s)
    np.testing.assert_array_equal(pending.drive.drive_V[~inside], converged.drive.drive_V[~inside])
    assert np.max(np.abs(pending.drive.drive_V[inside] - converged.drive.drive_V[inside])) > 1e-3
    # The force ratio is expected / converged: the given force, else the record's peak.
    ratio = pending.settings["warm_start"]["force_ratio"]
    reference = reference_N or reference_force(converged.record)
    assert ratio == pytest.approx(expected_N / reference)
    assert pending.settings["warm_start"]["warm_start_mode"] == mode
    # The safety report is shown, and so is the check before the shot.
    assert "safe" in panel.safety_label.text() and "unsafe" not in panel.safety_label.text()
    assert "kN" in panel.status.text()
    assert panel.plots.check_banner.state in ("ok", "warning")
    assert panel.plots.convergence.trusted_Hz is not None
    assert len(panel.plots.predicted_curve.yData) == len(pending.drive.time_s)
    # The virtual specimen follows the expected force, undoably.
    assert panel.state.values()["breaking_force_N"] == pytest.approx(expected_N)
    window.undo_stack.undo()
    assert panel.state.values()["breaking_force_N"] == pytest.approx(50e3)
    # It is the next drive to run: the virtual machine plays it.
    panel.run_on_virtual_machine()
    qtbot.waitUntil(lambda: _idle(panel), timeout=TIMEOUT_MS)
    assert window.session.iterations[-1].record is not None


def test_warm_start_replaces_a_waiting_drive(window, qtbot):
    panel, _ = _converged(window, qtbot)
    panel.fit()
    qtbot.waitUntil(lambda: _idle(panel), timeout=TIMEOUT_MS)
    waiting = panel.state.pending()
    assert waiting is not None and waiting.method == "model-based"
    panel.controller.warm_start(45e3, "scale", set_virtual_specimen=False)
    qtbot.waitUntil(lambda: _idle(panel), timeout=TIMEOUT_MS)
    runs = window.session.iterations
    assert len(runs) == 3 and runs[-1].method == "warm-start" and runs[-1] is not waiting
    assert panel.state.values()["breaking_force_N"] == pytest.approx(50e3)


def test_warm_start_dialog_asks_for_the_force_in_kN(window, qtbot, monkeypatch):
    panel = window.panels["iteration"]
    panel.make_initial_drive()
    panel.run_on_virtual_machine()
    qtbot.waitUntil(lambda: _idle(panel), timeout=TIMEOUT_MS)
    assert panel.state.latest_measured() is not None
    calls = []
    monkeypatch.setattr(panel.controller, "warm_start", lambda *args: calls.append(args))
    seen = {}

    def accept(dialog):
        seen["suffix"] = dialog.force_spin.suffix()
        seen["tooltip"] = dialog.force_spin.toolTip()
        seen["reference"] = dialog.reference_spin.value()
        dialog.force_spin.setValue(72.5)
        dialog.mode_combo.setCurrentIndex(1)
        return QDialog.DialogCode.Accepted

    monkeypatch.setattr(iteration_warm.WarmStartDialog, "exec", accept)
    panel.warm_start_dialog()
    assert seen["suffix"] == " kN" and "kN" in seen["tooltip"]
    # The converged specimen defaults to the force set for the virtual run (the demo's
    # 50 kN), not the record's peak, which includes the load cell's impact spike.
    assert seen["reference"] == pytest.approx(50.0)
    assert calls == [(72.5e3, "scale", True, 50e3)]


def test_warm_start_without_a_run_explains_itself(window, dialogs):
    panel = window.panels["iteration"]
    panel.warm_start_dialog()
    assert "Nothing to start from" in dialogs.texts()
