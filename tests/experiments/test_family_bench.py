"""``hrt bench machines``: the harness on two machines, one case, one iteration.

compact25 (a development machine) and medium50 (held out, ``hrt_gui/machine/data``) in
their ``45%-short`` case: the JSON row structure, the held-out marking, every figure
against an independent recomputation with :func:`~hrt_gui.signals.metrics.trial_errors`
from the records themselves, ``jobs=1`` against ``jobs=2``, and the summary and goals
on rows made up here.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hrt_gui.cli import main
from hrt_gui.errors import Cancelled
from hrt_gui.experiments.family_bench import (
    METHODS,
    CaseTask,
    MachinesConfig,
    MachinesResult,
    case_rig,
    run_case,
    run_machines,
)
from hrt_gui.experiments.family_tables import (
    goals,
    result_json,
    summary,
    summary_lines,
    text_tables,
)
from hrt_gui.machine import family
from hrt_gui.signals.filters import velocity_from_position
from hrt_gui.signals.metrics import trial_errors
from hrt_gui.tasks import CancelToken

MACHINES = ("compact25", "medium50")
CASE = "45%-short"
ROW_KEYS = {
    "machine",
    "held_out",
    "case",
    "velocity_m_s",
    "breaking_force_N",
    "draw",
    "method",
    "iteration",
    "e_max_test_m_s",
    "e_mean_test_m_s",
    "e_max_eq35_m_s",
    "e_mean_eq35_m_s",
    "overshoot_m_s",
    "refused",
    "refusal",
    "percent_of_initial_test",
    "percent_of_initial_eq35",
    "e_mean_percent_of_initial_test",
    "e_mean_percent_of_initial_eq35",
}


@pytest.fixture(scope="module")
def pooled() -> MachinesResult:
    config = MachinesConfig(machines=MACHINES, cases=(CASE,), iterations=1, jobs=2)
    return run_machines(config)


def test_one_json_row_per_machine_case_method_iteration(pooled: MachinesResult) -> None:
    data = json.loads(json.dumps(result_json(pooled), allow_nan=False))
    rows = data["rows"]
    assert len(rows) == len(MACHINES) * 1 * len(METHODS) * 2
    keys = {(r["machine"], r["case"], r["method"], r["iteration"]) for r in rows}
    assert len(keys) == len(rows)
    for row in rows:
        assert set(row) == ROW_KEYS
        assert row["case"] == CASE and row["draw"] is None
        assert row["refused"] is (row["refusal"] is not None)
        for key in ("e_max_test_m_s", "e_mean_test_m_s", "e_max_eq35_m_s", "e_mean_eq35_m_s"):
            assert math.isfinite(row[key]) and row[key] > 0
        assert row["e_mean_test_m_s"] <= row["e_max_test_m_s"]
    assert set(data["models"]) == set(MACHINES)
    assert data["summary"]["scenario"] == "nominal"


def test_held_out_machines_are_marked(pooled: MachinesResult) -> None:
    held = {m.name: m.held_out for m in family.members()}
    assert held["compact25"] is False and held["medium50"] is True  # the shipped catalogue
    for row in pooled.rows:
        assert row["held_out"] is held[row["machine"]]
    text = text_tables(pooled)
    assert "medium50 (held out)" in text and "compact25 (held out)" not in text
    # The held-out block comes after the development machines.
    assert text.index("held-out machines") > text.index("| compact25 |")


def test_figures_equal_trial_errors_of_the_records(pooled: MachinesResult) -> None:
    name = "medium50"
    index = [m.name for m in family.members()].index(name)
    case_index, case = next(
        (i, c) for i, c in enumerate(family.member(name).cases) if c.name == CASE
    )
    task = CaseTask(
        name, index, True, case, case_index, None, pooled.identified[name], pooled.config
    )
    records, drives = {}, {}
    rows = run_case(
        task,
        on_shot=lambda method, k, record: records.update({(method, k): record}),
        on_drive=lambda method, k, drive: drives.update({(method, k): drive}),
    )
    # In this process with the same seeds, the same rows as in the worker pool.
    assert rows == [r for r in pooled.rows if r["machine"] == name]
    # The drives handed out are the ones played: the case's rig replays each to its record.
    rig = case_rig(task)
    assert set(drives) == set(records)
    for (method, k), drive in drives.items():
        replay = rig.shot(drive, k)
        np.testing.assert_array_equal(replay.position_m, records[(method, k)].position_m)
    assert np.array_equal(drives[(METHODS[0], 0)].drive_V, rig.initial_drive.drive_V)
    assert not np.array_equal(drives[(METHODS[0], 1)].drive_V, rig.initial_drive.drive_V)
    for row in rows:
        record = records[(row["method"], row["iteration"])]
        velocity = velocity_from_position(record.position_m, record.sample_rate_Hz, 500.0)
        expected = trial_errors(record.time_s, velocity, case.velocity_m_s, record.force_N)
        assert row["e_max_test_m_s"] == pytest.approx(expected.hit_to_break.e_max_m_s, rel=1e-12)
        assert row["e_mean_test_m_s"] == pytest.approx(expected.hit_to_break.e_mean_m_s, rel=1e-12)
        assert row["e_max_eq35_m_s"] == pytest.approx(expected.eq35.e_max_m_s, rel=1e-12)
        assert row["e_mean_eq35_m_s"] == pytest.approx(expected.eq35.e_mean_m_s, rel=1e-12)
        assert row["overshoot_m_s"] == pytest.approx(
            expected.post_break_overshoot_m_s, rel=1e-12, nan_ok=True
        )
    initial = {r["method"]: r for r in rows if r["iteration"] == 0}
    for row in rows:
        first = initial[row["method"]]
        assert row["percent_of_initial_test"] == pytest.approx(
            100 * row["e_max_test_m_s"] / first["e_max_test_m_s"]
        )
        assert row["percent_of_initial_eq35"] == pytest.approx(
            100 * row["e_max_eq35_m_s"] / first["e_max_eq35_m_s"]
        )


def test_one_and_two_jobs_give_identical_rows(pooled: MachinesResult) -> None:
    config = MachinesConfig(machines=MACHINES, cases=(CASE,), iterations=1, jobs=1)
    serial = run_machines(config)
    assert serial.models == pooled.models
    assert json.dumps(serial.to_json()["rows"]) == json.dumps(pooled.to_json()["rows"])


def test_scatter_draws_a_new_specimen_every_shot(pooled: MachinesResult) -> None:
    config = MachinesConfig(machines=("compact25",), cases=(CASE,), iterations=1, scatter=2, jobs=1)
    reports: list[tuple[float, str]] = []
    result = run_machines(
        config,
        models={"compact25": pooled.identified["compact25"]},
        progress=lambda fraction, message: reports.append((fraction, message)),
    )
    fractions = [f for f, _ in reports]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    assert "draw 2" in reports[-1][1] or "draw 2" in reports[-2][1]
    assert {r["draw"] for r in result.rows} == {0, 1}
    initial = [r["e_max_test_m_s"] for r in result.rows if r["iteration"] == 0]
    assert len(set(initial)) == 2  # the two draws' initial runs differ
    figures = summary(result)["methods"][METHODS[0]]["all"]
    worst_per_draw = [
        max(
            r["percent_of_initial_test"]
            for r in result.rows
            if r["draw"] == d and r["method"] == METHODS[0] and r["iteration"] == 1
        )
        for d in (0, 1)
    ]
    assert figures["median_over_draws_of_worst_test"] == [pytest.approx(np.median(worst_per_draw))]
    assert "median over 2 draws" in text_tables(result)


def test_a_cancelled_run_stops_before_any_work() -> None:
    cancel = CancelToken()
    cancel.cancel()
    with pytest.raises(Cancelled):
        run_machines(MachinesConfig(machines=("compact25",), jobs=1), cancel=cancel)


def _row(machine: str, held: bool, case: str, method: str, k: int, pct: float, refused=False):
    return {
        "machine": machine,
        "held_out": held,
        "case": case,
        "draw": None,
        "method": method,
        "iteration": k,
        "percent_of_initial_test": pct,
        "percent_of_initial_eq35": 2 * pct,
        "overshoot_m_s": pct / 100.0 if k else math.nan,
        "refused": refused,
    }


def test_summary_and_goals_of_made_up_rows() -> None:
    method = METHODS[0]
    rows = []
    # Development machine "a": two cases at 20 % and 40 % after iteration 1; held-out "b"
    # one case at 10 % with a refused drive.
    for case, pct in (("c1", 20.0), ("c2", 40.0)):
        rows += [_row("a", False, case, method, 0, 100.0), _row("a", False, case, method, 1, pct)]
    rows += [_row("b", True, "c1", method, 0, 100.0), _row("b", True, "c1", method, 1, 10.0, True)]
    for r in list(rows):
        rows.append({**r, "method": METHODS[1]})
    result = MachinesResult(MachinesConfig(iterations=1), rows, {})
    figures = summary(result)["methods"][method]
    assert figures["all"]["worst_test"] == [40.0]
    assert figures["all"]["median_test"] == [20.0]
    assert figures["all"]["worst_eq35"] == [80.0]
    assert figures["development"]["median_test"] == [30.0]
    assert figures["held_out"]["refused"] == 1
    assert figures["development"]["worst_overshoot_m_s"] == [0.4]
    met = {(g["group"], g["goal"]): g["met"] for g in goals(result)}
    assert met[("development", "worst case after iteration 1")] is False  # 40 > 30
    assert met[("development", "median after iteration 1")] is False  # 30 > 20
    assert met[("held_out", "worst case after iteration 1")] is True
    assert met[("held_out", "refused drives")] is False


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--machines", "nope"], "no shipped machine 'nope'"),
        (["--cases", "50%-odd"], "no specimen case '50%-odd'"),
        (["--jobs", "0"], "--jobs must be at least 1"),
        (["--scatter", "0"], "--scatter must be at least 1"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(argv, needle, capsys) -> None:
    try:
        code = main(["bench", "machines", "--quiet", *argv])
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_scatter_goal_counts_worse_shots_after_the_first_only() -> None:
    """A first shot worse than the initial run is allowed; a later one misses the goal."""
    method = METHODS[0]

    def draw_rows(draw: int, percents: list[float]) -> list[dict]:
        return [
            {**_row("a", False, "c1", m, k, pct), "draw": draw}
            for m in METHODS
            for k, pct in enumerate([100.0, *percents])
        ]

    config = MachinesConfig(iterations=2, scatter=2)
    first_only = MachinesResult(config, draw_rows(0, [130.0, 20.0]) + draw_rows(1, [20, 10]), {})
    later = MachinesResult(config, draw_rows(0, [30.0, 101.0]) + draw_rows(1, [20, 10]), {})
    name = "shots after the first worse than the initial run"
    for result, worse, met in ((first_only, 0, True), (later, 1, False)):
        figures = summary(result)["methods"][method]["development"]
        assert figures["worse_than_initial_after_first"] == worse
        assert figures["shots_after_first"] == 2
        goal = {g["goal"]: g for g in goals(result) if g["group"] == "development"}[name]
        assert (goal["measured"], goal["met"]) == (worse, met)
    assert f"goal (development) {name}: 1 (at most 0): NOT met" in summary_lines(later)
    nominal = MachinesResult(MachinesConfig(iterations=2), draw_rows(0, [30.0, 101.0]), {})
    assert name not in {g["goal"] for g in goals(nominal)}
