"""Compare two row files of ``hrt bench machines --save``: is a change carried by one machine?

``python -m benchmarks.compare_family_rows BEFORE.json AFTER.json [--method NAME]
[--threshold POINTS]``

Per set (development machines, held-out machines) it prints the default method's e_max
over the test in % of each case's initial run, mean / median / worst after every
iteration, before → after; then the same for the development machines with each one left
out in turn. A change whose gain disappears when one machine is left out is that
machine's gain, not the method's (one machine is not evidence). Last, the rows whose
figure moved by more than ``--threshold`` points. Scatter files (``--scatter N``) are
read per row as the median over the draws, and each set also gets the scatter goal's
figure, the median over the draws of the worst case. Both files must hold the same rows.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

#: ``(machine, case, iteration) → % of the initial run over the test``.
Figures = dict[tuple[str, str, int], float]

#: The default method's name in the rows.
DEFAULT_METHOD = "model-based"
#: The row field compared.
FIELD = "percent_of_initial_test"


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The rows of a saved ``hrt bench machines`` file; ``SystemExit(2)`` naming a bad one."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        rows = data["rows"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        print(f"{path}: not a saved hrt bench machines file ({exc})", file=sys.stderr)
        raise SystemExit(2) from exc
    return list(rows)


def figures(rows: Iterable[Mapping[str, Any]], method: str = DEFAULT_METHOD) -> Figures:
    """Each row's figure after an iteration (the median over draws for scatter rows)."""
    collected: dict[tuple[str, str, int], list[float]] = {}
    for row in rows:
        if row["method"] != method or row["iteration"] == 0:
            continue
        key = (row["machine"], row["case"], int(row["iteration"]))
        collected.setdefault(key, []).append(float(row[FIELD]))
    return {key: statistics.median(values) for key, values in collected.items()}


def median_of_worst(
    rows: Iterable[Mapping[str, Any]], machines: set[str], method: str = DEFAULT_METHOD
) -> list[float]:
    """Scatter rows: per iteration the median over the draws of the worst case over the
    rows of ``machines`` (the scatter goal's figure); empty for nominal rows."""
    worst: dict[tuple[int, int], float] = {}
    for row in rows:
        if row["method"] != method or row["iteration"] == 0 or row.get("draw") is None:
            continue
        if row["machine"] not in machines:
            continue
        key = (int(row["iteration"]), int(row["draw"]))
        worst[key] = max(worst.get(key, -math.inf), float(row[FIELD]))
    iterations = sorted({k for k, _ in worst})
    return [statistics.median(v for (k, _), v in worst.items() if k == i) for i in iterations]


def held_out_machines(rows: Iterable[Mapping[str, Any]]) -> set[str]:
    """Machines the rows mark as held out."""
    return {row["machine"] for row in rows if row.get("held_out")}


def summary(values: Figures, machines: set[str]) -> list[tuple[float, float, float]]:
    """``(mean, median, worst)`` per iteration over the rows of ``machines``."""
    iterations = sorted({k for _, _, k in values})
    out = []
    for k in iterations:
        chosen = [v for (m, _, i), v in values.items() if i == k and m in machines]
        if not chosen:
            out.append((float("nan"),) * 3)
            continue
        out.append((statistics.fmean(chosen), statistics.median(chosen), max(chosen)))
    return out


def text(stats: Sequence[tuple[float, float, float]]) -> str:
    """``mean/…, median/…, worst/…`` as the docs write it."""
    means = "/".join(f"{s[0]:.1f}" for s in stats)
    medians = "/".join(f"{s[1]:.1f}" for s in stats)
    worst = "/".join(f"{s[2]:.0f}" for s in stats)
    return f"{means}, {medians}, {worst}"


def _slash(values: Sequence[float]) -> str:
    return "/".join(f"{v:.0f}" for v in values)


def moved(before: Figures, after: Figures, threshold: float) -> list[str]:
    """Rows whose figure moved by more than ``threshold`` points, largest first."""
    lines = []
    for key in sorted(before, key=lambda k: -abs(after[k] - before[k])):
        delta = after[key] - before[key]
        if abs(delta) > threshold:
            machine, case, k = key
            lines.append(f"{machine} {case} iteration {k}: {before[key]:.1f} → {after[key]:.1f} %")
    return lines


def compare(
    before_rows: Sequence[Mapping[str, Any]],
    after_rows: Sequence[Mapping[str, Any]],
    method: str = DEFAULT_METHOD,
    threshold: float = 3.0,
) -> list[str]:
    """The report's lines (module docstring)."""
    before, after = figures(before_rows, method), figures(after_rows, method)
    if set(before) != set(after):
        missing = sorted(set(before) ^ set(after))[:3]
        raise ValueError(f"the files hold different rows, e.g. {missing}")
    held = held_out_machines(before_rows)
    machines = {m for m, _, _ in before}
    development = machines - held
    lines = [
        f"{method}: e_max over the test, % of the initial run; mean / median / worst after"
        " each iteration, before → after"
    ]
    for label, chosen in (("development", development), ("held out", held)):
        if chosen:
            lines.append(
                f"{label} ({len(chosen)} machine{'' if len(chosen) == 1 else 's'}):"
                f" {text(summary(before, chosen))}"
                f" → {text(summary(after, chosen))}"
            )
            old_worst = median_of_worst(before_rows, chosen, method)
            if old_worst:
                new_worst = median_of_worst(after_rows, chosen, method)
                lines.append(
                    f"  median over the draws of the worst case: {_slash(old_worst)} →"
                    f" {_slash(new_worst)}"
                )
    if len(development) > 1:
        lines.append("development, each machine left out:")
        for machine in sorted(development):
            rest = development - {machine}
            lines.append(
                f"  without {machine}: {text(summary(before, rest))} → {text(summary(after, rest))}"
            )
    shifted = moved(before, after, threshold)
    lines.append(f"rows that moved by more than {threshold:g} points: {len(shifted)}")
    lines.extend(f"  {line}" for line in shifted)
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.compare_family_rows")
    parser.add_argument("before", type=Path, help="rows saved by hrt bench machines --save")
    parser.add_argument("after", type=Path, help="the same rows after the change")
    parser.add_argument("--method", default=DEFAULT_METHOD, help="method rows to compare")
    parser.add_argument(
        "--threshold", type=float, default=3.0, help="list rows that moved more (points)"
    )
    args = parser.parse_args(argv)
    try:
        lines = compare(read_rows(args.before), read_rows(args.after), args.method, args.threshold)
    except (KeyError, ValueError) as exc:
        print(f"cannot compare {args.before} and {args.after}: {exc}", file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
