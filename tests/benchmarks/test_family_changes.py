"""How the model foresaw each update's velocity change (benchmarks/bench_family_changes.py)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.bench_family_changes import main, report_lines, run
from hrt_gui.experiments.family_bench import MachinesConfig, rows_where, run_machines
from hrt_gui.learning.settings import DEFAULT_METHOD


@pytest.fixture(scope="module")
def rows():
    return run(("compact25",), seed=0)


def test_the_series_is_the_benchs_and_the_long_tests_are_rated(rows) -> None:
    """Reference: hrt bench machines' own rows of the same machine (run_machines)."""
    bench = run_machines(MachinesConfig(machines=("compact25",), iterations=3, jobs=1)).rows
    for row in rows:
        same = rows_where(bench, case=row["case"], method=DEFAULT_METHOD)
        expected = [r["percent_of_initial_test"] for r in same if r["iteration"] > 0]
        assert row["percent_of_initial"] == pytest.approx(expected)
        rated = [a for a in row["agreements"] if a is not None and np.isfinite(a.relative_residual)]
        if row["case"].endswith("long"):
            assert len(rated) == 3  # 5–25 ms tests: every update is rated
            assert all(a.relative_residual >= 0.0 and a.samples >= 10 for a in rated)


def test_report_and_command_line(rows, capsys) -> None:
    lines = report_lines(rows)
    assert lines[2].startswith("| machine | case | update 1")
    assert any(line.startswith("update 1: relative residual median") for line in lines)
    with pytest.raises(SystemExit):
        main(["--machines", "nosuch"])
    assert "unknown machine 'nosuch'" in capsys.readouterr().err
