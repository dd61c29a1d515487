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


def test_a_screenshot_that_cannot_be_written_says_where(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)
    monkeypatch.setattr(crash, "interactive", True)
    # One panel goes to a file; a folder cannot take it.
    assert app.main(["--demo", "--screenshot", str(tmp_path), "--panel", "shut-valve"]) == 1
    err = capsys.readouterr().err
    assert str(tmp_path) in err and "could not be written" in err and "folder" in err


def test_demo_without_sample_data_simulates_every_step():
    from hrt_gui.gui.demo import build_demo

    demo = build_demo(prefer_sample_data=False)
    roles = [role for role, _record in demo.records.values()]
    # standard_identification_set: 16 calibration runs, 1 shut-valve, 3 square waves and
    # the four Table 1 initial runs (hrt_gui.machine.procedures).
    assert roles.count("shut_valve") == 1
    assert roles.count("specimen") == 4
    assert roles.count("square_wave") >= 2 and roles.count("calibration") >= 4
    assert all("/" not in name for name in demo.records)
    assert demo.model is not None and demo.source.startswith("simulated")


def test_roles_of_sample_files(tmp_path):
    from pathlib import Path

    from hrt_gui.gui.demo import role_of

    assert role_of(Path("identification/shut_valve.csv")) == "shut_valve"
    assert role_of(Path("square_wave/square_wave_00_+1.00m_s.csv")) == "square_wave"
    assert role_of(Path("calibration/calibration_03_-0.500V.csv")) == "calibration"
    assert role_of(Path("specimen/initial_2.5m_s_50kN.csv")) == "specimen"
