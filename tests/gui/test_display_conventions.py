"""Plots read at a glance and operator units on screen (gui.units, gui.plot_conventions)."""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
import pytest
from PySide6.QtCore import QRectF, QSettings
from PySide6.QtWidgets import QApplication, QDoubleSpinBox, QSpinBox, QTableWidget

from hrt_gui.errors import InputError
from hrt_gui.gui import units
from hrt_gui.gui.plot_conventions import OutsideLegend, data_x_extent
from hrt_gui.gui.zoom_span import hit_and_break_s, zoom_to_test_s

TIMEOUT_MS = 90_000


def show(window, name):
    panel = window.panels[name]
    if name != "parameters":
        window.tabs.setCurrentWidget(panel)
    QApplication.processEvents()
    return panel


def run_iteration(window, qtbot):
    """Initial drive and one run on the virtual machine: the iteration plots have data."""
    panel = show(window, "iteration")
    panel.make_initial_drive()
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.run_on_virtual_machine()
    QApplication.processEvents()
    return panel


def plot_items(widget) -> list[pg.PlotItem]:
    """Every pyqtgraph plot drawn inside a widget."""
    found = []
    for view in widget.findChildren(pg.GraphicsView):
        found += [i for i in view.scene().items() if isinstance(i, pg.PlotItem)]
    return found


# -- unit table ------------------------------------------------------------------------


@pytest.mark.parametrize("quantity", sorted(units.QUANTITIES))
def test_every_quantity_round_trips_display_to_si(quantity):
    for si in (0.0, 1.234e-3, 2.8e7, -5.0):
        shown = units.to_display(quantity, si)
        assert units.to_si(quantity, shown) == pytest.approx(si, rel=1e-12, abs=1e-300)


def test_display_units_are_the_operators():
    # References: 1 bar = 1e5 Pa, 1 psi = 6894.757 Pa (NIST SP 811 B.8), f = ω / 2π.
    assert units.format_value("pressure", 2.8e7) == "280.0 bar"
    assert units.format_value("dead_time", 0.0016) == "1.6000 ms"
    assert units.format_value("angular_frequency", 2 * math.pi * 150.0) == "150.000 Hz"
    assert units.format_value("force", 50e3) == "50.00 kN"
    assert units.format_value("length", 0.0123) == "12.30 mm"
    assert "rad/s" in units.tooltip_note("angular_frequency", 2 * math.pi * 150.0)
    assert units.to_si("pressure", 1.0) == pytest.approx(1e5)


def test_pressure_preference_is_kept_and_used(window):
    assert units.pressure_unit_name() == "bar"
    units.set_pressure_unit("psi")
    assert QSettings().value(units.PRESSURE_SETTING) == "psi"
    assert units.to_si("pressure", 1.0) == pytest.approx(6894.757293168)
    units.set_pressure_unit("MPa")
    assert units.format_value("pressure", 2.8e7) == "28.00 MPa"
    with pytest.raises(InputError, match="pressure unit"):
        units.set_pressure_unit("atm")
    panel = show(window, "parameters")
    panel.pressure_combo.setCurrentText("psi")
    row = list(window.session.machine.to_dict()).index("Ps0")
    ps0 = window.session.machine.Ps0
    assert panel.machine_table.item(row, 1).text() == "psi"
    assert float(panel.machine_table.item(row, 0).text()) == pytest.approx(
        ps0 / 6894.757293168, rel=1e-5
    )
    # An edit in psi reaches the machine in Pa.
    panel.machine_table.item(row, 0).setText("3000")
    assert window.session.machine.Ps0 == pytest.approx(3000 * 6894.757293168)
    units.set_pressure_unit("bar")


def test_spin_boxes_convert_at_their_boundary_only(window):
    spin = window.panels["parameters"].spins["delay"]
    assert spin.suffix() == " ms"
    spin.set_si_value(0.0021)
    assert spin.value() == pytest.approx(2.1)
    assert window.session.model.delay == pytest.approx(0.0021)
    # A typed 200 Hz reaches the model as 2π·200 rad/s, from a bound spin box too.
    bound = window.panels["shut-valve"].omega2_spin
    bound.setValue(200.0)
    assert window.session.model.omega2 == pytest.approx(2 * math.pi * 200.0)
    assert "rad/s" in bound.toolTip()
    omega = window.panels["parameters"].spins["omega2"]
    assert omega.suffix() == " Hz"
    assert omega.value() == pytest.approx(window.session.model.omega2 / (2 * math.pi), abs=1e-3)


def test_every_numeric_field_shows_a_unit(window, qtbot):
    run_iteration(window, qtbot)
    window.panels.build_all()  # the hidden tabs' panels too
    checked = 0
    for spin in window.findChildren(QDoubleSpinBox) + window.findChildren(QSpinBox):
        if spin.suffix().strip():
            checked += 1
            continue
        assert "dimensionless" in spin.toolTip(), f"{spin.objectName() or spin}: no unit"
    assert checked >= 10
    tables = window.findChildren(QTableWidget)
    assert tables
    for table in tables:
        headers = [table.horizontalHeaderItem(c).text() for c in range(table.columnCount())]
        for col, header in enumerate(headers):
            cells = [table.item(r, col) for r in range(table.rowCount())]
            texts = [c.text() for c in cells if c is not None and c.text() not in ("", "—")]
            numeric = bool(texts) and all(_is_number(t) for t in texts)
            if not numeric or header in ("run", "point"):
                continue  # labels and counts
            has_unit = "(" in header or "unit" in headers
            assert has_unit, f"column {header!r} of {table.toolTip()!r} shows no unit"


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


# -- legends ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "size", [(1200, 800), (1366, 768), (1920, 1080)], ids=["1200x800", "1366x768", "1920x1080"]
)
def test_no_legend_covers_plotted_data_on_any_panel(window, qtbot, size):
    run_iteration(window, qtbot)
    window.resize(*size)
    legends = 0
    for name in ("calibration", "shut-valve", "square-wave", "c1", "iteration"):
        panel = show(window, name)
        qtbot.wait(50)
        for plot in plot_items(panel):
            legend = plot.legend
            if legend is None or not legend.items or not legend.isVisible():
                continue
            legends += 1
            box = legend.sceneBoundingRect()
            view = plot.vb.sceneBoundingRect()
            # Above the view box; in rows no wider than the view box unless a single
            # column is; within its plot (not over the plot beside it) when it fits.
            assert box.bottom() <= view.top() + 1, f"{name}: legend {box} inside {view}"
            assert box.width() <= view.width() + 1 or legend.columnCount == 1
            outer = plot.sceneBoundingRect()
            if box.width() <= outer.width():
                assert outer.left() - 1 <= box.left() and box.right() <= outer.right() + 1, (
                    f"{name}: legend {box} reaches out of its plot {outer}"
                )
            for item in plot.listDataItems():
                if not item.isVisible():
                    continue
                (x0, x1), (y0, y1) = item.dataBounds(0), item.dataBounds(1)
                if x0 is None or y0 is None or not np.isfinite([x0, x1, y0, y1]).all():
                    continue  # an empty curve
                data = plot.vb.mapViewToScene(QRectF(x0, y0, x1 - x0, y1 - y0)).boundingRect()
                shown = data.intersected(view)
                assert not box.intersects(shown), (
                    f"{name}: legend {box} covers {item.name()!r} at {shown}"
                )
    assert legends >= 6


def test_legend_sits_above_the_view_box(window):
    plot = show(window, "c1").overlay.signal_plot
    assert isinstance(plot.legend, OutsideLegend)
    assert plot.legend.sceneBoundingRect().bottom() <= plot.vb.sceneBoundingRect().top() + 1


# -- zoom to the test ------------------------------------------------------------------


def test_zoom_range_is_hit_minus_5_ms_to_break_plus_5_ms():
    # A made-up test: loaded from 40 ms, peak 50 kN at 42 ms, collapse at 43 ms, then
    # ringing at ±3 kN (below 20 % of the peak).
    t = np.arange(0.0, 0.075, 1e-5)
    force = np.where((t >= 0.040) & (t < 0.042), 25e6 * (t - 0.040), 0.0)
    force = np.where((t >= 0.042) & (t < 0.043), 50e3, force)
    force = np.where(t >= 0.043, 3e3 * np.sin(2 * np.pi * 2e3 * (t - 0.043)), force)
    hit, broken = hit_and_break_s(t, force)
    assert hit == pytest.approx(0.04004, abs=2e-5)  # first sample above 1 kN
    assert broken == pytest.approx(0.043, abs=2e-5)
    assert zoom_to_test_s(t, force) == pytest.approx((hit - 0.005, broken + 0.005))
    assert zoom_to_test_s(t, np.zeros_like(t)) is None
    # The margins stay inside the record.
    assert zoom_to_test_s(t[t > 0.038], force[t > 0.038])[0] == pytest.approx(t[t > 0.038][0])


def test_iteration_plots_open_on_the_test_and_toggle_to_the_whole_record(window, qtbot):
    panel = run_iteration(window, qtbot)
    plots = panel.plots
    record = window.session.iterations[-1].record
    expected = zoom_to_test_s(record.time_s, record.force_N)
    assert expected is not None and expected[1] - expected[0] < 0.5 * record.time_s[-1]
    for plot in (plots.velocity_plot, plots.force_plot, plots.drive_plot):  # linked
        assert plot.vb.viewRange()[0] == pytest.approx(list(expected), abs=1e-6)
    plots.zoom.toggle()
    whole = data_x_extent([plots.velocity_plot, plots.force_plot, plots.drive_plot])
    low, high = plots.velocity_plot.vb.viewRange()[0]
    assert low <= whole[0] + 1e-9 and high >= whole[1] - 1e-9
    assert plots.zoom_button.text().startswith("Zoom to test")
    plots.zoom_button.click()
    assert plots.velocity_plot.vb.viewRange()[0] == pytest.approx(list(expected), abs=1e-6)


def test_c1_panel_opens_on_the_tests_of_the_checked_records(window):
    panel = show(window, "c1")
    panel.refresh_model_overlay()
    spans = [zoom_to_test_s(r.time_s, r.force_N) for _n, r in panel.selected()]
    low = min(s[0] for s in spans)
    high = max(s[1] for s in spans)
    assert panel.overlay.signal_plot.vb.viewRange()[0] == pytest.approx([low, high], abs=1e-6)
    # The force plot is linked by screen position (pyqtgraph), in a view box of a
    # slightly different width: it shows the same instants, give or take a few pixels.
    f_low, f_high = panel.force_plot.vb.viewRange()[0]
    assert f_low <= low + 1e-6 and f_high >= high - 1e-6
    assert f_high - f_low < 1.1 * (high - low)
    # No specimen test in the shut-valve record: the button says so and is off.
    shut = show(window, "shut-valve")
    assert not shut.overlay.zoom_button.isEnabled()


# -- axes and readout ------------------------------------------------------------------


def test_axes_show_operator_units_at_a_fixed_scale(window, qtbot):
    panel = run_iteration(window, qtbot)
    force_axis = panel.plots.force_plot.getAxis("left")
    assert force_axis.labelUnits == "kN" and force_axis.scale == pytest.approx(1e-3)
    time_axis = panel.plots.drive_plot.getAxis("bottom")
    assert time_axis.labelUnits == "ms" and time_axis.scale == pytest.approx(1e3)
    residual = show(window, "c1").overlay.residual_plot.getAxis("left")
    assert residual.labelUnits == "m/s" and not residual.autoSIPrefix


def test_one_run_iteration_axis_has_integer_ticks_and_no_factor(window, qtbot):
    panel = run_iteration(window, qtbot)
    axis = panel.plots.error_plot.getAxis("bottom")
    assert not axis.autoSIPrefix
    assert "x0" not in axis.labelString() and axis.autoSIPrefixScale == 1.0
    low, high = panel.plots.error_plot.vb.viewRange()[0]
    assert (low, high) == pytest.approx((-0.5, 0.5))
    ticks = axis.tickValues(low, high, 400)
    assert [v for v in ticks[0][1] if low <= v <= high] == [0.0]


def test_crosshair_reads_time_and_value_in_operator_units(window, qtbot):
    panel = run_iteration(window, qtbot)
    crosshair = panel.plots.force_plot.crosshair
    crosshair.show_at(0.0423, 48.2e3)
    assert crosshair.text == "t 42.30 ms   force 48.20 kN"
    assert crosshair.line.isVisible() and crosshair.line.value() == pytest.approx(0.0423)


# -- the method's own c₁ ---------------------------------------------------------------


def test_iteration_panel_shows_the_c1_the_method_uses(window):
    panel = show(window, "iteration")
    model = window.session.model
    target = panel.state.values()["target_velocity_m_s"]
    panel.settings_box.method_combo.setCurrentText("model-based")
    assert panel.settings_box.c1_used.text().startswith(f"{model.c1_at(target):.3f}")
    assert (
        not panel.settings_box.spins["c1"].isEnabled()
        and not panel.settings_box.spins["p"].isEnabled()
    )
    assert "Not used by model-based" in panel.settings_box.spins["c1"].toolTip()
    panel.settings_box.method_combo.setCurrentText("linear")
    assert panel.settings_box.spins["c1"].isEnabled() and panel.settings_box.spins["p"].isEnabled()
    typed = panel.state.values()["c1"]
    assert panel.settings_box.c1_used.text().startswith(f"{typed:.3f}")
    panel.settings_box.model_c1.setChecked(True)
    assert panel.settings_box.c1_used.text().startswith(f"{model.c1_at(target):.3f}")
    assert not panel.settings_box.spins["c1"].isEnabled()
    panel.settings_box.method_combo.setCurrentText("nonlinear")
    assert panel.settings_box.c1_used.text().startswith("not used")
    assert not panel.settings_box.model_c1.isEnabled()
