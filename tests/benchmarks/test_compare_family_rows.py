"""``python -m benchmarks.compare_family_rows``: a change carried by one machine shows as such.

Made-up rows of two development machines and one held-out one, two cases each; the
reference figures are the closed-form means, medians and maxima of those rows.
"""

from __future__ import annotations

import json

import pytest

from benchmarks import compare_family_rows as cfr


def _rows(figures: dict[tuple[str, str], list[float]], held_out: set[str]) -> list[dict]:
    rows = []
    for (machine, case), values in figures.items():
        for iteration, value in enumerate([100.0, *values]):
            for method in ("model-based", "linear_c1_1"):
                rows.append(
                    {
                        "machine": machine,
                        "case": case,
                        "method": method,
                        "iteration": iteration,
                        "draw": None,
                        "held_out": machine in held_out,
                        "percent_of_initial_test": value if method == "model-based" else 50.0,
                    }
                )
    return rows


BEFORE = {("a", "x"): [40.0, 20.0], ("a", "y"): [30.0, 10.0], ("b", "x"): [60.0, 50.0],
          ("b", "y"): [20.0, 10.0], ("h", "x"): [50.0, 30.0], ("h", "y"): [10.0, 10.0]}  # fmt: skip
#: Only machine "b" gains: its "x" case 50 → 10 % after iteration 2.
AFTER = {**BEFORE, ("b", "x"): [60.0, 10.0]}


def test_the_sets_and_each_development_machine_left_out() -> None:
    lines = cfr.compare(_rows(BEFORE, {"h"}), _rows(AFTER, {"h"}))
    # Development rows after iteration 2: 20, 10, 50, 10 → 20, 10, 10, 10.
    development = "37.5/22.5, 35.0/15.0, 60/50 → 37.5/12.5, 35.0/10.0, 60/20"
    assert f"development (2 machines): {development}" in lines
    held_out = "30.0/20.0, 30.0/20.0, 50/30 → 30.0/20.0, 30.0/20.0, 50/30"
    assert f"held out (1 machine): {held_out}" in lines
    # Without "b" nothing changes: the gain is one machine's.
    assert "  without b: 35.0/15.0, 35.0/15.0, 40/20 → 35.0/15.0, 35.0/15.0, 40/20" in lines
    assert lines[-2:] == [
        "rows that moved by more than 3 points: 1",
        "  b x iteration 2: 50.0 → 10.0 %",
    ]


def test_scatter_rows_are_read_as_the_median_over_draws() -> None:
    rows = []
    for draw, value in enumerate([10.0, 30.0, 20.0]):
        row = {"machine": "a", "case": "x", "method": "model-based", "iteration": 1}
        rows.append({**row, "draw": draw, "held_out": False, "percent_of_initial_test": value})
    assert cfr.figures(rows) == {("a", "x", 1): 20.0}


def test_files_with_other_rows_or_no_rows_are_refused(tmp_path, capsys) -> None:
    before, after, broken = tmp_path / "before.json", tmp_path / "after.json", tmp_path / "b.json"
    before.write_text(json.dumps({"rows": _rows(BEFORE, {"h"})}))
    after.write_text(json.dumps({"rows": _rows({("a", "x"): [1.0, 1.0]}, set())}))
    broken.write_text("{")
    assert cfr.main([str(before), str(after)]) == 2
    assert "different rows" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        cfr.main([str(before), str(broken)])
    assert exit_info.value.code == 2
    assert "not a saved hrt bench machines file" in capsys.readouterr().err
    assert cfr.main([str(before), str(before)]) == 0


def test_scatter_files_get_the_median_over_draws_of_the_worst_case() -> None:
    """The scatter goal's figure: per draw the worst row, then the median over the draws."""
    rows = []
    # Three draws, two cases: worst per draw 30, 50, 20 → median 30.
    for draw, values in enumerate([(10.0, 30.0), (50.0, 5.0), (20.0, 15.0)]):
        for case, value in zip(("x", "y"), values, strict=True):
            row = {"machine": "a", "case": case, "method": "model-based", "iteration": 1}
            rows.append({**row, "draw": draw, "held_out": False, "percent_of_initial_test": value})
    assert cfr.median_of_worst(rows, {"a"}) == [30.0]
    assert cfr.median_of_worst(_rows(BEFORE, {"h"}), {"a", "b"}) == []  # nominal rows: none
    lines = cfr.compare(rows, rows)
    assert "  median over the draws of the worst case: 30 → 30" in lines
