"""Iteration panel: the check before the shot (convergence plot, forecast, warning).

Reference values are recomputed in the test with the core functions of
:mod:`hrt_gui.learning.model_based.forecast` called directly on the panel's inputs, not read back
from the panel's own bookkeeping.
"""

from __future__ import annotations

import html
import math

import numpy as np
import pytest

from hrt_gui.gui.commands import set_model_parameter
from hrt_gui.gui.panels.iteration_check import BANNER_STYLES
from hrt_gui.gui.state import IterationRun
from hrt_gui.learning.model_based.forecast import check_before_shot, convergence_curves
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.record import DriveSignal

TIMEOUT_MS = 90_000


def _idle(panel):
    return not panel.runner.busy


def _first_run(window, qtbot):
    """Initial drive and its run on the virtual machine, through the panel's worker."""
    panel = window.panels["iteration"]
    window.tabs.setCurrentWidget(panel)
    panel.make_initial_drive()
    panel.run_on_virtual_machine()
    assert panel.runner.busy  # the run is in the worker, not on the GUI thread
    qtbot.waitUntil(lambda: window.session.iterations[0].record is not None, timeout=TIMEOUT_MS)
    qtbot.waitUntil(lambda: _idle(panel), timeout=TIMEOUT_MS)
    return panel


def _compute_next(panel, qtbot):
    before = len(panel.session.iterations)
    panel.fit()
    assert panel.runner.busy
    # Nothing of the check is drawn before the worker's result arrives.
    assert panel.plots.convergence.trusted_Hz is None
    qtbot.waitUntil(lambda: len(panel.session.iterations) == before + 1, timeout=TIMEOUT_MS)
    qtbot.waitUntil(lambda: _idle(panel), timeout=TIMEOUT_MS)
    return panel.state.pending()


def _settings(panel):
    return panel.controller.learning_settings()


def test_convergence_plot_shows_the_models_curves_and_the_forecast(window, qtbot):
    panel = _first_run(window, qtbot)
    pending = _compute_next(panel, qtbot)
    assert pending is not None and pending.method == "model-based"
    model = window.session.model
    run0 = window.session.iterations[0]
    target = panel.state.values()["target_velocity_m_s"]
    rate = panel.state.values()["rate_Hz"]

    # Independent: the convergence curves straight from the core for the demo model. The
    # drive is learnt from the constant initial drive at light load: its step is
    # lengthened by the first-step gain, and so is the update's L.
    f, nominal, worst, trusted = convergence_curves(
        model, 1.0 / rate, target, gain=ModelBasedOptions().first_step_gain
    )
    plot = panel.plots.convergence
    np.testing.assert_allclose(plot.nominal_curve.xData, f, rtol=1e-12)
    np.testing.assert_allclose(plot.nominal_curve.yData, nominal, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(plot.worst_curve.xData, f, rtol=1e-12)
    np.testing.assert_allclose(plot.worst_curve.yData, worst, rtol=1e-9, atol=1e-12)
    assert np.all(plot.worst_curve.yData >= plot.nominal_curve.yData - 1e-12)
    assert plot.trusted_Hz == pytest.approx(trusted)
    assert plot.trusted_line.isVisible()
    assert plot.trusted_line.value() == pytest.approx(math.log10(trusted))  # log-axis coordinate
    assert plot.unity_line.value() == pytest.approx(1.0)
    assert plot.plot.getAxis("bottom").logMode and not plot.plot.getAxis("left").logMode
    assert "Hz" in plot.plot.getAxis("bottom").labelString()
    assert "L·G" in plot.plot.getAxis("left").labelString()
    # The valve bandwidth marker: ω₁/2π of the model.
    assert plot.valve_bandwidth_Hz == pytest.approx(model.omega1 / (2 * math.pi))

    # The forecast of the next run, recomputed with the core for the same drives.
    check = check_before_shot(
        model, run0.drive, run0.record, pending.drive, target, _settings(panel)
    )
    # The model-based update's prediction is this forecast: drawn once, as "predicted next".
    np.testing.assert_allclose(
        panel.plots.predicted_curve.yData, check.forecast_velocity_m_s, rtol=1e-9, atol=1e-12
    )
    assert not panel.plots.forecast_curve.isVisible()
    banner = panel.plots.check_banner
    assert banner.state == ("ok" if check.ok else "warning")
    for warning in check.warnings:
        assert html.escape(warning) in banner.text_label.text()
    # The facts of the check (trusted band, forecast errors) are listed under the buttons.
    assert f"up to {check.trusted_up_to_Hz:.0f} Hz" in panel.safety_label.text()
    assert f"e_max (eq. 35) {check.forecast_e_max_m_s:.3f} m/s" in panel.safety_label.text()
    # The last run's e_max names its metric and filter: the reported 500 Hz figure.
    assert f"e_max (eq. 35, 500 Hz) {check.last_e_max_m_s:.3f} m/s" in panel.safety_label.text()
    # ... beside the headline over the test, for the forecast and the last run.
    over_test = "e_max over the test (hit to break)"
    assert f"{over_test} {check.forecast_e_max_test_m_s:.3f} m/s" in panel.safety_label.text()
    assert f"{over_test} {check.last_e_max_test_m_s:.3f} m/s" in panel.safety_label.text()


def test_an_aggressive_setting_shows_the_warning(window, qtbot):
    panel = _first_run(window, qtbot)
    # The paper's linear method without its low-pass (p = 0): the exact inverse learns
    # beyond the frequencies the model can be trusted for.
    panel.controller.set_value("method", "linear")
    panel.controller.set_value("p", 0.0)
    pending = _compute_next(panel, qtbot)
    assert pending.method == "linear"
    model = window.session.model
    run0 = window.session.iterations[0]
    target = panel.state.values()["target_velocity_m_s"]
    check = check_before_shot(
        model, run0.drive, run0.record, pending.drive, target, _settings(panel), method="linear"
    )
    assert not check.ok and any("may diverge" in w for w in check.warnings), check.warnings
    f, nominal, worst, trusted = convergence_curves(
        model, 1.0 / panel.state.values()["rate_Hz"], target, method="linear", c1=1.0, p=0.0
    )
    plot = panel.plots.convergence
    np.testing.assert_allclose(plot.nominal_curve.yData, nominal, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(plot.worst_curve.yData, worst, rtol=1e-9, atol=1e-12)
    assert trusted < f[-1] and plot.untrusted_region.isVisible()

    banner = panel.plots.check_banner
    assert banner.state == "warning"
    assert "may diverge" in banner.text_label.text()
    assert BANNER_STYLES["warning"][0] in banner.styleSheet()
    assert not banner.icon_label.pixmap().isNull()
    # The linear method predicts with the linear model; the check's forecast differs and
    # is drawn as its own curve.
    assert panel.plots.forecast_curve.isVisible()
    np.testing.assert_allclose(
        panel.plots.forecast_curve.yData, check.forecast_velocity_m_s, rtol=1e-9, atol=1e-12
    )


def test_check_of_an_unchanged_drive_says_it_repeats_the_test_and_goes_stale_after_a_model_edit(
    window, qtbot
):
    panel = _first_run(window, qtbot)
    run0 = window.session.iterations[0]
    same = DriveSignal(run0.drive.time_s.copy(), run0.drive.drive_V.copy(), {})
    window.session.add_iteration(IterationRun(1, same, method="model-based"))
    assert panel.plots.check_banner.state == "empty"
    panel.check_pending()
    assert panel.runner.busy
    qtbot.waitUntil(lambda: panel.plots.check_banner.state != "empty", timeout=TIMEOUT_MS)
    qtbot.waitUntil(lambda: _idle(panel), timeout=TIMEOUT_MS)
    # Independent: nothing changes, so nothing lies in an untrusted band, nothing saturates;
    # the one warning is that the shot would only repeat the last test.
    target = panel.state.values()["target_velocity_m_s"]
    check = check_before_shot(
        window.session.model, run0.drive, run0.record, same, target, _settings(panel)
    )
    assert check.energy_above_trust == 0.0, check.warnings
    assert len(check.warnings) == 1 and "repeats the last test" in check.warnings[0]
    banner = panel.plots.check_banner
    assert banner.state == "warning" and BANNER_STYLES["warning"][0] in banner.styleSheet()
    assert "repeats the last test" in banner.text_label.text()
    assert not banner.stale
    assert panel.state.pending().settings["check_before_shot"] == check.summary_lines()

    set_model_parameter(
        window.undo_stack, window.session, "omega1", 1.2 * window.session.model.omega1
    )
    assert banner.stale and "model changed" in banner.text_label.text()
    panel.check_pending()
    qtbot.waitUntil(lambda: not panel.plots.check_banner.stale, timeout=TIMEOUT_MS)
    qtbot.waitUntil(lambda: _idle(panel), timeout=TIMEOUT_MS)
    # The new check is for the edited model (its valve bandwidth moved with ω₁).
    assert panel.plots.convergence.valve_bandwidth_Hz == pytest.approx(
        window.session.model.omega1 / (2 * math.pi)
    )


def test_checking_without_a_pending_drive_explains_itself(window, dialogs):
    panel = window.panels["iteration"]
    panel.check_pending()
    assert "Nothing to check" in dialogs.texts()
    assert panel.plots.check_banner.state == "empty"


def test_a_saved_check_comes_back_as_text_and_can_be_redrawn(window, qtbot, tmp_path):
    panel = _first_run(window, qtbot)
    pending = _compute_next(panel, qtbot)
    lines = list(pending.settings["check_before_shot"])
    assert lines
    path = tmp_path / "checked.h5"
    assert window.projects.save_to(path)
    with qtbot.waitSignal(window.project_loaded, timeout=TIMEOUT_MS):
        window.open_project(path)
    panel = window.panels["iteration"]
    assert panel.state.pending().settings["check_before_shot"] == lines
    banner = panel.plots.check_banner
    # Only the text travels in the project file: the banner says what it said, no curves.
    warnings = [line for line in lines if line.startswith("WARNING")]
    assert banner.state == ("warning" if warnings else "unknown")
    assert panel.plots.convergence.trusted_Hz is None
    panel.check_pending()
    qtbot.waitUntil(lambda: panel.plots.convergence.trusted_Hz is not None, timeout=TIMEOUT_MS)
    qtbot.waitUntil(lambda: _idle(panel), timeout=TIMEOUT_MS)
    assert banner.state in ("ok", "warning")
    assert panel.state.pending().settings["check_before_shot"] == lines  # same inputs, same check
