"""The bound file of the family and the bound-aware goals of ``hrt bench machines``.

The goal rule (docs/validation.md, "Bounds per machine on the test"): a row whose physical
bound is above two thirds of a goal gets 1.5× its bound as its goal; other rows keep it.
"""

from __future__ import annotations

import json

import pytest

from hrt_gui.errors import InputError
from hrt_gui.experiments.family_bench import METHODS, MachinesConfig, MachinesResult
from hrt_gui.experiments.family_bounds import (
    BOUNDS_FORMAT,
    FamilyBounds,
    load_bounds,
    row_goal,
    shipped_bounds_path,
)
from hrt_gui.experiments.family_tables import (
    NOMINAL_WORST_GOAL_PERCENT,
    goals,
    summary_lines,
)
from hrt_gui.machine import family


def test_a_bound_limited_row_gets_one_and_a_half_times_its_bound() -> None:
    assert row_goal(30.0, 25.0) == pytest.approx(37.5)  # 25 > 20 = 2/3 of 30
    assert row_goal(10.0, 61.0) == pytest.approx(91.5)


def test_a_free_row_keeps_the_goal() -> None:
    assert row_goal(30.0, 20.0) == 30.0  # exactly two thirds: not above
    assert row_goal(30.0, 5.0) == 30.0
    assert row_goal(30.0, None) == 30.0  # no bound known


def _row(machine: str, case: str, k: int, pct: float, method: str = METHODS[0]) -> dict:
    return {
        "machine": machine,
        "held_out": False,
        "case": case,
        "draw": None,
        "method": method,
        "iteration": k,
        "percent_of_initial_test": pct,
        "percent_of_initial_eq35": pct,
        "overshoot_m_s": 0.1,
        "refused": False,
    }


def _bounds(**percent: float) -> FamilyBounds:
    rows = []
    for key, value in percent.items():
        machine, case = key.split("__")
        rows.append({"machine": machine, "case": case, "bound_percent_of_initial_test": value})
    return FamilyBounds(rows, "synthetic", "today", 10)


def _result(figures: dict[str, float]) -> MachinesResult:
    rows = []
    for case, pct in figures.items():
        for method in METHODS:
            rows += [_row("a", case, 0, 100.0, method), _row("a", case, 1, pct, method)]
    return MachinesResult(MachinesConfig(iterations=1), rows, {})


def test_the_worst_case_goal_is_judged_per_row_against_the_adapted_goal() -> None:
    # Row c1 at 35 % with a bound of 25 % (> 20 %): its goal is 37.5 %, met, although 35 %
    # is above the plain 30 %; row c2 at 29 % with a bound of 5 % keeps 30 %, met.
    result = _result({"c1": 35.0, "c2": 29.0})
    bounds = _bounds(a__c1=25.0, a__c2=5.0)
    (worst,) = [g for g in goals(result, bounds=bounds) if g["goal"].startswith("worst case")]
    assert worst["measured"] == 35.0 and worst["limit"] == NOMINAL_WORST_GOAL_PERCENT[0]
    assert worst["margin"] == pytest.approx(29.0 - 30.0)  # c2 is the closest to its goal
    assert worst["met"] is True
    by_case = {j["case"]: j for j in worst["rows"]}
    assert by_case["c1"]["adapted"] and by_case["c1"]["goal"] == pytest.approx(37.5)
    assert not by_case["c2"]["adapted"] and by_case["c2"]["goal"] == 30.0


def test_a_free_row_above_the_goal_fails_however_bound_limited_the_others_are() -> None:
    result = _result({"c1": 35.0, "c2": 31.0})
    bounds = _bounds(a__c1=25.0, a__c2=5.0)
    (worst,) = [g for g in goals(result, bounds=bounds) if g["goal"].startswith("worst case")]
    assert worst["met"] is False
    assert worst["margin"] == pytest.approx(1.0)
    # The median goal is unchanged by the bounds: median 33 % > 20 %.
    (median,) = [g for g in goals(result, bounds=bounds) if g["goal"].startswith("median")]
    assert median["limit"] == 20.0 and median["met"] is False


def test_the_summary_names_the_adapted_rows_with_their_bound(monkeypatch) -> None:
    import hrt_gui.experiments.family_tables as tables

    monkeypatch.setattr(tables, "load_bounds", lambda: _bounds(a__c1=25.0, a__c2=5.0))
    text = summary_lines(_result({"c1": 35.0, "c2": 31.0}))
    assert "row a c1: 35 % (bound 25.0 %, goal 1.5x bound: at most 38 %): met" in text
    assert "rows NOT met with the goal unchanged: a c2 31 %" in text
    assert "worst margin +1 %" in text


def test_without_a_bound_file_the_goals_are_the_plain_ones(monkeypatch) -> None:
    import hrt_gui.experiments.family_tables as tables

    monkeypatch.setattr(tables, "load_bounds", lambda: FamilyBounds())
    (worst,) = [g for g in goals(_result({"c1": 35.0})) if g["goal"].startswith("worst case")]
    assert worst["met"] is False and not any(j["adapted"] for j in worst["rows"])


def test_the_shipped_bound_file_names_every_machine_and_case_of_the_family() -> None:
    bounds = load_bounds(shipped_bounds_path())
    expected = {(m.name, c.name) for m in family.members() for c in m.cases}
    found = [(r["machine"], r["case"]) for r in bounds.rows]
    assert len(found) == len(set(found)), "a machine × case appears twice"
    assert set(found) == expected
    assert bounds.command and bounds.date and bounds.budget_shots > 0


def test_every_shipped_bound_is_a_safe_drive_no_worse_than_the_initial_run() -> None:
    # The initial drive is one of the search's starts, so its best shot is at most the
    # initial run's e_max (and the start's); every drive it reports passed the safety check.
    rows = load_bounds(shipped_bounds_path()).rows
    assert rows
    for r in rows:
        where = f"{r['machine']} {r['case']}"
        assert r["safety_ok"], where
        assert r["shots"] >= r["budget_shots"], where
        assert 0.0 < r["bound_percent_of_initial_test"] <= 100.0, where
        assert r["bound_percent_of_initial_test"] <= r["start_percent_of_initial_test"], where
        ratio = r["bound_e_max_test_m_s"] / r["initial_e_max_test_m_s"]
        assert 100.0 * ratio == pytest.approx(r["bound_percent_of_initial_test"]), where


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ("{not json", "cannot read the bound file"),
        (json.dumps({"format": "other", "rows": []}), "not a bound file"),
        (json.dumps({"format": BOUNDS_FORMAT, "rows": [{"machine": "a"}]}), "row 0"),
    ],
)
def test_a_bad_bound_file_is_one_clear_error(tmp_path, content, needle) -> None:
    path = tmp_path / "bounds.json"
    path.write_text(content)
    with pytest.raises(InputError, match=needle) as info:
        load_bounds(path)
    assert str(path) in str(info.value)
