"""``hrt metrics`` and the CLI's error contract."""

from __future__ import annotations

import json

import numpy as np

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
    assert abs(out["e_max_m_s"] - out["e_mean_m_s"]) < 1e-9
    assert abs(out["e_max_m_s"] - 1.0) < 1e-6
    assert out["n_samples"] == 99
    # No ringing after this break: the loading figure is eq. 35's.
    assert out["to_fracture"]["e_max_m_s"] == out["e_max_m_s"]
    assert main(["metrics", "--record", str(tmp_path / "r.csv"), "--velocity", "4"]) == 0
    assert "to fracture     e_max 1.0000 m/s" in capsys.readouterr().out


def test_bad_file_exits_2_with_one_line(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,drive_V\n0,0\n1,0\n")
    assert main(["metrics", "--record", str(bad), "--velocity", "4"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.csv" in err and "Traceback" not in err
