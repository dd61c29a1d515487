"""The iteration panel read at a glance on a 1366 × 768 screen (and at 1920 × 1080).

The window fits the screen with the shot log open, the run table keeps four runs and
every column in view, the buttons stay in view, the check plot's title and its line
labels stay inside the plot. The shared conventions behind them (legend columns, titles
that shorten, labels that turn at an edge) are tested on bare plots too.
"""

from __future__ import annotations

from types import SimpleNamespace

import pyqtgraph as pg
import pytest
from PySide6.QtCore import QPointF, QRectF
from PySide6.QtWidgets import QApplication

from hrt_gui.gui.panels.iteration_check import TITLE_FORMS
from hrt_gui.gui.plot_conventions import fit_title, keep_label_inside, outside_legend

TIMEOUT_MS = 90_000
SMALL = (1366, 768)
LARGE = (1920, 1080)


def at_size(window, size):
    window.resize(*size)
    for _ in range(5):
        QApplication.processEvents()


def iteration_panel(window):
    panel = window.panels["iteration"]
    window.tabs.setCurrentWidget(panel)
    QApplication.processEvents()
    return panel


def synthetic_runs(count):
    """Made-up runs: the errors fall by a third per run."""
    return [
        SimpleNamespace(
            index=i,
            method="initial" if i == 0 else "model-based",
            record=object(),
            e_max_m_s=1.6 * (2 / 3) ** i,
            e_mean_m_s=0.8 * (2 / 3) ** i,
            e_max_to_fracture_m_s=1.5 * (2 / 3) ** i,
            e_mean_to_fracture_m_s=0.7 * (2 / 3) ** i,
            settings={} if i == 0 else {"forecast_e_max_test_m_s": 1.2 * (2 / 3) ** i},
        )
        for i in range(count)
    ]


def inside(inner: QRectF, outer: QRectF, tolerance: float = 1.0) -> bool:
    return outer.adjusted(-tolerance, -tolerance, tolerance, tolerance).contains(inner)


def checked_panel(window, qtbot):
    """A run on the virtual machine and the next drive computed: the check is drawn."""
    panel = iteration_panel(window)
    panel.make_initial_drive()
    with qtbot.waitSignal(panel.fit_finished, timeout=TIMEOUT_MS):
        panel.run_on_virtual_machine()
    qtbot.waitUntil(lambda: not panel.runner.busy, timeout=TIMEOUT_MS)
    panel.fit()
    qtbot.waitUntil(lambda: panel.plots.convergence.trusted_Hz is not None, timeout=TIMEOUT_MS)
    qtbot.waitUntil(lambda: not panel.runner.busy, timeout=TIMEOUT_MS)
    return panel


# -- the window and the left column ----------------------------------------------------


def test_main_window_fits_a_1366x768_screen_with_the_shot_log_open(window):
    assert window.shot_log_dock.isVisible()
    hint = window.minimumSizeHint()
    assert hint.width() <= SMALL[0] and hint.height() <= SMALL[1]
    at_size(window, SMALL)
    assert (window.width(), window.height()) == SMALL


def test_run_table_shows_four_runs_and_every_column_at_1366x768(window):
    panel = iteration_panel(window)
    at_size(window, SMALL)
    table = panel.table
    table.show_runs(synthetic_runs(6))
    QApplication.processEvents()
    height = table.viewport().height()
    shown = [
        row
        for row in range(table.rowCount())
        if 0 <= table.rowViewportPosition(row)
        and table.rowViewportPosition(row) + table.rowHeight(row) <= height
    ]
    assert len(shown) >= 4, f"{len(shown)} runs in view ({height} px)"
    # Every column in view: no horizontal scrolling, each as wide as its header's lines.
    assert table.horizontalHeader().length() <= table.viewport().width()
    metrics = table.horizontalHeader().fontMetrics()
    for col in range(table.columnCount()):
        lines = table.horizontalHeaderItem(col).text().split("\n")
        assert table.columnWidth(col) >= max(metrics.horizontalAdvance(t) for t in lines)
    # The percentages of the made-up runs: run 1's e_max over the test is 2/3 of run 0's.
    assert table.item(1, 3).text() == "66.7" and table.item(1, 2).text() == "1.000"
    assert table.item(1, 7).text() == "1.067"  # eq. 35 as written beside it
    # The forecast beside the measured e_max; none for the initial run.
    assert table.item(1, table.FORECAST_COLUMN).text() == "0.800"
    assert table.item(0, table.FORECAST_COLUMN).text() == "—"
    # The loop's buttons stay in view above the table.
    for action, button in panel.buttons.buttons.items():
        assert not button.visibleRegion().isEmpty(), f"button {action!r} out of view"


def test_status_lines_fold_to_the_safety_verdict(window):
    panel = iteration_panel(window)
    panel.make_initial_drive()
    QApplication.processEvents()
    lines = panel.status_lines
    text = panel.safety_label.text()
    assert text.startswith("newest drive 0:") and "\n" not in text
    # One line: nothing to unfold.
    assert lines.toggle.text() == text and not lines.toggle.isEnabled()
    # Several lines (made up): folded to the first, the whole text in the tooltip.
    text = "newest drive 3: safe\ncheck before the shot:\nupdate converges up to 787 Hz"
    lines.set_text(text)
    assert lines.toggle.text() == "newest drive 3: safe" and lines.toggle.isEnabled()
    assert text in lines.toggle.toolTip()
    assert not panel.safety_label.isVisible()
    lines.toggle.click()
    assert panel.safety_label.isVisible() and panel.safety_label.text() == text
    lines.toggle.click()
    assert not panel.safety_label.isVisible()
    lines.set_text("")
    assert not lines.isVisible()


def test_settings_need_no_scrolling_at_1920x1080(window):
    panel = iteration_panel(window)
    at_size(window, SMALL)
    at_size(window, LARGE)  # growing again: the settings take their height first
    assert panel.settings_scroll.verticalScrollBar().maximum() == 0
    table = panel.table
    assert table.height() >= table.minimumSizeHint().height()


# -- the check plot --------------------------------------------------------------------


@pytest.mark.parametrize(
    "sizes",
    [(SMALL,), (LARGE,), (LARGE, SMALL)],
    ids=["1366x768", "1920x1080", "1920x1080-then-1366x768"],
)
def test_check_plot_title_and_labels_lie_inside_the_plot(window, qtbot, sizes):
    panel = checked_panel(window, qtbot)
    for size in sizes:
        at_size(window, size)
    check = panel.plots.convergence
    plot = check.plot
    view = plot.vb.sceneBoundingRect()
    for line in (check.trusted_line, check.valve_line):
        assert line.isVisible()
        label = line.label.sceneBoundingRect()
        assert inside(label, view), f"{line.label.toPlainText()!r} at {label} outside {view}"
    assert f"{check.trusted_Hz:.0f} Hz" in check.trusted_line.label.toPlainText()
    assert f"{check.valve_bandwidth_Hz:.0f} Hz" in check.valve_line.label.toPlainText()
    trusted = check.trusted_line.label.sceneBoundingRect()
    valve = check.valve_line.label.sceneBoundingRect()
    assert not trusted.intersects(valve), f"labels overlap: {trusted} and {valve}"
    graphics = panel.plots.graphics
    shown = graphics.mapToScene(graphics.viewport().rect()).boundingRect()
    assert inside(plot.sceneBoundingRect(), shown), "the check plot is cut off"
    title = plot.titleLabel
    assert inside(title.item.sceneBoundingRect(), shown), f"title {title.text!r} cut off"
    assert title.text in TITLE_FORMS
    assert title.toolTip() == TITLE_FORMS[0]
    if size == LARGE:
        assert title.text == TITLE_FORMS[0]  # room for the whole title


# -- the shared conventions on bare plots ----------------------------------------------


@pytest.fixture
def bare_plot(qtbot):
    widget = pg.GraphicsLayoutWidget()
    qtbot.addWidget(widget)
    widget.resize(420, 300)
    widget.show()
    plot = widget.addPlot()
    plot.setXRange(0.0, 10.0, padding=0)
    plot.setYRange(0.0, 1.0, padding=0)
    QApplication.processEvents()
    return widget, plot


def test_marker_label_turns_and_shortens_to_stay_in_view(bare_plot):
    _widget, plot = bare_plot
    line = pg.InfiniteLine(angle=90, label="", labelOpts={"position": 0.5})
    plot.addItem(line)
    forms = ("a label long enough to need room", "short")
    for x, side, text in (
        (9.5, "left", forms[0]),  # no room right of the line: the label turns left
        (0.5, "right", forms[0]),
        (5.0, "right", forms[1]),  # half the view either side: the short form fits
    ):
        line.setValue(x)
        QApplication.processEvents()
        assert keep_label_inside(line, forms, prefer="right") == text
        QApplication.processEvents()
        rect = line.label.sceneBoundingRect()
        assert inside(rect, plot.vb.sceneBoundingRect()), (x, rect)
        line_x = plot.vb.mapViewToScene(QPointF(x, 0.0)).x()
        if side == "left":
            assert rect.right() <= line_x + 1
        else:
            assert rect.left() >= line_x - 1


def test_title_takes_the_longest_form_that_fits(bare_plot):
    _widget, plot = bare_plot
    forms = ("a title far too long for a plot of four hundred pixels", "a short title")
    assert fit_title(plot, forms, 1e6) == forms[0]
    assert fit_title(plot, forms, 150.0) == forms[1]
    assert plot.titleLabel.item.boundingRect().width() <= 150.0
    assert plot.titleLabel.toolTip() == forms[0]


def test_legend_takes_as_many_columns_as_its_view_box_holds(bare_plot):
    widget, plot = bare_plot
    legend = outside_legend(plot)
    for i in range(4):
        plot.plot([0, 10], [i, i], name=f"entry {i}")
    QApplication.processEvents()
    view = plot.vb.geometry()
    assert legend.columnCount == 4 and legend.width() <= view.width()
    widget.resize(160, 300)  # narrow: fewer columns, more rows, still above the data
    QApplication.processEvents()
    view = plot.vb.geometry()
    assert legend.columnCount < 4
    assert legend.width() <= view.width() or legend.columnCount == 1
    assert legend.sceneBoundingRect().bottom() <= plot.vb.sceneBoundingRect().top() + 1


def test_c1_force_plot_shares_the_velocity_plots_legend(window):
    panel = window.panels["c1"]
    window.tabs.setCurrentWidget(panel)
    panel.refresh_model_overlay()
    QApplication.processEvents()
    names = [name for name, _record in panel.selected()]
    assert len(names) >= 2
    # Every record named once, in the velocity plot's legend; the force curves keep
    # their names (CSV export) but add no second legend of the same colours.
    shown = {label.text for _sample, label in panel.overlay.signal_plot.legend.items}
    assert set(names) <= shown
    assert [curve.name() for curve in panel.force_curves] == names
    assert not panel.force_plot.legend.items and not panel.force_plot.legend.isVisible()


def test_the_parameter_dock_narrowed_to_its_least_keeps_every_value_in_view(window) -> None:
    at_size(window, SMALL)
    window.show()
    from PySide6.QtCore import Qt

    window.resizeDocks([window.parameters_dock], [60], Qt.Orientation.Horizontal)
    for _ in range(5):
        QApplication.processEvents()
    panel = window.parameters_panel
    viewport = panel.parentWidget()
    assert viewport.width() >= panel.minimumSizeHint().width()
    panel.uncertainty_labels["zeta21"].setText("± 0.0203 s/m")
    for key, label in panel.uncertainty_labels.items():
        right = label.mapTo(viewport, label.rect().topRight()).x()
        assert right <= viewport.width(), key
        assert label.width() >= label.fontMetrics().horizontalAdvance(label.text()), key
