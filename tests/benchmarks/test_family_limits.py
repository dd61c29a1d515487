"""The family bound search: the bench's own initial run, safe shots, the shared rounds."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.bench_family_limits import _model, main, search_case
from benchmarks.bench_limits import direct_search
from hrt_gui.experiments.family_bench import (
    METHOD_LABELS,
    MachinesConfig,
    rows_where,
    run_machines,
)
from hrt_gui.learning.settings import DEFAULT_METHOD


def test_direct_search_lowers_the_maximum_of_a_linear_black_box() -> None:
    # A made-up plant: the "velocity" is the drive smoothed by a 5-sample moving average;
    # the target 1 V everywhere in the counted span. A drive that tracks it exists, so the
    # search must move far below the start's error of 1.
    time_s = np.arange(400) * 1e-4
    counted = (time_s > 0.012) & (time_s < 0.028)
    shots = 0

    def shoot(drive_V):
        nonlocal shots
        shots += 1
        response = np.convolve(drive_V, np.ones(5) / 5, mode="same")
        error = response - 1.0
        return error, counted.astype(float), float(np.abs(error[counted]).max())

    budget = 400
    drive, best = direct_search(
        shoot,
        lambda d: np.clip(d, -10.0, 10.0),
        lambda: shots,
        time_s,
        np.zeros(time_s.size),
        (0.01, 0.03),
        1.0,
        (10.0, 1.0),
        budget,
        round_shots=200,
    )
    assert best < 0.3
    assert shots >= budget
    assert np.all(np.abs(drive) <= 10.0)


def test_the_bound_search_starts_from_the_family_bench_initial_run() -> None:
    machine, case = "compact25", "45%-short"
    model = _model(machine, 0)
    bench = run_machines(
        MachinesConfig(machines=(machine,), cases=(case,), iterations=1, jobs=1),
        models={machine: model},
    )
    (initial,) = rows_where(bench.rows, method=DEFAULT_METHOD, iteration=0)
    row = search_case((machine, case, 40, 0, "best"))
    # Same model, drive, specimen and shot seed: the very same initial run.
    assert row["initial_e_max_test_m_s"] == pytest.approx(initial["e_max_test_m_s"], rel=1e-12)
    assert row["initial_e_max_eq35_m_s"] == pytest.approx(initial["e_max_eq35_m_s"], rel=1e-12)
    assert row["bound_e_max_test_m_s"] <= row["initial_e_max_test_m_s"]
    assert row["safety_ok"] and row["shots"] >= 40
    # The search starts from the best of the initial drive and both methods' drives.
    starts = {"initial drive"} | {
        f"{label} iteration {k}" for label in METHOD_LABELS.values() for k in (1, 2, 3)
    }
    assert row["start"] in starts
    assert row["bound_percent_of_initial_test"] <= row["start_percent_of_initial_test"]
    start, end = row["window_s"]
    assert start < 0.042 < end  # the profiling window holds the hit of the initial run


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--budget", "1"], "the shot budget must be at least 2"),
        (["--jobs", "0"], "jobs must be at least 1"),
        (["--machines", "nope"], "no shipped machine 'nope'"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(argv, needle, capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_a_longer_search_of_some_rows_replaces_only_those_rows() -> None:
    from benchmarks.bench_family_limits import merged
    from hrt_gui.experiments.family_bounds import FamilyBounds

    old = FamilyBounds(
        [
            {"machine": "a", "case": "c1", "bound_percent_of_initial_test": 50.0},
            {"machine": "a", "case": "c2", "bound_percent_of_initial_test": 5.0},
        ],
        "first",
        "d1",
        100,
    )
    new = {
        "format": "f",
        "command": "second",
        "date": "d2",
        "budget_shots": 300,
        "rows": [{"machine": "a", "case": "c1", "bound_percent_of_initial_test": 40.0}],
    }
    out = merged(old, new)
    assert [r["bound_percent_of_initial_test"] for r in out["rows"]] == [40.0, 5.0]
    assert out["command"] == "first && second" and out["budget_shots"] == 100


def test_the_lower_bound_of_two_searches_wins_per_row() -> None:
    from benchmarks.bench_family_limits import best_of
    from hrt_gui.experiments.family_bounds import FamilyBounds

    def row(case: str, pct: float, start: str) -> dict:
        return {
            "machine": "a",
            "case": case,
            "bound_percent_of_initial_test": pct,
            "half_budget_percent_of_initial_test": pct + 1.0,
            "shots": 10,
            "start_mode": start,
        }

    first = FamilyBounds([row("c1", 5.0, "initial"), row("c2", 50.0, "initial")], "A", "d1", 10)
    second = FamilyBounds([row("c1", 15.0, "best"), row("c2", 9.0, "best")], "B", "d2", 10)
    out = best_of(first, second)
    assert [r["bound_percent_of_initial_test"] for r in out["rows"]] == [5.0, 9.0]
    assert [r["start_mode"] for r in out["rows"]] == ["initial", "best"]
    assert [s["bound_percent_of_initial_test"] for s in out["rows"][1]["searches"]] == [50.0, 9.0]
    assert out["command"] == "A && B"


def test_a_search_from_the_constant_drive_alone_starts_at_the_initial_run() -> None:
    row = search_case(("compact25", "45%-short", 10, 0, "initial"))
    assert row["start"] == "initial drive"
    assert row["start_percent_of_initial_test"] == pytest.approx(100.0)
    assert row["bound_percent_of_initial_test"] <= 100.0
