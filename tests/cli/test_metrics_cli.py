"""``hrt metrics`` and the CLI's error contract."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.io.csv_records import write_record_csv
from hrt_gui.record import Record


def test_metrics_json(tmp_path, capsys) -> None:
    fs = 10_000.0
    t = np.arange(1000) / fs
    position = 5.0 * t
    force = np.where((t > 0.04) & (t < 0.05), 2e4, 0.0)
    write_record_csv(tmp_path / "r.csv", Record(t, np.zeros_like(t), position, force))
    assert main(["metrics", "--record", str(tmp_path / "r.csv"), "--velocity", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # Closed form: position 5 t against a target of 4 m/s is an error of 1 m/s everywhere.
    eq35, test = out["eq35"], out["test"]
    assert abs(eq35["e_max_m_s"] - eq35["e_mean_m_s"]) < 1e-9
    assert abs(eq35["e_max_m_s"] - 1.0) < 1e-6
    assert eq35["n_samples"] == 99
    # No ringing after this break: the test (hit to break) gives eq. 35's figure.
    assert test["e_max_m_s"] == eq35["e_max_m_s"]
    assert out["fracture_s"] == pytest.approx(0.05, abs=2e-4)
    assert main(["metrics", "--record", str(tmp_path / "r.csv"), "--velocity", "4"]) == 0
    text = capsys.readouterr().out.splitlines()
    # The headline first, eq. 35 as written beside it, each named.
    assert text[3].startswith("e_max over the test") and "1.0000 m/s" in text[3]
    assert any(line.startswith("e_max eq. 35 as written") for line in text[4:])


def test_metrics_test_figure_leaves_out_the_ringing_after_the_break(tmp_path, capsys) -> None:
    fs = 10_000.0
    t = np.arange(1000) / fs
    # 4 m/s, a 2 m/s surge 2.5 ms after the break at 50 ms while the load cell rings above 1 kN.
    velocity = np.where(t > 0.0525, 6.0, 4.0)
    position = np.cumsum(velocity) / fs
    force = np.where((t > 0.04) & (t < 0.05), 2e4, 0.0)
    ring = (t >= 0.05) & (t < 0.056)
    force[ring] = 5e3 * np.cos(2 * np.pi * 3e3 * (t[ring] - 0.05)) ** 2 + 1.5e3
    write_record_csv(tmp_path / "r.csv", Record(t, np.zeros_like(t), position, force))
    assert main(["metrics", "--record", str(tmp_path / "r.csv"), "--velocity", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["test"]["e_max_m_s"] < 0.1  # the test tracked its target
    assert out["eq35"]["e_max_m_s"] > 1.5  # eq. 35 counts the surge while the cell rings
    # The 2 m/s step, plus the 500 Hz Butterworth's own overshoot of a step (a few per cent).
    assert out["post_break_overshoot_m_s"] == pytest.approx(2.0, abs=0.2)


def test_bad_file_exits_2_with_one_line(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,drive_V\n0,0\n1,0\n")
    assert main(["metrics", "--record", str(bad), "--velocity", "4"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.csv" in err and "Traceback" not in err
