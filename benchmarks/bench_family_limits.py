"""The physical bound of every machine × case of the family on the error over the test.

``hrt bench machines`` (:mod:`hrt_gui.experiments.family_bench`) judges the learning methods
on the eight shipped machines × four specimen cases by e_max over the test itself (hit to
break, :func:`hrt_gui.signals.metrics.trial_errors`). Near the machine's stall force the
orifice law (eq. 3) leaves little flow, and it may be that *no* feed-forward drive within
the drive's limits tracks the target: a goal there measures the plant, not the method.
This search asks, per machine and case, what the best drive found by direct search
reaches, with many shots on the same specimen:

* **Start**: the family bench's own initial run of that case: the identified model's
  constant drive (:func:`hrt_gui.learning.paper.initial.constant_drive`), the grips set so
  they take the specimen at 42 ms, the shot seed of
  :meth:`hrt_gui.experiments.family_bench.CaseTask.shot_seed` (iteration 0). Its e_max is
  the 100 % of the bench's rows, so the bound is in the same per cent. Two searches per
  case (``--start``): from that constant drive (``initial``), and from the best, on this
  shot seed, of it and the drives both methods of the bench play in their iterations 1-3
  (``best``; :func:`~hrt_gui.experiments.family_bench.run_case`, each drive first made
  safe as below). Neither start is better everywhere: from the constant drive alone the
  search stalls near 45 % on heavy45 and table1 90%-long, where the default method's
  second iteration reached 14-22 %; from a method's drive it stalls at 15 % on figure2
  45%-short, where the constant start reaches 1 %. The bound is the lower of the two
  (``--best-of``). The learning methods serve only as starting points; the search reads
  nothing of them but the drives.
* **Shots**: black-box as on a real machine: a drive is played
  (:func:`hrt_gui.machine.procedures.specimen_test`), the record is read (velocity via
  :func:`hrt_gui.signals.filters.record_velocity`, the one reported velocity; the test's
  samples from the shared fracture detector through ``trial_errors``); the simulator's
  parameters are never read. Every shot is first projected onto the safe set by
  :func:`hrt_gui.learning.safety.projection.project_drive`, the projection every learning
  method uses, against the initial drive with the default limits
  (:func:`hrt_gui.learning.settings.default_limits` at the identified model's full scale)
  in the profiling window the methods use on the initial run
  (:func:`hrt_gui.learning.settings.profiling_window` with the default settings: 10 ms
  before the hit to 5 ms after the last loaded sample). So the bound holds for drives the
  safety gate passes and that change the initial drive only where the first iteration
  may; the best drive is checked once more with
  :func:`~hrt_gui.learning.safety.checks.check_drive`.
* **Search**: the rounds of :func:`benchmarks.bench_limits.direct_search` (Levenberg–
  Marquardt on a smooth power of the error, and a trust-region minimax LP, on cubic
  B-spline corrections of several knot grids over the window), with the objective on the
  hit→break samples (weight 1 inside the test of the latest shot, 0 outside). The bound is
  the lowest e_max over the test of *any* shot played (every one is a real, safe drive);
  eq. 35 as written of that drive is reported beside it.

The figure is an **upper** bound on what the best fixed drive reaches on the nominal test:
a longer or better search could go lower. Each row also holds the bound after half the
shot budget (the schedule is a fixed count of shots per round, so the half budget is a
prefix of the full run), so the reader sees how far it still moved.

Run (writes the file :func:`hrt_gui.experiments.family_bounds.load_bounds` reads)::

    nice -n 5 python -m benchmarks.bench_family_limits --jobs 1 --start initial --out a.json
    nice -n 5 python -m benchmarks.bench_family_limits --jobs 1 --start best --out b.json
    python -m benchmarks.bench_family_limits --best-of a.json b.json \\
        --out hrt_gui/data/family_bounds.json

``python -m benchmarks limits`` lists the shipped file's rows (no search).
"""

from __future__ import annotations

import argparse
import datetime
import functools
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.bench_limits import Shot, direct_search
from benchmarks.common import Result
from hrt_gui.errors import HrtError, InputError, RecordContentError
from hrt_gui.experiments.family_bench import (
    METHOD_LABELS,
    CaseTask,
    MachinesConfig,
    _pool_map,
    measure,
    run_case,
)
from hrt_gui.experiments.family_bounds import (
    BOUNDS_FORMAT_NOMINAL,
    SCATTER_BOUND_GOAL_FACTOR,
    SCATTER_BOUND_KEY,
    FamilyBounds,
    load_bounds,
    row_goal,
)
from hrt_gui.experiments.family_tables import NOMINAL_WORST_GOAL_PERCENT, SCATTER_GOAL_PERCENT
from hrt_gui.experiments.identified import family_identified_model
from hrt_gui.io.atomic import atomic_write_text
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.learning.safety.checks import check_drive
from hrt_gui.learning.safety.projection import project_drive
from hrt_gui.learning.settings import IterationSettings, default_limits, profiling_window
from hrt_gui.machine.procedures import slack_for_hit_time, specimen_test
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import trial_errors

#: Shots of the machine per case: a count, so the result does not depend on the host's
#: load (~9 ms of CPU each, ~40 s per case, ~25 min for the 32 cases on one core).
SHOT_BUDGET = 4000
#: Most shots of one search round; fixed, so half the budget is a prefix of the full run.
ROUND_SHOTS = 1500
#: Where a search starts: the constant drive, or the best of it and the methods' drives.
STARTS = ("best", "initial")


@functools.lru_cache(maxsize=2)
def _model(machine: str, seed: int) -> PlantModel:
    """The machine's model identified from its records (once per worker and machine)."""
    return family_identified_model(machine, seed)


@dataclass(frozen=True)
class CaseSetup:
    """One machine × case as the family bench's initial run sees it (module docstring).

    ``initial`` is the constant drive, played on ``specimen`` with ``shot_seed`` (the
    bench's iteration 0) to give ``initial_figures``; ``window`` and ``limits`` are the
    profiling window and drive limits every shot is projected with (:meth:`safe`).
    """

    member: Any
    case: Any
    task: CaseTask
    vm: Any
    initial: DriveSignal
    specimen: Any
    shot_seed: int
    initial_figures: dict[str, float]
    window: tuple[float, float]
    limits: Any

    def safe(self, drive_V: np.ndarray) -> np.ndarray:
        """``drive_V`` projected onto the safe set against the initial drive."""
        initial = self.initial
        return project_drive(drive_V, initial.drive_V, initial.time_s, self.window, self.limits)[0]


def case_setup(machine: str, case_name: str, seed: int) -> CaseSetup:
    """The family bench's initial run of ``machine`` × ``case_name`` (nominal specimen)."""
    config = MachinesConfig(machines=(machine,), cases=(case_name,), jobs=1, seed=seed)
    ((index, member),) = config.selected()
    ((case_index, case),) = config.selected_cases(member)
    model = _model(member.name, seed)
    task = CaseTask(member.name, index, member.held_out, case, case_index, None, model, config)
    vm = member.machine()
    initial = constant_drive(model, case.velocity_m_s, config.duration_s, config.rate_Hz)
    specimen = case.specimen(slack_for_hit_time(vm, initial, config.hit_time_s))
    shot_seed = task.shot_seed(0)
    first = specimen_test(vm, initial, specimen, seed=shot_seed)
    window = profiling_window(first.time_s, first.force_N, IterationSettings(), first.source)
    return CaseSetup(
        member,
        case,
        task,
        vm,
        initial,
        specimen,
        shot_seed,
        measure(first, case.velocity_m_s),
        (float(window[0]), float(window[1])),
        default_limits(model.machine.drive_full_scale),
    )


def start_candidates(setup: CaseSetup) -> dict[str, np.ndarray]:
    """The constant drive and the drives both methods play in the nominal bench (iter. 1-3)."""
    candidates = {"initial drive": setup.initial.drive_V}
    played: list[tuple[str, int, np.ndarray]] = []
    run_case(setup.task, lambda method, k, rec: played.append((method, k, rec.drive_V.copy())))
    for method, k, drive_V in played:
        if k >= 1:
            candidates[f"{METHOD_LABELS[method]} iteration {k}"] = drive_V
    return candidates


def search_case(item: tuple[str, str, int, int, str]) -> dict[str, Any]:
    """Worker entry: the bound row of ``(machine, case, shot budget, seed, start)``.

    ``start`` is one of :data:`STARTS`: ``"initial"`` searches from the constant drive,
    ``"best"`` from the best of it and the methods' drives (module docstring).
    """
    machine, case_name, budget, seed, start_mode = item
    began, began_cpu = time.perf_counter(), time.process_time()
    setup = case_setup(machine, case_name, seed)
    member, case, task, vm = setup.member, setup.case, setup.task, setup.vm
    index, case_index, target = task.machine_index, task.case_index, case.velocity_m_s
    initial, specimen, shot_seed = setup.initial, setup.specimen, setup.shot_seed
    initial_figures, window, limits = setup.initial_figures, setup.window, setup.limits
    time_s, initial_V = initial.time_s, initial.drive_V
    step_V = limits.max_slew_V_s * initial.dt_s * (1.0 - 1e-9)
    best: dict[str, Any] = {"e": np.inf, "drive": initial_V, "shot": 0}
    # The best so far after 1/8, 1/4 and 1/2 of the budget: how far the bound still moved.
    checkpoints = {max(1, budget // 8), max(1, budget // 4), max(1, budget // 2)}
    trace: dict[int, float] = {}
    shots = 0

    safe = setup.safe

    def shoot(drive_V: np.ndarray) -> Shot:
        nonlocal shots
        shots += 1
        played = safe(drive_V)
        record = specimen_test(vm, DriveSignal(time_s, played), specimen, seed=shot_seed)
        velocity = record_velocity(record)
        error = velocity - target
        try:
            errors = trial_errors(
                record.time_s, velocity, target, record.force_N, source=record.source
            )
        except RecordContentError:  # never loaded: no test, the worst shot
            e_max, weight = np.inf, np.zeros(error.size)
        else:
            test = errors.hit_to_break
            weight = (
                (record.time_s >= test.window_start_s) & (record.time_s <= test.window_end_s)
            ).astype(np.float64)
            e_max = test.e_max_m_s
        if e_max < best["e"]:
            best.update(e=e_max, drive=played.copy(), shot=shots)
        if shots in checkpoints:
            trace[shots] = best["e"]
        return error, weight, e_max

    # The start: the best of the initial drive and the drives both methods of the family
    # bench played (their iterations 1-3, made safe against the initial drive), each shot
    # once here. A search from the constant drive alone stalls in a poor basin on some
    # strong specimens where a method's drive is far better.
    candidates = {"initial drive": initial_V}
    # The initial drive is the initial run itself (same drive, same seed): no shot needed.
    start_errors = {"initial drive": initial_figures["e_max_test_m_s"]}
    if start_mode == "best":
        candidates = start_candidates(setup)
        # Every start shot here, the initial drive too, so all are judged the same way.
        start_errors = {name: shoot(drive_V)[2] for name, drive_V in candidates.items()}
    start = min(start_errors, key=start_errors.__getitem__)
    direct_search(
        shoot,
        safe,
        lambda: shots,
        time_s,
        candidates[start],
        window,
        initial_figures["e_max_test_m_s"],
        (limits.amplitude_V, step_V),
        budget,
        round_shots=ROUND_SHOTS,
        seed=seed + index * 100 + case_index,
    )
    drive = DriveSignal(time_s, best["drive"])
    safety = check_drive(drive, initial, window, limits)
    # The bound's figures from a replay of its drive (same seed: the same record).
    figures = measure(specimen_test(vm, drive, specimen, seed=shot_seed), target)
    e0_test, e0_eq35 = initial_figures["e_max_test_m_s"], initial_figures["e_max_eq35_m_s"]
    return {
        "machine": member.name,
        "held_out": member.held_out,
        "case": case.name,
        "velocity_m_s": target,
        "breaking_force_N": case.breaking_force_N,
        "initial_e_max_test_m_s": e0_test,
        "initial_e_max_eq35_m_s": e0_eq35,
        "bound_e_max_test_m_s": figures["e_max_test_m_s"],
        "bound_percent_of_initial_test": 100.0 * figures["e_max_test_m_s"] / e0_test,
        "bound_e_max_eq35_m_s": figures["e_max_eq35_m_s"],
        "bound_percent_of_initial_eq35": 100.0 * figures["e_max_eq35_m_s"] / e0_eq35,
        "half_budget_percent_of_initial_test": 100.0 * trace.get(budget // 2, best["e"]) / e0_test,
        "progress_percent_of_initial_test": {
            str(n): 100.0 * e / e0_test for n, e in sorted(trace.items())
        },
        "start_mode": start_mode,
        "start": start,
        "start_percent_of_initial_test": 100.0 * start_errors[start] / e0_test,
        "best_shot": best["shot"],
        "shots": shots + 2,  # the initial run and the replay
        "budget_shots": budget,
        "window_s": [window[0], window[1]],
        "safety_ok": bool(safety.ok),
        "safety": safety.summary(),
        "seconds": round(time.perf_counter() - began, 1),
        "cpu_seconds": round(time.process_time() - began_cpu, 1),
    }


def run_bounds(
    machines: tuple[str, ...] = (),
    cases: tuple[str, ...] = (),
    budget: int = SHOT_BUDGET,
    jobs: int = 1,
    seed: int = 0,
    start: str = "best",
) -> list[dict[str, Any]]:
    """The bound rows of the selected machines × cases, catalogue order (one task per case)."""
    if start not in STARTS:
        raise InputError(f"start must be one of {', '.join(STARTS)}, got {start!r}", "--start")
    if budget < 2:
        raise InputError(f"the shot budget must be at least 2, got {budget}", "--budget")
    if jobs < 1:
        raise InputError(f"jobs must be at least 1, got {jobs}", "--jobs")
    config = MachinesConfig(machines=machines, cases=cases, jobs=jobs, seed=seed)
    items = [
        (m.name, c.name, budget, seed, start)
        for _, m in config.selected()
        for _, c in config.selected_cases(m)
    ]

    def done(i: int, row: dict[str, Any]) -> None:
        print(
            f"{row['machine']} {row['case']}: bound {row['bound_percent_of_initial_test']:.1f} %"
            f" of the initial run ({row['bound_e_max_test_m_s']:.3f} m/s; half budget"
            f" {row['half_budget_percent_of_initial_test']:.1f} %), {row['seconds']:.0f} s",
            flush=True,
        )

    return _pool_map(search_case, items, jobs, done, None)


def bounds_json(rows: list[dict[str, Any]], command: str, budget: int) -> dict[str, Any]:
    """The bound file's content: format, command, date, budget and the rows."""
    return {
        "format": BOUNDS_FORMAT_NOMINAL,
        "metric": "e_max over the test (hit to break), % of the case's initial run",
        "command": command,
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "budget_shots": budget,
        "rows": rows,
    }


def best_of(first: FamilyBounds, second: FamilyBounds) -> dict[str, Any]:
    """Per machine × case the row of the lower bound of two searches (e.g. both starts).

    Each row keeps in ``searches`` what each search found (start, bound, at half budget,
    shots), so the file says which start won and how far the other got.
    """
    other = {(r["machine"], r["case"]): r for r in second.rows}
    rows = []
    for a in first.rows:
        b = other.get((a["machine"], a["case"]))
        both = [a] if b is None else [a, b]
        winner = min(both, key=lambda r: r["bound_percent_of_initial_test"])
        searches = [
            {
                "start_mode": r.get("start_mode", "initial"),
                "start": r.get("start", "initial drive"),
                "start_percent_of_initial_test": r.get("start_percent_of_initial_test", 100.0),
                "bound_percent_of_initial_test": r["bound_percent_of_initial_test"],
                "half_budget_percent_of_initial_test": r["half_budget_percent_of_initial_test"],
                "shots": r["shots"],
            }
            for r in both
        ]
        start = {"start_mode": "initial", "start": "initial drive"}
        start["start_percent_of_initial_test"] = 100.0  # the initial run itself
        rows.append({**start, **winner, "searches": searches})
    return {
        "format": BOUNDS_FORMAT_NOMINAL,
        "metric": "e_max over the test (hit to break), % of the case's initial run",
        "command": f"{first.command} && {second.command}",
        "date": f"{first.date}; {second.date}",
        "budget_shots": first.budget_shots,
        "rows": rows,
    }


def merged(old: FamilyBounds, new: dict[str, Any]) -> dict[str, Any]:
    """``new``'s rows in place of ``old``'s of the same machine × case, the others kept.

    The rows keep ``old``'s order (new machine × cases at the end); the command and the
    date list both runs, the file's budget stays ``old``'s (each row has its own).
    """
    fresh = {(r["machine"], r["case"]): r for r in new["rows"]}
    rows = [fresh.pop((r["machine"], r["case"]), r) for r in old.rows]
    return {
        **new,
        "command": f"{old.command} && {new['command']}",
        "date": f"{old.date}; {new['date']}",
        "budget_shots": old.budget_shots,
        "rows": rows + list(fresh.values()),
    }


def markdown_table(bounds: FamilyBounds) -> str:
    """The bound file as the table of docs/validation.md (which goals each row adapts)."""
    lines = [
        "| machine | case | initial e_max test, m/s | bound over the test, m/s (%) |"
        " at half budget, % | start of the winning search | eq. 35 of that drive, m/s (%) |"
        " adapted worst-case goals | scatter-robust bound, % (worst draw) |"
        " adapted scatter goals |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in bounds.rows:
        bound = r["bound_percent_of_initial_test"]
        adapted = [
            f"it. {k} {goal:g} → {row_goal(goal, bound):.0f} %"
            for k, goal in enumerate(NOMINAL_WORST_GOAL_PERCENT, 1)
            if row_goal(goal, bound) != goal
        ]
        scatter = r.get(SCATTER_BOUND_KEY)
        robust, adapted_scatter = "—", []
        if scatter is not None:
            value = scatter["percent_of_initial_test"]
            robust = f"{value:.1f} ({scatter['worst_draw_percent_of_initial_test']:.1f})"
            adapted_scatter = [
                f"it. {k} {goal:g} → {row_goal(goal, value, SCATTER_BOUND_GOAL_FACTOR):.1f} %"
                for k, goal in enumerate(SCATTER_GOAL_PERCENT, 1)
                if row_goal(goal, value, SCATTER_BOUND_GOAL_FACTOR) != goal
            ]
        name = f"{r['machine']} (held out)" if r.get("held_out") else r["machine"]
        lines.append(
            f"| {name} | {r['case']} | {r['initial_e_max_test_m_s']:.2f} |"
            f" {r['bound_e_max_test_m_s']:.3f} ({bound:.1f}) |"
            f" {r['half_budget_percent_of_initial_test']:.1f} |"
            f" {r.get('start', 'initial drive')} |"
            f" {r['bound_e_max_eq35_m_s']:.2f} ({r['bound_percent_of_initial_eq35']:.0f}) |"
            f" {', '.join(adapted) or 'none'} | {robust} |"
            f" {', '.join(adapted_scatter) or 'none'} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks.bench_family_limits``: search and optionally write the file."""
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.bench_family_limits",
        description="Direct-search bound of e_max over the test per machine and case.",
    )
    parser.add_argument("--machines", nargs="*", default=[], help="machine names (default all)")
    parser.add_argument("--cases", nargs="*", default=[], help="case names (default all four)")
    parser.add_argument("--budget", type=int, default=SHOT_BUDGET, help="shots per case")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="base seed (as hrt bench machines)")
    parser.add_argument("--out", type=Path, help="write the rows as JSON here (atomic)")
    parser.add_argument(
        "--merge",
        action="store_true",
        help="replace only the searched rows of an existing --out file (longer searches of"
        " single rows)",
    )
    parser.add_argument(
        "--start",
        choices=STARTS,
        default="best",
        help="search from the best of the constant drive and the methods' drives (default)"
        " or from the constant drive alone",
    )
    parser.add_argument(
        "--best-of",
        nargs=2,
        type=Path,
        metavar=("A", "B"),
        help="no search: write to --out per row the lower bound of two bound files",
    )
    parser.add_argument(
        "--table", type=Path, help="only print this bound file as a Markdown table (no search)"
    )
    args = parser.parse_args(argv)
    command = "python -m benchmarks.bench_family_limits " + " ".join(
        sys.argv[1:] if argv is None else argv
    )
    if args.best_of is not None:
        if args.out is None:
            print("error: --best-of needs --out", file=sys.stderr)
            return 2
        try:
            content = best_of(*(load_bounds(path) for path in args.best_of))
            content["command"] += f" && {command.strip()}"
            atomic_write_text(args.out, json.dumps(content, indent=1) + "\n")
        except HrtError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        return 0
    if args.table is not None:
        try:
            print(markdown_table(load_bounds(args.table)))
        except HrtError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        return 0
    try:
        selection = (tuple(args.machines), tuple(args.cases))
        rows = run_bounds(*selection, args.budget, args.jobs, args.seed, args.start)
        if args.out is not None:
            content = bounds_json(rows, command.strip(), args.budget)
            if args.merge and args.out.is_file():
                content = merged(load_bounds(args.out), content)
            atomic_write_text(args.out, json.dumps(content, indent=1) + "\n")
    except HrtError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


def bench_family_bounds() -> list[Result]:
    """The shipped bound file's rows (the search itself is :func:`main`, ~30 min)."""
    bounds = load_bounds()
    return [
        Result(
            f"limits: family bound over the test, {row['machine']} {row['case']}",
            row["bound_percent_of_initial_test"],
            "%",
            note=f"{row['bound_e_max_test_m_s']:.3f} m/s; eq. 35 of that drive"
            f" {row['bound_percent_of_initial_eq35']:.0f} %; {row['shots']} shots"
            f" ({bounds.date}); half budget {row['half_budget_percent_of_initial_test']:.1f} %",
        )
        for row in bounds.rows
    ]


BENCHMARKS = [bench_family_bounds]


if __name__ == "__main__":
    sys.exit(main())
