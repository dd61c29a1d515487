"""Where the default method's largest error sits, and how much sensor noise moves it.

For each machine × case of ``hrt bench machines`` (nominal, the machines' identified
models, :mod:`hrt_gui.experiments.family_bench`), the default method's shots are played
as the bench plays them, and two things are measured on each record:

* **Where e_max over the test sits**: its time after the hit and before the break (the
  shared fracture detector of :func:`hrt_gui.signals.metrics.trial_errors`), and e_max
  without the last millisecond before the break. The velocity is the reported one (500 Hz
  zero-phase, :func:`hrt_gui.signals.filters.record_velocity`): the surge after the break
  reaches back into the samples just before it.
* **The noise floor**: the drive of the last iteration played again with
  ``--replays`` other sensor-noise seeds (the same specimen): the spread of e_max over the
  test, in % of the case's initial run. The direct searches of
  :mod:`benchmarks.bench_family_limits` shoot every drive with one seed, so their bounds
  are optimistic by about this much.

Run: ``python -m benchmarks.bench_family_shots [--machines NAME ...] [--seed N]
[--replays N]`` (the development machines by default; about 10 s per machine).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np

from benchmarks.common import add_family_arguments, family_case_tasks, family_machines
from hrt_gui.experiments.family_bench import (
    DEFAULT_METHOD,
    CaseTask,
    run_case,
)
from hrt_gui.record import DriveSignal, Record
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import trial_errors

#: Time before the break whose samples the last column leaves out, s.
LAST_S = 1.0e-3
#: Noise seeds of the replays start here (the bench's own shot seeds are small).
REPLAY_SEED = 100


@dataclass(frozen=True)
class ShotPlace:
    """Where one shot's e_max over the test sits (times in s, errors in m/s)."""

    e_max_m_s: float
    after_hit_s: float
    before_break_s: float
    test_s: float
    e_max_without_last_m_s: float


def shot_place(record: Record, target_m_s: float) -> ShotPlace:
    """e_max over the test of ``record``, its place in the test, and e_max without the end."""
    velocity = record_velocity(record)
    errors = trial_errors(record.time_s, velocity, target_m_s, record.force_N)
    events = errors.fracture
    t = record.time_s
    end = events.break_s if events.broke else float(t[-1])
    inside = (t >= events.hit_s) & (t <= end)
    error = np.abs(velocity - target_m_s)
    where = float(t[np.flatnonzero(inside)[np.argmax(error[inside])]])
    early = inside & (t <= end - LAST_S)
    return ShotPlace(
        e_max_m_s=errors.hit_to_break.e_max_m_s,
        after_hit_s=where - events.hit_s,
        before_break_s=end - where,
        test_s=end - events.hit_s,
        e_max_without_last_m_s=float(error[early].max()) if np.any(early) else float("nan"),
    )


def default_method_shots(task: CaseTask) -> tuple[dict[int, Record], dict[int, DriveSignal]]:
    """The default method's records and drives of one case, by iteration (0: the initial run)."""
    records: dict[int, Record] = {}
    drives: dict[int, DriveSignal] = {}

    def keep_record(method: str, k: int, record: Record) -> None:
        if method == DEFAULT_METHOD:
            records[k] = record

    def keep_drive(method: str, k: int, drive: DriveSignal) -> None:
        if method == DEFAULT_METHOD:
            drives[k] = drive

    run_case(task, on_shot=keep_record, on_drive=keep_drive)
    return records, drives


def run(machines: tuple[str, ...], seed: int, replays: int) -> list[dict[str, object]]:
    """One row per case: the places of its shots and the replay spread of its last drive."""
    rows = []
    for rig, task in family_case_tasks(machines, seed):
        records, drives = default_method_shots(task)
        target = task.case.velocity_m_s
        places = [shot_place(records[k], target) for k in sorted(records)]
        initial = places[0].e_max_m_s
        last = max(drives)
        replayed = [
            shot_place(rig.shot(drives[last], REPLAY_SEED + j), target).e_max_m_s
            for j in range(replays)
        ]
        rows.append(
            {
                "machine": task.machine,
                "case": task.case.name,
                "held_out": task.held_out,
                "places": places,
                "initial_m_s": initial,
                "replay_percent": [100.0 * e / initial for e in replayed],
            }
        )
    return rows


def report_lines(rows: list[dict[str, object]]) -> list[str]:
    """The table and the summary lines the command prints."""
    lines = [
        "e_max over the test, % of the initial run, at (time after the hit / test length, ms);"
        f" [without the last {LAST_S * 1e3:g} ms before the break]",
        "",
        "| machine | case | initial | iteration 1 | iteration 2 | iteration 3 | replays of it. 3 |",
        "|---|---|---|---|---|---|---|",
    ]
    spreads, near_break = [], []
    for row in rows:
        initial = float(row["initial_m_s"])
        cells = []
        for k, place in enumerate(row["places"]):
            pct = 100.0 * place.e_max_m_s / initial
            without = 100.0 * place.e_max_without_last_m_s / initial
            cells.append(
                f"{pct:.0f} % at {place.after_hit_s * 1e3:.1f}/{place.test_s * 1e3:.1f}"
                + ("" if np.isnan(without) else f" [{without:.0f} %]")
            )
            if k >= 2 and place.before_break_s <= 0.6e-3 and place.test_s > 2.0e-3:
                near_break.append(f"{row['machine']} {row['case']} (iteration {k})")
        replay = np.asarray(row["replay_percent"])
        spreads.append(float(np.ptp(replay)))
        cells.append(f"{replay.min():.1f}–{replay.max():.1f} %")
        lines.append(f"| {row['machine']} | {row['case']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"replay spread of the last drive (max − min e_max over the test, % of the initial"
        f" run): mean {np.mean(spreads):.2f} %, largest {np.max(spreads):.2f} % over"
        f" {len(spreads)} cases",
        "tests longer than 2 ms whose e_max sits within 0.6 ms before the break after"
        f" iteration 2 or 3: {', '.join(near_break) if near_break else 'none'}",
    ]
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_family_shots")
    add_family_arguments(parser)
    parser.add_argument("--replays", type=int, default=6, help="noise seeds per last drive")
    args = parser.parse_args(argv)
    if args.replays < 2:
        parser.error("--replays must be at least 2 (a spread needs two shots)")
    machines = family_machines(parser, args.machines)
    for line in report_lines(run(machines, args.seed, args.replays)):
        print(line)
    return 0


#: Run on demand only (``python -m benchmarks.bench_family_shots``): the default
#: ``python -m benchmarks`` run stays short.
BENCHMARKS: list[object] = []


if __name__ == "__main__":
    sys.exit(main())
