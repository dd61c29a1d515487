"""The scatter-robust bound of every machine × case of the family on the error over the test.

``hrt bench machines --scatter N`` draws a new specimen every shot
(:data:`hrt_gui.experiments.family_bench.SCATTER`: strength and elongation ±5 %, grip
±0.5 mm, run-up ±0.5 ms, one sigma). A feed-forward drive is written before the next
specimen is mounted, so its scatter is unknown then: whatever a learning method writes,
the run it gets is one fixed drive played on a random test. This search asks, per machine
and case, what the best *fixed* drive reaches on average over scattered specimens, on the
metric of the bench: e_max over the test (hit to break, :func:`hrt_gui.signals.metrics.
trial_errors`) in % of the case's nominal initial run.

* **Setup and safety**: those of :mod:`benchmarks.bench_family_limits`
  (:func:`~benchmarks.bench_family_limits.case_setup`): the family bench's initial run of
  the case (its 100 %), and every shot projected onto the safe set against the initial
  drive in the profiling window with the default limits; the drive found is checked once
  more with :func:`~hrt_gui.learning.safety.checks.check_drive`.
* **Start**: the family bound file keeps no drives, so the start is re-derived as the
  nominal ``--start best`` does: the constant drive and the drives both methods of the
  bench play in their iterations 1-3 (:func:`~benchmarks.bench_family_limits.
  start_candidates`), the one of lowest mean e_max over the training draws.
* **Training draws**: ``TRAINING_DRAWS`` scattered tests with the bench's scatter model
  and seeds (the shot seed of iteration 1 of bench draws ``TRAINING_DRAW0`` + k, far
  beyond the draws a bench run plays).
* **Search**: :func:`benchmarks.bench_limits_scatter.robust_search` (eq. 35's e_max
  replaced by a smooth power mean of the error over the test; iteratively reweighted
  Gauss–Newton with Broyden updates, then a (1+1) evolution strategy), on cubic B-spline
  corrections with ``KNOT_SPACING_S`` knots over the profiling window. The budget is a count
  of shots (``SHOT_BUDGET``), so the result does not depend on the host's load.
* **Held-out**: the drive found is played on ``HELD_OUT_DRAWS`` *other* draws: the shot
  seeds of iteration 1 of bench draws 0, 1, ... (the specimens ``hrt bench machines
  --scatter`` plays its first iteration on). The figure is the median over those draws
  of e_max over the test in % of the nominal initial run; the worst draw is kept beside it.

The figure is an **upper** bound on what the best fixed drive reaches under this scatter:
a longer or better search could go lower. The goal rule built on it is
:func:`hrt_gui.experiments.family_bounds.row_goal` with the scatter factor 1.25.

``python -m benchmarks family_scatter`` lists the shipped file's scatter bounds (no search).

Run (adds the ``scatter_bound`` key to every row of an existing bound file)::

    nice -n 5 python -m benchmarks.bench_family_scatter_limits --jobs 1 \\
        --out hrt_gui/data/family_bounds.json
"""

from __future__ import annotations

import argparse
import datetime
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.bench_family_limits import CaseSetup, case_setup, start_candidates
from benchmarks.bench_limits import _spline_basis
from benchmarks.bench_limits_scatter import POWER, robust_search
from benchmarks.common import Result
from hrt_gui.errors import HrtError, InputError, RecordContentError
from hrt_gui.experiments.family_bench import SCATTER, CaseTask, MachinesConfig, _pool_map
from hrt_gui.experiments.family_bounds import (
    BOUNDS_FORMAT,
    SCATTER_BOUND_KEY,
    load_bounds,
)
from hrt_gui.io.atomic import atomic_write_text
from hrt_gui.learning.safety.checks import check_drive
from hrt_gui.machine.procedures import specimen_test
from hrt_gui.record import DriveSignal
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import trial_errors

#: Scattered tests the robust drive is optimised on.
TRAINING_DRAWS = 10
#: First bench draw of the training set: far beyond the draws a bench run plays.
TRAINING_DRAW0 = 500
#: Scattered tests it is judged on: bench draws 0, 1, ... (iteration 1's shot seed).
HELD_OUT_DRAWS = 7
#: Shots of the robust search per case (training draws × steps).
SHOT_BUDGET = 1000
#: Knots of the correction: scattered hits and breaks blur fine features, and fewer
#: coefficients fit the training draws less closely (less over-fitting).
KNOT_SPACING_S = 2e-3


def draw_seed(setup: CaseSetup, draw: int) -> int:
    """Shot seed of iteration 1 of bench draw ``draw`` of this case (the bench's own)."""
    task = setup.task
    return CaseTask(
        task.machine,
        task.machine_index,
        task.held_out,
        task.case,
        task.case_index,
        draw,
        task.model,
        task.config,
    ).shot_seed(1)


class ScatterShooter:
    """Plays a drive on a fixed list of scattered tests and reads the records.

    ``play`` gives what :func:`benchmarks.bench_limits_scatter.robust_search` needs: per test
    the residual rows ``√w (e/e0)^(P/2)`` (``w`` 1 on the test's hit→break samples, 0
    elsewhere) and e_max over the test / e0, ``e0`` the nominal initial run's.
    """

    def __init__(self, setup: CaseSetup, seeds: list[int]) -> None:
        self.setup = setup
        self.tests = seeds
        self.shots = 0

    def play(self, drive: DriveSignal) -> tuple[np.ndarray, np.ndarray]:
        """Residual rows and e_max / e0 of each test (module docstring)."""
        setup = self.setup
        target = setup.case.velocity_m_s
        e0 = setup.initial_figures["e_max_test_m_s"]
        rows, maxima = [], []
        for seed in self.tests:
            self.shots += 1
            record = specimen_test(setup.vm, drive, setup.specimen, seed=seed, variation=SCATTER)
            velocity = record_velocity(record)
            error = np.abs(velocity - target) / e0
            try:
                test = trial_errors(
                    record.time_s, velocity, target, record.force_N, source=record.source
                ).hit_to_break
            except RecordContentError:  # never loaded: every sample counts, the worst test
                weight, e_max = np.ones(error.size), float(np.max(error))
            else:
                inside = (record.time_s >= test.window_start_s) & (
                    record.time_s <= test.window_end_s
                )
                weight, e_max = inside.astype(np.float64), test.e_max_m_s / e0
            rows.append(np.sqrt(weight) * error ** (POWER / 2))
            maxima.append(e_max)
        return np.asarray(rows), np.asarray(maxima)


def _percent_stats(fractions: np.ndarray) -> dict[str, float]:
    values = 100.0 * np.asarray(fractions, dtype=np.float64)
    return {"median": float(statistics.median(values)), "worst": float(np.max(values))}


def scatter_search_case(item: tuple[str, str, int, int, int, int]) -> dict[str, Any]:
    """Worker entry: the scatter bound of ``(machine, case, budget, seed, training, held)``."""
    machine, case_name, budget, seed, n_training, n_held = item
    began, began_cpu = time.perf_counter(), time.process_time()
    setup = case_setup(machine, case_name, seed)
    training = ScatterShooter(
        setup, [draw_seed(setup, TRAINING_DRAW0 + k) for k in range(n_training)]
    )
    held = ScatterShooter(setup, [draw_seed(setup, k) for k in range(n_held)])
    candidates = {name: setup.safe(v) for name, v in start_candidates(setup).items()}
    time_s = setup.initial.time_s
    start_means = {
        name: float(np.mean(training.play(DriveSignal(time_s, v))[1]))
        for name, v in candidates.items()
    }
    start = min(start_means, key=start_means.__getitem__)
    start_drive = DriveSignal(time_s, candidates[start])
    basis = _spline_basis(time_s, setup.window[0], setup.window[1], KNOT_SPACING_S)
    search_shots = training.shots
    drive, train_maxima, steps = robust_search(
        training, basis, search_shots + budget, start=start_drive, safe=setup.safe
    )
    safety = check_drive(drive, setup.initial, setup.window, setup.limits)
    judged = held.play(drive)[1]
    judged_start = held.play(start_drive)[1]
    figures = _percent_stats(judged)
    return {
        "machine": setup.member.name,
        "case": setup.case.name,
        "percent_of_initial_test": figures["median"],
        "worst_draw_percent_of_initial_test": figures["worst"],
        "held_out_percent_of_initial_test": [float(100.0 * v) for v in judged],
        "held_out_draws": list(range(n_held)),
        "training_draws": [TRAINING_DRAW0 + k for k in range(n_training)],
        "training_median_percent_of_initial_test": _percent_stats(train_maxima)["median"],
        "start": start,
        "start_held_out_median_percent_of_initial_test": _percent_stats(judged_start)["median"],
        "budget_shots": budget,
        "shots": training.shots + held.shots,
        "steps": steps,
        "safety_ok": bool(safety.ok),
        "safety": safety.summary(),
        "seconds": round(time.perf_counter() - began, 1),
        "cpu_seconds": round(time.process_time() - began_cpu, 1),
    }


def run_scatter_bounds(
    machines: tuple[str, ...] = (),
    cases: tuple[str, ...] = (),
    budget: int = SHOT_BUDGET,
    jobs: int = 1,
    seed: int = 0,
    training: int = TRAINING_DRAWS,
    held_out: int = HELD_OUT_DRAWS,
) -> list[dict[str, Any]]:
    """The scatter bound of the selected machines × cases, catalogue order."""
    if budget < 1:
        raise InputError(f"the shot budget must be at least 1, got {budget}", "--budget")
    if jobs < 1:
        raise InputError(f"jobs must be at least 1, got {jobs}", "--jobs")
    if training < 1:
        raise InputError(f"training draws must be at least 1, got {training}", "--training")
    if held_out < 5:
        raise InputError(f"held-out draws must be at least 5, got {held_out}", "--held-out")
    config = MachinesConfig(machines=machines, cases=cases, jobs=jobs, seed=seed)
    items = [
        (m.name, c.name, budget, seed, training, held_out)
        for _, m in config.selected()
        for _, c in config.selected_cases(m)
    ]

    def done(i: int, row: dict[str, Any]) -> None:
        print(
            f"{row['machine']} {row['case']}: scatter bound {row['percent_of_initial_test']:.1f} %"
            f" of the initial run (worst draw {row['worst_draw_percent_of_initial_test']:.1f} %;"
            f" start {row['start_held_out_median_percent_of_initial_test']:.1f} %),"
            f" {row['seconds']:.0f} s",
            flush=True,
        )

    return _pool_map(scatter_search_case, items, jobs, done, None)


def with_scatter_bounds(
    content: dict[str, Any], rows: list[dict[str, Any]], command: str, date: str | None = None
) -> dict[str, Any]:
    """``content`` (a bound file's JSON) with each searched row's scatter bound added.

    Each row gets :data:`~hrt_gui.experiments.family_bounds.SCATTER_BOUND_KEY`: the
    figures, draws, budget, ``command`` and ``date`` (default now) of its search; the
    file's format becomes
    :data:`~hrt_gui.experiments.family_bounds.BOUNDS_FORMAT` once every row has one.
    """
    if date is None:
        date = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    fresh = {(r["machine"], r["case"]): r for r in rows}
    out_rows = []
    for r in content["rows"]:
        found = fresh.get((r["machine"], r["case"]))
        if found is not None:
            entry = {k: v for k, v in found.items() if k not in ("machine", "case")}
            r = {**r, SCATTER_BOUND_KEY: {**entry, "command": command, "date": date}}
        out_rows.append(r)
    out = {**content, "rows": out_rows}
    if all(SCATTER_BOUND_KEY in r for r in out_rows):
        out["format"] = BOUNDS_FORMAT
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks.bench_family_scatter_limits``: search, add to a bound file."""
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.bench_family_scatter_limits",
        description="Scatter-robust bound of e_max over the test per machine and case.",
    )
    parser.add_argument("--machines", nargs="*", default=[], help="machine names (default all)")
    parser.add_argument("--cases", nargs="*", default=[], help="case names (default all four)")
    parser.add_argument("--budget", type=int, default=SHOT_BUDGET, help="search shots per case")
    parser.add_argument("--training", type=int, default=TRAINING_DRAWS, help="training draws")
    parser.add_argument("--held-out", type=int, default=HELD_OUT_DRAWS, help="held-out draws")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="base seed (as hrt bench machines)")
    parser.add_argument(
        "--out", type=Path, help="bound file to add the scatter bounds to (atomic rewrite)"
    )
    parser.add_argument("--rows-out", type=Path, help="write the searched rows alone as JSON")
    args = parser.parse_args(argv)
    command = "python -m benchmarks.bench_family_scatter_limits " + " ".join(
        sys.argv[1:] if argv is None else argv
    )
    try:
        if args.out is not None and not args.out.is_file():
            raise InputError("no bound file to add the scatter bounds to", args.out)
        rows = run_scatter_bounds(
            tuple(args.machines),
            tuple(args.cases),
            args.budget,
            args.jobs,
            args.seed,
            args.training,
            args.held_out,
        )
        if args.rows_out is not None:
            atomic_write_text(args.rows_out, json.dumps(rows, indent=1) + "\n")
        if args.out is not None:
            load_bounds(args.out)  # a bound file, checked before it is rewritten
            content = json.loads(args.out.read_text(encoding="utf-8"))
            content = with_scatter_bounds(content, rows, command.strip())
            atomic_write_text(args.out, json.dumps(content, indent=1) + "\n")
    except HrtError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


def bench_family_scatter_bounds() -> list[Result]:
    """The shipped bound file's scatter-robust bounds (the search itself is :func:`main`)."""
    results = []
    for row in load_bounds().rows:
        scatter = row.get(SCATTER_BOUND_KEY)
        if scatter is None:
            continue
        results.append(
            Result(
                f"limits: family scatter bound, {row['machine']} {row['case']}",
                scatter["percent_of_initial_test"],
                "%",
                note=f"median of {len(scatter['held_out_draws'])} held-out draws, worst"
                f" {scatter['worst_draw_percent_of_initial_test']:.1f} %;"
                f" {scatter['budget_shots']} search shots ({scatter['date']})",
            )
        )
    return results


BENCHMARKS = [bench_family_scatter_bounds]


if __name__ == "__main__":
    sys.exit(main())
