"""The start window: shown at once, with nothing numerical beyond numpy behind it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from PySide6.QtGui import QImage

from hrt_gui.gui import app, crash, demo

REPO_ROOT = Path(__file__).resolve().parents[2]

#: Imports of tenths of a second to seconds that the start window does not need: the fitters'
#: and the learning methods' scipy modules, python-control (and matplotlib behind it),
#: numba (imported on the first kernel call) and h5py (on the first HDF5 file).
DEFERRED = (
    "scipy.signal",
    "scipy.optimize",
    "scipy.stats",
    "scipy.ndimage",
    "control",
    "numba",
    "h5py",
)

_PROBE = f"""
import json, sys
from hrt_gui.gui.app import create_application
application = create_application()
from hrt_gui.gui.main_window import MainWindow
window = MainWindow()
window.ask_before_close = False
window.use_recovery = False
window.new_project()
print(json.dumps([m for m in {DEFERRED!r} if m in sys.modules]))
"""


def test_the_start_window_builds_without_the_heavy_modules(tmp_path):
    env = {
        **os.environ,
        "PYTHONPATH": str(REPO_ROOT),
        "QT_QPA_PLATFORM": "offscreen",
        "XDG_CONFIG_HOME": str(tmp_path / "config"),
        "XDG_STATE_HOME": str(tmp_path / "state"),
        "XDG_DATA_HOME": str(tmp_path / "data"),
    }
    done = subprocess.run(
        [sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env, check=True
    )
    assert json.loads(done.stdout.splitlines()[-1]) == []


def test_screenshot_without_demo_renders_the_start_window(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)
    monkeypatch.setattr(crash, "interactive", True)

    def no_demo(*args, **kwargs):
        raise AssertionError("the start window needs no demo")

    monkeypatch.setattr(demo, "build_demo", no_demo)
    path = tmp_path / "start.png"
    assert app.main(["--screenshot", str(path), "--size", "1200x800"]) == 0
    image = QImage(str(path))
    # The requested size, or the window's minimum where that is larger.
    assert not image.isNull() and image.width() >= 1200 and image.height() >= 800


def _plot_views(widget) -> list:
    import pyqtgraph as pg

    return widget.findChildren(pg.GraphicsView)


def test_the_start_window_builds_the_plots_of_the_shown_tab_only(qtbot):
    from hrt_gui.gui.main_window import MainWindow
    from hrt_gui.gui.panels.base import Panel

    window = MainWindow()
    window.ask_before_close = False
    qtbot.addWidget(window)
    window.show()
    tab_names = [name for name in app.PANEL_NAMES if name != "parameters"]
    shown = window.current_panel()
    assert isinstance(shown, Panel) and _plot_views(shown)
    assert [n for n in tab_names if window.panels.is_built(n)] == [shown.name]
    # Every panel is named, in tab order, without being built.
    assert list(window.panels) == ["parameters", *tab_names] and len(window.panels) == 6
    assert window.panels.built_panels() == [window.parameters_panel, shown]
    with pytest.raises(KeyError):
        window.panels.is_built("no-such-panel")
    hidden = [i for i in range(window.tabs.count()) if i != window.tabs.currentIndex()]
    assert hidden
    for index in hidden:
        assert _plot_views(window.tabs.widget(index)) == []
    # Showing a tab builds its panel in the same place.
    index = hidden[-1]
    title = window.tabs.tabText(index)
    window.tabs.setCurrentIndex(index)
    panel = window.tabs.currentWidget()
    assert isinstance(panel, Panel) and _plot_views(panel)
    assert window.panels.is_built(panel.name) and window.panels[panel.name] is panel
    assert window.tabs.tabText(index) == title and window.tabs.currentIndex() == index
    # Asking for a panel by name builds it without showing it.
    remaining = [n for n in tab_names if not window.panels.is_built(n)]
    assert remaining
    asked = window.panels[remaining[0]]
    assert window.tabs.indexOf(asked) >= 0 and window.tabs.currentWidget() is panel
    window.close()


def test_a_panel_built_after_the_project_opened_shows_its_records(qtbot, demo_project):
    from hrt_gui.gui.main_window import MainWindow

    window = MainWindow()
    window.ask_before_close = False
    qtbot.addWidget(window)
    window.show()
    window.load_demo(demo_project)
    assert not window.panels.is_built("shut-valve")
    panel = window.panels["shut-valve"]
    expected = len(panel.records())
    assert expected > 0  # the demo has shut-valve records
    assert panel.record_list.count() == expected
    window.cancel_all()
    window.close()


def test_startup_probe_reports_the_first_tick_of_the_shown_window(tmp_path):
    env = {
        **os.environ,
        "PYTHONPATH": str(REPO_ROOT),
        "QT_QPA_PLATFORM": "offscreen",
        "XDG_CONFIG_HOME": str(tmp_path / "config"),
        "XDG_STATE_HOME": str(tmp_path / "state"),
        "XDG_DATA_HOME": str(tmp_path / "data"),
    }
    code = (
        "import time\n"
        "print('started', time.time(), flush=True)\n"
        "from hrt_gui.gui.app import main\n"
        "main(['--startup-probe'])\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    lines = dict(line.split(" ", 1) for line in done.stdout.splitlines())
    started = float(lines["started"])
    reported, visible = lines["interactive_at_unix_s"].split()
    assert visible == "visible=True"
    assert float(reported) > started  # reported after the process began, on one clock
