"""The ``hrt-gui`` command: options, and the offscreen screenshot mode."""

from __future__ import annotations

import sys

import pytest
from PySide6.QtGui import QImage

from hrt_gui.gui import app, crash


def test_parser_knows_the_panels():
    args = app.build_parser().parse_args(["--demo", "--screenshot", "x.png", "--panel", "c1"])
    assert args.demo and args.panel == "c1" and str(args.screenshot) == "x.png"
    with pytest.raises(SystemExit):
        app.build_parser().parse_args(["--panel", "nonsense"])


def test_screenshot_of_one_panel(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)
    monkeypatch.setattr(crash, "interactive", True)
    path = tmp_path / "shut.png"
    assert app.main(["--demo", "--screenshot", str(path), "--panel", "shut-valve"]) == 0
    image = QImage(str(path))
    assert not image.isNull() and image.width() > 400 and image.height() > 300
