"""Plausibility in the GUI: records for the wrong step, the initial and the next drive."""

from __future__ import annotations

from hrt_gui.identification.physical import physical_estimates


def _with_values(panel, monkeypatch, **changes) -> None:
    values = panel.state.values()
    monkeypatch.setattr(panel.state, "values", lambda: {**values, **changes})


def test_initial_drive_beyond_the_table_is_refused(window, dialogs, monkeypatch) -> None:
    panel = window.panels["iteration"]
    high = float(window.session.model.calibration.velocity_m_s[-1])
    _with_values(panel, monkeypatch, target_velocity_m_s=high + 3.0)
    runs = len(window.session.iterations)
    panel.make_initial_drive()
    assert len(window.session.iterations) == runs
    assert "beyond the calibration table's range" in dialogs.texts()


def test_initial_drive_longer_than_the_stroke_is_refused(window, dialogs, monkeypatch) -> None:
    panel = window.panels["iteration"]
    _with_values(panel, monkeypatch, target_velocity_m_s=5.0, duration_s=1.0)
    panel.make_initial_drive()
    assert "more than the machine's stroke" in dialogs.texts()


def test_doubtful_model_gives_a_yellow_warning(window, dialogs) -> None:
    panel = window.panels["iteration"]
    model = window.session.model
    window.session.set_model(
        model.with_updates(omega2=2.0 * physical_estimates(model.machine)["omega2"])
    )
    panel.make_initial_drive()
    assert len(window.session.iterations) == 1
    assert not panel.plausibility.isHidden()
    assert panel.plausibility.text().startswith("warning: ω₂ = ")
    assert "#fff3cd" in panel.plausibility.styleSheet()
    window.session.set_model(model)
    panel.make_initial_drive()
    assert panel.plausibility.isHidden()


def test_next_drive_with_a_tenfold_omega2_is_refused(window, dialogs, qtbot) -> None:
    panel = window.panels["iteration"]
    panel.make_initial_drive()
    with qtbot.waitSignal(panel.fit_finished, timeout=90_000):
        panel.run_on_virtual_machine()
    model = window.session.model
    window.session.set_model(
        model.with_updates(omega2=10.0 * physical_estimates(model.machine)["omega2"])
    )
    runs = len(window.session.iterations)
    panel.fit()
    assert "model refused for learning: ω₂ = " in dialogs.texts()
    assert len(window.session.iterations) == runs and panel.state.pending() is None


def test_calibration_panel_refuses_the_shut_valve_record_with_the_reason(
    window, qtbot, dialogs
) -> None:
    panel = window.panels["calibration"]
    window.tabs.setCurrentWidget(panel)
    _, shut = window.session.records_by_role("shut_valve")[0]
    window.session.add_record("shut as calibration", "calibration", shut)
    table = window.session.model.calibration
    panel.fit()
    qtbot.waitUntil(lambda: "failed" in dialogs.texts(), timeout=60_000)
    assert "does not look like a velocity calibration run: the drive is not constant" in (
        dialogs.texts()
    )
    assert window.session.model.calibration is table
