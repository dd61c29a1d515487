"""Panel 6: initial drive, a run on the virtual machine, the next drive, export."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.io.csv_records import read_drive_csv
from hrt_gui.learning.model_based.agreement import ForecastOutcome, penalty_scale
from hrt_gui.signals.metrics import velocity_errors

TIMEOUT_MS = 90_000


def test_iteration_loop_shows_errors_prediction_and_exports(window, qtbot, tmp_path, dialogs):
    panel = window.panels["iteration"]
    window.tabs.setCurrentWidget(panel)
    panel.make_initial_drive()
    assert len(window.session.iterations) == 1 and panel.state.pending() is not None
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.run_on_virtual_machine()
    run0 = window.session.iterations[0]
    assert run0.record is not None and run0.settings["slack_m"] > 0
    target = panel.state.values()["target_velocity_m_s"]
    from hrt_gui.gui.backend import measured_velocity

    # eq. 35 recomputed independently of the panel's bookkeeping
    metrics = velocity_errors(
        run0.record.time_s, measured_velocity(run0.record), target, run0.record.force_N
    )
    assert run0.e_max_m_s == pytest.approx(metrics.e_max_m_s)
    assert panel.table.item(0, 2).text() == f"{metrics.e_max_m_s:.3f}"
    # The e_max up to the fracture, recomputed the same way, in the last column.
    loading = velocity_errors(
        run0.record.time_s,
        measured_velocity(run0.record),
        target,
        run0.record.force_N,
        until_fracture=True,
    )
    assert loading.e_max_m_s <= metrics.e_max_m_s
    assert panel.table.item(0, 7).text() == f"{loading.e_max_m_s:.3f}"
    assert panel.plots.window_region.isVisible()
    t0, t1 = panel.plots.window_region.getRegion()
    assert t0 == pytest.approx(metrics.window_start_s - 0.010)
    assert t1 == pytest.approx(metrics.window_end_s + 0.005)

    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS) as blocker:
        panel.fit()
    result = blocker.args[0]
    pending = panel.state.pending()
    assert pending is not None and pending.index == 1
    px, py = panel.plots.predicted_curve.xData, panel.plots.predicted_curve.yData
    assert len(px) == len(pending.drive.time_s) and np.all(np.isfinite(py))
    assert "safe" in panel.safety_label.text() or "unsafe" not in panel.safety_label.text()
    # The default (model-based) update shows the model's check before the shot: the
    # convergence band and the forecast of the next run.
    assert result.method == "model-based"
    assert "check before the shot" in panel.safety_label.text()
    assert "forecast next run" in panel.safety_label.text()
    # Outside the profiling window the new drive equals the old one.
    outside = (pending.drive.time_s < result.window[0]) | (pending.drive.time_s > result.window[1])
    np.testing.assert_array_equal(pending.drive.drive_V[outside], run0.drive.drive_V[outside])

    path = tmp_path / "drive_1.csv"
    out = panel.export(path)
    assert out is not None and path.exists()
    np.testing.assert_allclose(read_drive_csv(path).drive_V, pending.drive.drive_V)
    assert any("safety check" in text for _k, _t, text in dialogs)

    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.run_on_virtual_machine()
    run1 = window.session.iterations[1]
    assert np.isfinite(run1.e_max_m_s)
    assert panel.table.rowCount() == 2
    ex, ey = panel.plots.e_max_curve.xData, panel.plots.e_max_curve.yData
    np.testing.assert_array_equal(ex, [0, 1])
    # The headline curve is over the test (hit to break); eq. 35 as written beside it.
    np.testing.assert_allclose(ey, [run0.e_max_to_fracture_m_s, run1.e_max_to_fracture_m_s])
    eq35 = panel.plots.e_max_eq35_curve.yData
    np.testing.assert_allclose(eq35, [run0.e_max_m_s, run1.e_max_m_s])
    assert panel.table.item(1, 2).text() == f"{run1.e_max_to_fracture_m_s:.3f}"
    assert panel.table.item(1, 7).text() == f"{run1.e_max_m_s:.3f}"
    # The update's forecast of the test beside what the shot measured.
    forecast = run1.settings["forecast_e_max_test_m_s"]
    assert panel.table.item(1, panel.table.FORECAST_COLUMN).text() == f"{forecast:.3f}"
    assert np.isfinite(run1.e_mean_to_fracture_m_s)


def test_dragging_the_profiling_window_changes_the_settings(window, qtbot):
    panel = window.panels["iteration"]
    window.tabs.setCurrentWidget(panel)
    panel.make_initial_drive()
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.run_on_virtual_machine()
    t0, t1 = panel.plots.window_region.getRegion()
    panel.plots.window_region.setRegion((t0 - 0.005, t1))
    assert panel.state.values()["window_before_s"] == pytest.approx(0.015)
    assert panel.settings_box.spins["window_before_s"].value() == pytest.approx(15.0)
    window.undo_stack.undo()
    assert panel.state.values()["window_before_s"] == pytest.approx(0.010)
    # Drawing (Shift + drag) goes through the same path.
    panel.controller.set_window(t0 - 0.002, t1 + 0.003)
    assert panel.state.values()["window_after_s"] == pytest.approx(0.008)


def test_running_without_a_drive_explains_itself(window, dialogs):
    panel = window.panels["iteration"]
    panel.run_on_virtual_machine()
    assert dialogs and "Nothing to run" in dialogs.texts()


def test_a_new_history_needs_confirmation(window, dialogs):
    panel = window.panels["iteration"]
    panel.make_initial_drive()
    from PySide6.QtWidgets import QMessageBox

    dialogs.answer = QMessageBox.StandardButton.No
    panel.make_initial_drive()
    assert any(kind == "question" for kind, _t, _x in dialogs)
    assert len(window.session.iterations) == 1


def _two_shots(window, qtbot):
    """The iteration panel after the initial run and one model-based shot."""
    panel = window.panels["iteration"]
    window.tabs.setCurrentWidget(panel)
    panel.make_initial_drive()
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.run_on_virtual_machine()
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.fit()
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.run_on_virtual_machine()
    return panel, *window.session.iterations


def test_next_drive_learns_from_the_best_run_so_far(window, qtbot, tmp_path, dialogs):
    panel, run0, run1 = _two_shots(window, qtbot)
    assert panel.state.values()["learn_from"] == "latest"
    # A shot that came out worse than the first (as a scattered specimen can): the
    # panel's bookkeeping of run 1 says so.
    run1.e_max_to_fracture_m_s = 2.0 * run0.e_max_to_fracture_m_s
    assert panel.state.base_run() is run1  # the default: the latest run, as in the paper

    panel.settings_box.base_combo.setCurrentText("best")
    assert panel.state.values()["learn_from"] == "best" and panel.state.base_run() is run0
    window.undo_stack.undo()
    assert (
        panel.state.values()["learn_from"] == "latest"
        and panel.settings_box.base_combo.currentText() == "latest"
    )
    window.undo_stack.redo()
    assert (
        panel.state.values()["learn_from"] == "best"
        and panel.settings_box.base_combo.currentText() == "best"
    )

    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS) as blocker:
        panel.fit()
    result, pending = blocker.args[0], panel.state.pending()
    assert pending is not None and pending.index == 2 and pending.settings["learned_from"] == 0
    assert "learnt from run 0" in panel.status.text()
    # The new drive is run 0's drive changed inside the window, not run 1's.
    outside = (pending.drive.time_s < result.window[0]) | (pending.drive.time_s > result.window[1])
    np.testing.assert_array_equal(pending.drive.drive_V[outside], run0.drive.drive_V[outside])
    # Learning again from run 0 with the same model gives run 1's drive again (the
    # replay documented in hrt_gui.learning.base_run), unless run 1's shot moved λ_Q: the
    # ratio test of its forecast against its shot (learning.model_based.agreement).
    outcome = ForecastOutcome(
        run0.e_max_to_fracture_m_s,
        run1.settings["forecast_e_max_test_m_s"],
        run1.e_max_to_fracture_m_s,
    )
    assert pending.settings["q_penalty_scale"] == penalty_scale([outcome])
    assert run1.settings["q_penalty_scale"] == 1.0
    if pending.settings["q_penalty_scale"] == 1.0:
        np.testing.assert_array_equal(pending.drive.drive_V, run1.drive.drive_V)
        assert "λ_Q" not in panel.status.text()
    else:
        assert not np.array_equal(pending.drive.drive_V, run1.drive.drive_V)
        # The status line says why the update differs.
        assert f"λ_Q × {pending.settings['q_penalty_scale']:g}" in panel.status.text()
    # Export checks it against the drive it was learnt from.
    assert panel.export(tmp_path / "drive_2.csv") is not None


def test_a_shot_the_linear_plant_foresaw_better_fixes_the_forecast_plant(
    window, qtbot, monkeypatch
):
    """The panel asks plant_choice about the run it learns from (with that run's parent
    and forecast), forecasts with the plant it answers, and keeps it for the series."""
    from hrt_gui.learning.model_based import plant_choice

    panel, run0, run1 = _two_shots(window, qtbot)
    asked = []

    def linear_foresaw_better(model, parent_drive, parent_record, drive, record, forecast, *rest):
        asked.append((parent_record, record, forecast))
        return "linear", None

    monkeypatch.setattr(plant_choice, "plant_after_shot", linear_foresaw_better)
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS) as blocker:
        panel.fit()
    assert asked == [(run0.record, run1.record, run1.settings["forecast_e_max_test_m_s"])]
    assert blocker.args[0].details["forecast_plant"] == "linear"
    assert blocker.args[0].details["plant"] == "linear"
    assert panel.state.pending().settings["forecast_plant"] == "linear"
    assert "forecast with the linear plant" in panel.status.text()
    # The series keeps it: the next update does not ask again.
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.run_on_virtual_machine()
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS) as blocker:
        panel.fit()
    assert len(asked) == 1 and blocker.args[0].details["forecast_plant"] == "linear"


def test_a_shot_keeps_how_its_update_foresaw_its_change_and_the_next_update_reads_it(window, qtbot):
    """Reference: change_agreement of the run's parent record, its record and the forecast
    it was computed with (model_based/change_agreement.py), recomputed here."""
    from hrt_gui.io.runs import CHANGE_RESIDUAL_SETTING
    from hrt_gui.learning.model_based.agreement import SCALE_LIMIT
    from hrt_gui.learning.model_based.change_agreement import (
        change_agreement,
        change_penalty_factor,
    )

    panel, run0, run1 = _two_shots(window, qtbot)
    expected = change_agreement(
        run0.record, run1.record, run1.drive.time_s, run1.forecast_velocity_m_s
    )
    # The update's own forecast: what the panel showed before the shot.
    np.testing.assert_array_equal(run1.forecast_velocity_m_s, run1.predicted_velocity_m_s)
    assert np.isfinite(expected.relative_residual)  # 5 m/s / 50 kN: a test of ~5 ms
    assert run1.settings[CHANGE_RESIDUAL_SETTING] == pytest.approx(expected.relative_residual)
    assert CHANGE_RESIDUAL_SETTING not in run0.settings  # the initial run had no forecast
    # As a project file would hold it after a shot whose change was foreseen worse than none.
    run1.settings[CHANGE_RESIDUAL_SETTING] = 2.0
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.fit()
    outcome = ForecastOutcome(
        run0.e_max_to_fracture_m_s,
        run1.settings["forecast_e_max_test_m_s"],
        run1.e_max_to_fracture_m_s,
    )
    factor = change_penalty_factor(2.0)
    assert factor == 4.0
    assert panel.state.pending().settings["q_penalty_scale"] == pytest.approx(
        min(penalty_scale([outcome]) * factor, SCALE_LIMIT)
    )
    assert "run 1's change foreseen worse than none × 4" in panel.status.text()


def test_a_model_edit_redoes_the_prediction_shown_not_the_forecast_rated(window, qtbot):
    """After a model edit the overlay shows the edited model's prediction; the shot's
    change is still rated against the forecast the update made (change_agreement.py)."""
    from hrt_gui.io.runs import CHANGE_RESIDUAL_SETTING
    from hrt_gui.learning.model_based.change_agreement import change_agreement

    panel, _, run1 = _two_shots(window, qtbot)
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.fit()
    pending = panel.state.pending()
    forecast = np.array(pending.forecast_velocity_m_s)
    # An edited model: the prediction is redone with a slower valve.
    window.session.model = window.session.model.with_updates(
        omega1=0.7 * window.session.model.omega1
    )
    assert panel.controller.refresh_prediction()
    assert not np.array_equal(pending.predicted_velocity_m_s, forecast)
    np.testing.assert_array_equal(pending.forecast_velocity_m_s, forecast)
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.run_on_virtual_machine()
    expected = change_agreement(run1.record, pending.record, pending.drive.time_s, forecast)
    if np.isfinite(expected.relative_residual):
        assert pending.settings[CHANGE_RESIDUAL_SETTING] == pytest.approx(
            expected.relative_residual
        )
    else:
        assert CHANGE_RESIDUAL_SETTING not in pending.settings
