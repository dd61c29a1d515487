"""The start window: shown at once, with nothing numerical beyond numpy behind it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from PySide6.QtGui import QImage

from hrt_gui.gui import app, crash, demo

REPO_ROOT = Path(__file__).resolve().parents[2]

#: Imports that take seconds and that the start window does not need: the fitters'
#: and the learning methods' scipy modules, python-control (and matplotlib behind it).
DEFERRED = ("scipy.signal", "scipy.optimize", "scipy.stats", "scipy.ndimage", "control")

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
