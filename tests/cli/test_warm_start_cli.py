"""``hrt warm-start``: a checked first drive for a new specimen from a previous drive."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.io.csv_records import read_drive_csv, read_record_csv
from tests.conftest import REPO_ROOT

MODEL = REPO_ROOT / "hrt_gui" / "data" / "demo_model.json"
RECORD = REPO_ROOT / "sample_data" / "table1" / "initial_2.5m_s_50kN.csv"


def _args(tmp_path, *extra: str) -> list[str]:
    # The sample record carries its drive channel, so it serves as the previous drive too.
    return [
        "warm-start", "--model", str(MODEL), "--drive", str(RECORD), "--record", str(RECORD),
        "--velocity", "2.5", "--breaking-force", "70e3", "-o", str(tmp_path / "w.csv"), *extra,
    ]  # fmt: skip


def test_writes_a_drive_that_differs_only_inside_the_window(tmp_path, capsys) -> None:
    assert main(_args(tmp_path)) == 0
    out = capsys.readouterr().out
    assert "safety          safe" in out
    previous = read_record_csv(RECORD).drive()
    new = read_drive_csv(tmp_path / "w.csv")
    assert new.n_samples == previous.n_samples
    changed = np.flatnonzero(new.drive_V != previous.drive_V)
    assert changed.size > 0  # a stronger specimen needs more drive during the test
    # "window          32.200 ms to 57.300 ms": every change lies inside it.
    words = next(line for line in out.splitlines() if line.startswith("window")).split()
    start_s, end_s = float(words[1]) * 1e-3, float(words[4]) * 1e-3
    assert new.time_s[changed[0]] >= start_s - 1e-9
    assert new.time_s[changed[-1]] <= end_s + 1e-9


def test_refuses_to_overwrite_and_bad_force(tmp_path, capsys) -> None:
    assert main(_args(tmp_path)) == 0
    assert main(_args(tmp_path)) == 2
    assert "--force" in capsys.readouterr().err
    assert main(_args(tmp_path, "--force")) == 0
    bad = _args(tmp_path, "--force")
    bad[bad.index("70e3")] = "-5"
    with pytest.raises(SystemExit) as info:  # argparse usage error: one line, status 2
        main(bad)
    assert info.value.code == 2
    assert "--breaking-force: -5 N is outside the allowed range" in capsys.readouterr().err
