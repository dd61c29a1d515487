"""The scatter-robust bound per machine × case and the scatter goals judged against it.

The rule (docs/validation.md, "Bounds per machine on the test"): where a row's
scatter-robust bound is above two thirds of a scatter goal, that row's goal is 1.25× the
bound; the goal of the median over draws of the worst case is judged per draw on the
largest excess of a row over its goal.
"""

from __future__ import annotations

import json

import pytest

from hrt_gui.errors import InputError
from hrt_gui.experiments.family_bench import METHODS, MachinesConfig, MachinesResult
from hrt_gui.experiments.family_bounds import (
    BOUNDS_FORMAT,
    BOUNDS_FORMAT_NOMINAL,
    SCATTER_BOUND_GOAL_FACTOR,
    SCATTER_BOUND_KEY,
    SCATTER_FIELDS,
    FamilyBounds,
    load_bounds,
    row_goal,
    shipped_bounds_path,
)
from hrt_gui.experiments.family_tables import SCATTER_GOAL_PERCENT, goals, summary_lines

SCATTER_GOAL = "median over draws of the worst case after iteration 1"


def _scatter(percent: float) -> dict:
    return {
        "percent_of_initial_test": percent,
        "worst_draw_percent_of_initial_test": percent + 5.0,
        "held_out_draws": [0, 1, 2, 3, 4],
        "training_draws": [500],
        "budget_shots": 10,
        "command": "synthetic",
        "date": "today",
    }


def _bounds(**scatter: float) -> FamilyBounds:
    rows = []
    for key, value in scatter.items():
        machine, case = key.split("__")
        rows.append(
            {
                "machine": machine,
                "case": case,
                # The nominal bound is low everywhere: only the scatter bound may adapt.
                "bound_percent_of_initial_test": 1.0,
                SCATTER_BOUND_KEY: _scatter(value),
            }
        )
    return FamilyBounds(rows, "synthetic", "today", 10)


def _result(figures: dict[str, list[float]]) -> MachinesResult:
    """Scatter rows of machine ``a``: per case its figure after iteration 1 in each draw."""
    rows = []
    for case, per_draw in figures.items():
        for draw, pct in enumerate(per_draw):
            for method in METHODS:
                for k, value in ((0, 100.0), (1, pct)):
                    rows.append(
                        {
                            "machine": "a",
                            "held_out": False,
                            "case": case,
                            "draw": draw,
                            "method": method,
                            "iteration": k,
                            "percent_of_initial_test": value,
                            "percent_of_initial_eq35": value,
                            "overshoot_m_s": 0.1,
                            "refused": False,
                        }
                    )
    n_draws = len(next(iter(figures.values())))
    return MachinesResult(MachinesConfig(iterations=1, scatter=n_draws), rows, {})


def _scatter_goal(result: MachinesResult, bounds: FamilyBounds) -> dict:
    (goal,) = [g for g in goals(result, bounds=bounds) if g["goal"] == SCATTER_GOAL]
    return goal


def test_a_scatter_bound_limited_row_gets_one_and_a_quarter_times_its_bound() -> None:
    assert SCATTER_BOUND_GOAL_FACTOR == 1.25
    # 36 > 26.7 = 2/3 of 40: goal 1.25 × 36 = 45 %; 20 < 26.7 keeps 40 %.
    assert row_goal(40.0, 36.0, SCATTER_BOUND_GOAL_FACTOR) == pytest.approx(45.0)
    assert row_goal(40.0, 20.0, SCATTER_BOUND_GOAL_FACTOR) == 40.0


def test_a_scatter_bound_just_above_two_thirds_of_the_goal_keeps_the_goal() -> None:
    # 28 > 26.7 = 2/3 of 40, but 1.25 × 28 = 35 < 40: the goal is not made stricter.
    assert row_goal(40.0, 28.0, SCATTER_BOUND_GOAL_FACTOR) == 40.0
    assert row_goal(40.0, 32.0, SCATTER_BOUND_GOAL_FACTOR) == 40.0  # 4/5 of 40: 1.25× is 40
    assert row_goal(40.0, 33.0, SCATTER_BOUND_GOAL_FACTOR) == pytest.approx(41.25)


def test_the_scatter_goal_is_judged_per_row_against_the_scatter_bound() -> None:
    # c1 limited (scatter bound 36 %: goal 45 %), c2 free (goal 40 %). Per draw the largest
    # excess: draw 0 max(44-45, 30-40) = -1, draw 1 max(46-45, 20-40) = +1, draw 2
    # max(42-45, 35-40) = -3; median -1: met, although the plain figure, the median of the
    # worst cases 44/46/42, is 44 % > 40 %.
    result = _result({"c1": [44.0, 46.0, 42.0], "c2": [30.0, 20.0, 35.0]})
    goal = _scatter_goal(result, _bounds(a__c1=36.0, a__c2=10.0))
    assert goal["measured"] == pytest.approx(44.0)
    assert goal["limit"] == SCATTER_GOAL_PERCENT[0]
    assert goal["margin"] == pytest.approx(-1.0)
    assert goal["met"] is True
    by_case = {j["case"]: j for j in goal["rows"]}
    assert by_case["c1"]["adapted"] and by_case["c1"]["goal"] == pytest.approx(45.0)
    assert by_case["c1"]["figure"] == pytest.approx(44.0)  # its median over the draws
    assert not by_case["c2"]["adapted"] and by_case["c2"]["goal"] == 40.0


def test_a_free_row_above_the_scatter_goal_fails_whatever_the_other_bounds() -> None:
    # c2 free and at 41-43 % in every draw: its excess (+1..+3) rules every draw.
    result = _result({"c1": [44.0, 46.0, 42.0], "c2": [41.0, 43.0, 42.0]})
    goal = _scatter_goal(result, _bounds(a__c1=36.0, a__c2=10.0))
    assert goal["margin"] == pytest.approx(2.0)
    assert goal["met"] is False


def test_without_scatter_bounds_the_scatter_goal_is_the_plain_one() -> None:
    result = _result({"c1": [44.0, 46.0, 42.0], "c2": [30.0, 20.0, 35.0]})
    plain = FamilyBounds(
        [{"machine": "a", "case": "c1", "bound_percent_of_initial_test": 60.0}], "", "", 0
    )
    goal = _scatter_goal(result, plain)
    # The nominal bound (60 %) does not adapt a scatter goal: the margin is 44 - 40.
    assert not any(j["adapted"] for j in goal["rows"])
    assert goal["margin"] == pytest.approx(4.0) and goal["met"] is False


def test_the_scatter_summary_names_the_adapted_rows_with_their_bound(monkeypatch) -> None:
    import hrt_gui.experiments.family_tables as tables

    monkeypatch.setattr(tables, "load_bounds", lambda: _bounds(a__c1=36.0, a__c2=10.0))
    text = summary_lines(_result({"c1": [44.0, 46.0, 42.0], "c2": [30.0, 20.0, 35.0]}))
    assert (
        "row a c1: 44 % (scatter-robust bound 36.0 %, goal 1.25x bound: at most 45 %): met" in text
    )
    assert "worst margin -1 %" in text


def _file(tmp_path, fmt: str, rows: list[dict]):
    path = tmp_path / "bounds.json"
    path.write_text(json.dumps({"format": fmt, "rows": rows}))
    return path


def _nominal_row() -> dict:
    row = {"machine": "a", "case": "c1", "bound_percent_of_initial_test": 20.0}
    row.update(
        initial_e_max_test_m_s=1.0, bound_e_max_test_m_s=0.2, bound_e_max_eq35_m_s=0.5, shots=1
    )
    return {**row, "budget_shots": 1}


def test_a_file_of_the_scatter_format_needs_the_scatter_bound_in_every_row(tmp_path) -> None:
    path = _file(tmp_path, BOUNDS_FORMAT, [_nominal_row()])
    with pytest.raises(InputError, match=f"missing field '{SCATTER_BOUND_KEY}'") as info:
        load_bounds(path)
    assert str(path) in str(info.value) and "row 0" in str(info.value)
    # The nominal format may lack it.
    assert load_bounds(_file(tmp_path, BOUNDS_FORMAT_NOMINAL, [_nominal_row()])).rows


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"percent_of_initial_test": float("nan")}, "not a finite percentage"),
        ({"worst_draw_percent_of_initial_test": -1.0}, "not a finite percentage"),
        ({"percent_of_initial_test": "12"}, "not a finite percentage"),
    ],
)
def test_a_bad_scatter_bound_is_one_clear_error(tmp_path, change, needle) -> None:
    row = {**_nominal_row(), SCATTER_BOUND_KEY: {**_scatter(20.0), **change}}
    path = _file(tmp_path, BOUNDS_FORMAT, [row])
    with pytest.raises(InputError, match=needle) as info:
        load_bounds(path)
    assert SCATTER_BOUND_KEY in str(info.value)


def test_a_scatter_bound_without_its_draws_is_one_clear_error(tmp_path) -> None:
    scatter = _scatter(20.0)
    del scatter["held_out_draws"]
    path = _file(tmp_path, BOUNDS_FORMAT, [{**_nominal_row(), SCATTER_BOUND_KEY: scatter}])
    with pytest.raises(InputError, match="missing field 'held_out_draws'"):
        load_bounds(path)


def test_every_shipped_row_has_its_scatter_bound_on_held_out_draws() -> None:
    bounds = load_bounds(shipped_bounds_path())
    assert bounds.rows
    for r in bounds.rows:
        where = f"{r['machine']} {r['case']}"
        scatter = r.get(SCATTER_BOUND_KEY)
        assert scatter is not None, where
        assert set(SCATTER_FIELDS) <= set(scatter), where
        # Judged on at least 5 draws, none of them a training draw.
        assert len(scatter["held_out_draws"]) >= 5, where
        assert not set(scatter["held_out_draws"]) & set(scatter["training_draws"]), where
        held = scatter["held_out_percent_of_initial_test"]
        assert len(held) == len(scatter["held_out_draws"]), where
        assert scatter["worst_draw_percent_of_initial_test"] == pytest.approx(max(held)), where
        assert min(held) <= scatter["percent_of_initial_test"] <= max(held), where
        assert scatter["safety_ok"], where
        assert scatter["command"] and scatter["date"], where
