"""Desktop conventions: shortcuts, tooltips with units, machine edits, theme."""

from __future__ import annotations

import pyqtgraph as pg
import pytest
from PySide6.QtCore import Qt
from PySide6.QtGui import QColor, QPalette
from PySide6.QtWidgets import QApplication

from hrt_gui.gui.panels.widgets import ModelParameterSpin
from hrt_gui.model.plant_model import MODEL_PARAMETER_UNITS


def test_ctrl_f_fits_the_current_panel(window, qtbot):
    panel = window.panels["shut-valve"]
    window.tabs.setCurrentWidget(panel)
    window.activateWindow()
    with qtbot.waitSignal(panel.fit_finished, timeout=60_000):
        qtbot.keyClick(window, Qt.Key.Key_F, Qt.KeyboardModifier.ControlModifier)
    assert window.session.fits["shut_valve"] is not None


def test_undo_redo_shortcuts(window, qtbot):
    spin = window.panels["parameters"].spins["zeta1"]
    old = window.session.model.zeta1
    spin.setValue(0.5)
    assert window.session.model.zeta1 == 0.5
    qtbot.keyClick(window, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert window.session.model.zeta1 == pytest.approx(old)
    qtbot.keyClick(window, Qt.Key.Key_Y, Qt.KeyboardModifier.ControlModifier)
    assert window.session.model.zeta1 == 0.5


def test_the_spool_rate_limit_is_edited_as_a_number_or_no_limit(window, qtbot):
    panel = window.panels["parameters"]
    spin = panel.spool_spin
    assert window.session.model.spool_rate_per_s == float("inf")  # the demo's estimates
    assert spin.text() == "no limit" and "unit 1/s" in spin.toolTip()
    spin.setValue(90.0)
    assert window.session.model.spool_rate_per_s == 90.0
    window.undo_stack.undo()
    assert window.session.model.spool_rate_per_s == float("inf")
    assert spin.text() == "no limit"
    window.undo_stack.redo()
    assert spin.value() == 90.0
    spin.setValue(0.0)  # back to none
    assert window.session.model.spool_rate_per_s == float("inf")


def test_every_parameter_control_names_its_unit(window):
    window.panels.build_all()  # the hidden tabs' panels too
    spins = window.findChildren(ModelParameterSpin)
    assert spins
    for spin in spins:
        unit = MODEL_PARAMETER_UNITS[spin.key]
        # The SI unit is named in the tooltip (the spin box itself shows the display unit).
        assert (f"SI unit {unit}" in spin.toolTip() or f"unit {unit}" in spin.toolTip()) or (
            unit == "1" and "dimensionless" in spin.toolTip()
        )
    for spin in window.panels["parameters"].spins.values():
        assert "unit" in spin.toolTip() or "dimensionless" in spin.toolTip()


def test_machine_edit_is_undoable_and_updates_estimates(window):
    panel = window.panels["parameters"]
    old_mass = window.session.machine.M
    before = panel.estimate_labels["omega2"].text()
    row = list(panel.session.machine.to_dict()).index("M")
    panel.machine_table.item(row, 0).setText(str(4 * old_mass))
    assert window.session.machine.M == 4 * old_mass
    # ω₂ = sqrt(2kA²/M): four times the mass halves the estimate (eq. 15).
    new = float(panel.estimate_labels["omega2"].text().split()[0])
    assert new == pytest.approx(0.5 * float(before.split()[0]), rel=1e-5)
    window.undo_stack.undo()
    assert window.session.machine.M == old_mass


def test_invalid_machine_value_is_refused_with_a_dialog(window, dialogs):
    panel = window.panels["parameters"]
    row = list(panel.session.machine.to_dict()).index("B")
    panel.machine_table.item(row, 0).setText("-1")
    assert window.session.machine.B > 0
    assert "Invalid machine value" in dialogs.texts()


def test_plot_colours_follow_the_palette(qapp):
    from hrt_gui.gui.theme import apply_theme, is_dark

    saved = qapp.palette()
    old = pg.getConfigOption("background"), pg.getConfigOption("foreground")
    dark = QPalette()
    for role, colour in (
        (QPalette.ColorRole.Window, "#202020"),
        (QPalette.ColorRole.WindowText, "#f0f0f0"),
        (QPalette.ColorRole.Base, "#181818"),
        (QPalette.ColorRole.Text, "#eeeeee"),
    ):
        dark.setColor(role, QColor(colour))
    try:
        QApplication.setPalette(dark)
        apply_theme(qapp)
        assert is_dark(qapp.palette())
        assert QColor(pg.getConfigOption("background")).name() == "#181818"
        assert QColor(pg.getConfigOption("foreground")).name() == "#eeeeee"
    finally:
        QApplication.setPalette(saved)
        pg.setConfigOptions(background=old[0], foreground=old[1])
