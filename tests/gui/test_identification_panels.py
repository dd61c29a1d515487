"""Panels 1–5 on the demo project: fits run in the worker and the overlays show their data."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.gui import backend

FIT_TIMEOUT_MS = 90_000


def show(window, name):
    panel = window.panels[name]
    if name != "parameters":
        window.tabs.setCurrentWidget(panel)
    return panel


def run_fit(qtbot, panel):
    with qtbot.waitSignal(panel.fit_finished, timeout=FIT_TIMEOUT_MS) as blocker:
        panel.fit()
    return blocker.args[0]


def curve(item):
    """The full data of a curve (getData() returns the downsampled, clipped view)."""
    return np.asarray(item.xData), np.asarray(item.yData)


def test_demo_has_every_step(window):
    roles = {role for _name, role, _rec in window.session.iter_records()}
    assert {"calibration", "shut_valve", "square_wave", "specimen"} <= roles
    assert window.session.model is not None


def test_parameter_panel_shows_eq15_estimates(window):
    panel = show(window, "parameters")
    m = window.session.machine
    # Eq. 15 by hand: ω₂ = sqrt(2 k A² / M), k = B / V at mid stroke (eq. 10).
    k = m.B / (0.5 * (m.V10 + m.V20))
    expected = np.sqrt(2 * k * (0.5 * (m.A1 + m.A2)) ** 2 / m.M)
    # Shown as f = ω₂ / 2π in Hz (operator units), ω₂ in rad/s in the tooltip.
    assert panel.estimate_labels["omega2"].text() == f"{expected / (2 * np.pi):.6g} Hz"
    assert f"{expected:.6g} rad/s" in panel.estimate_labels["omega2"].toolTip()
    # The spin box shows the model's value to its display precision (0.001 rad/s).
    # The spin box shows Hz to its display precision (0.001 Hz = 2π·0.001 rad/s).
    assert panel.spins["omega2"].si_value() == pytest.approx(
        window.session.model.omega2, abs=2 * np.pi * 1e-3
    )


def test_calibration_fit_updates_table_plot_points_and_windows(window, qtbot):
    panel = show(window, "calibration")
    fit = run_fit(qtbot, panel)
    table = window.session.model.calibration
    assert table is fit.table
    x, y = curve(panel.table_curve)
    np.testing.assert_array_equal(x, fit.table.drive_V)
    np.testing.assert_array_equal(y, fit.table.velocity_m_s)
    px, _ = panel.points_scatter.getData()
    assert len(px) == len(fit.points) == len(window.session.records_by_role("calibration"))
    name = panel.current_name()
    names = [n for n, _ in window.session.records_by_role("calibration")]
    assert panel.region.getRegion() == pytest.approx(fit.windows[names.index(name)])
    record = dict(window.session.records_by_role("calibration"))[name]
    mx, my = curve(panel.overlay.measured_curves[0])
    np.testing.assert_allclose(my, backend.measured_velocity(record))
    # Over the steady-state window the fitted table must explain the run: the model
    # velocity there is within 2 % of the measured mean (what the table point is).
    t0, t1 = panel.region.getRegion()
    inside = (mx >= t0) & (mx <= t1)
    _, model_y = curve(panel.overlay.model_curves[0])
    assert np.mean(model_y[inside]) == pytest.approx(np.mean(my[inside]), rel=0.02)
    # The fit is one undo step: undo restores the physical-estimate table.
    window.undo_stack.undo()
    assert window.session.model.calibration is not fit.table


def test_dragging_a_window_is_undoable_and_used_by_the_next_fit(window, qtbot):
    panel = show(window, "calibration")
    fit = run_fit(qtbot, panel)
    name = panel.current_name()
    t0, t1 = panel.region.getRegion()
    panel.region.setRegion((t0 + 0.01, t1))  # emits sigRegionChangeFinished
    assert window.session.setting("calibration_windows")[name][0] == pytest.approx(t0 + 0.01)
    fit2 = run_fit(qtbot, panel)
    names = [n for n, _ in window.session.records_by_role("calibration")]
    assert fit2.windows[names.index(name)][0] == pytest.approx(t0 + 0.01, abs=2e-4)
    assert fit.windows[names.index(name)][0] == pytest.approx(t0)


def test_shut_valve_fit_and_live_hand_adjustment(window, qtbot):
    panel = show(window, "shut-valve")
    fit = run_fit(qtbot, panel)
    assert window.session.model.omega2 == pytest.approx(fit.omega2)
    assert window.session.model.zeta20 == pytest.approx(fit.zeta20)
    assert panel.shut_line.value() == pytest.approx(fit.shut_time_s)
    overlay = panel.overlay.overlays[0]
    # Same ω₂, ζ₂₀ and window as the fitter: the overlay's least-squares amplitudes give
    # the fitter's own fit figure (an independent recomputation of its residual).
    assert overlay.fit_percent == pytest.approx(fit.fit_percent, abs=0.5)
    assert overlay.time_s[0] == pytest.approx(fit.fit_window_s[0])
    before = curve(panel.overlay.model_curves[0])[1].copy()
    # Hand adjustment: a 10 % wrong ω₂ must visibly worsen the overlay, at once.
    with qtbot.waitSignal(panel.overlay_updated, timeout=5000):
        panel.omega2_spin.set_si_value(fit.omega2 * 1.1)
    after = curve(panel.overlay.model_curves[0])[1]
    assert not np.allclose(after, before)
    assert panel.overlay.overlays[0].fit_percent < fit.fit_percent - 10
    window.undo_stack.undo()
    np.testing.assert_allclose(curve(panel.overlay.model_curves[0])[1], before)
    window.undo_stack.redo()
    # Within the spin box's display precision (0.001 Hz).
    assert window.session.model.omega2 == pytest.approx(fit.omega2 * 1.1, abs=2 * np.pi * 1e-3)


def test_square_wave_fit_overlays_every_record(window, qtbot):
    show(window, "calibration")
    run_fit(qtbot, window.panels["calibration"])
    show(window, "shut-valve")
    run_fit(qtbot, window.panels["shut-valve"])  # the steps in order: ω₂ before the valve
    panel = show(window, "square-wave")
    before = [o.fit_percent for o in panel.overlay.overlays]
    fit = run_fit(qtbot, panel)
    records = window.session.records_by_role("square_wave")
    assert len(panel.overlay.overlays) == len(records) == len(panel.overlay.model_curves)
    for key in ("zeta21", "omega1", "zeta1", "delay"):
        assert getattr(window.session.model, key) == pytest.approx(fit.parameters[key])
        assert panel.spins[key].si_value() == pytest.approx(fit.parameters[key], rel=1e-3)
    after = [o.fit_percent for o in panel.overlay.overlays]
    assert np.mean(after) >= np.mean(before) - 1.0  # the fit does not make the match worse
    # Two figures, each saying what it covers: the plot's per record as plotted, the
    # result's over the fit windows of all records together.
    mean_plotted = np.mean(after)
    assert panel.overlay.fit_text.startswith(f"fit as plotted {mean_plotted:.1f} % mean")
    assert panel.result_box.labels["fit"].text().startswith(f"{fit.fit_percent:.1f}")
    form = panel.result_box.form
    row_label = form.labelForField(panel.result_box.labels["fit"]).text()
    assert row_label == "fit (fit windows)"
    # The spool rate limit is read from the calibration runs' run-ups with the fitted valve
    # (the demo machine's valve slews at 150 /s: its truth file), applied and shown.
    rate = window.session.fits["spool_rate"].spool_rate_per_s
    assert 100.0 < rate < 250.0
    assert window.session.model.spool_rate_per_s == rate
    assert panel.result_box.labels["spool_rate_per_s"].text().startswith(f"{rate:.0f} /s")
    assert "spool_rate" in window.session.model.fits
    window.undo_stack.undo()
    assert window.session.model.spool_rate_per_s != rate
    window.undo_stack.redo()
    assert window.session.model.spool_rate_per_s == rate


def test_c1_control_drives_the_live_overlay(window, qtbot):
    panel = show(window, "c1")
    name, record = panel.selected()[0]
    with qtbot.waitSignal(panel.overlay_updated, timeout=5000):
        panel.slider.setValue(0)
    assert window.session.model.c1 == 0.0
    zero = curve(panel.overlay.model_curves[0])[1].copy()
    with qtbot.waitSignal(panel.overlay_updated, timeout=5000):
        panel.slider.setValue(200)
    assert window.session.model.c1 == pytest.approx(2.0)
    expected = backend.record_overlay(name, window.session.model, record, c1=2.0)
    np.testing.assert_allclose(curve(panel.overlay.model_curves[0])[1], expected.model)
    # r(c₁F) < 1 under load (eq. 18): more c₁, lower model velocity while loaded.
    loaded = record.force_N > 0.5 * record.force_N.max()
    assert np.mean(expected.model[loaded]) < np.mean(zero[loaded])
    _fx, fy = curve(panel.force_curves[0])
    np.testing.assert_array_equal(fy, record.force_N)


def test_c1_fit_applies_c1_and_c1_by_velocity(window, qtbot):
    panel = show(window, "c1")
    fit = run_fit(qtbot, panel)
    assert window.session.model.c1 == pytest.approx(fit.parameters["c1"])
    assert window.session.model.c1_by_velocity == {
        float(k): v for k, v in fit.c1_by_velocity.items()
    }
    assert panel.spin.value() == pytest.approx(fit.parameters["c1"], abs=1e-3)
    if fit.c1_by_velocity:
        assert "m/s" in panel.by_velocity.text()


def test_identify_all_runs_the_pipeline_in_the_background(window, qtbot):
    with qtbot.waitSignal(window.identified, timeout=FIT_TIMEOUT_MS) as blocker:
        window.identify_all()
    result = blocker.args[0]
    assert window.session.model is result.model
    assert {"calibration", "shut_valve", "square_wave", "spool_rate", "c1"} <= set(
        window.session.fits
    )
    assert window.session.model.spool_rate_per_s == result.fits["spool_rate"].spool_rate_per_s
    panel = show(window, "shut-valve")
    hz = result.model.omega2 / (2 * np.pi)  # shown in Hz, 3 decimals (gui.units)
    assert panel.result_box.labels["omega2"].text().startswith(f"{hz:.3f} Hz")
    window.undo_stack.undo()
    assert window.session.model is not result.model


def test_a_parameter_edit_keeps_the_zoom(window, qtbot):
    panel = show(window, "calibration")
    plot = panel.overlay.signal_plot
    plot.setXRange(0.02, 0.03, padding=0)
    with qtbot.waitSignal(panel.overlay_updated, timeout=5000):
        window.panels["parameters"].spins["omega1"].set_si_value(700.0)
    assert plot.getViewBox().viewRange()[0] == pytest.approx([0.02, 0.03])
