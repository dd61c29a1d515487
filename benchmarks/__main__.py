"""Run the benchmarks: ``python -m benchmarks [NAME-FILTER ...] [--json FILE]``."""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import sys
from pathlib import Path

from benchmarks.common import Result


def _modules(filters: list[str]) -> list[str]:
    here = Path(__file__).resolve().parent
    names = sorted(m.name for m in pkgutil.iter_modules([str(here)]) if m.name.startswith("bench_"))
    if filters:
        names = [n for n in names if any(f in n for f in filters)]
    return names


def _format(result: Result) -> str:
    line = f"{result.name:<58} {result.value:12.4g} {result.unit:<6}"
    if result.baseline_value is not None:
        line += f" | baseline {result.baseline_name}: {result.baseline_value:.4g} {result.unit}"
        line += f" -> {result.ratio:.1f}x"
    if result.goal:
        verdict = {True: "met", False: "NOT met", None: ""}[result.met]
        line += f" | goal {result.goal} {verdict}"
    if result.note:
        line += f" | {result.note}"
    return line


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks")
    parser.add_argument(
        "filters", nargs="*", help="run only modules whose name contains one of these"
    )
    parser.add_argument("--json", type=Path, help="also write the results as JSON")
    args = parser.parse_args(argv)
    results: list[Result] = []
    for name in _modules(args.filters):
        module = importlib.import_module(f"benchmarks.{name}")
        print(f"== {name}", flush=True)
        for bench in module.BENCHMARKS:
            for result in bench() if callable(bench) else []:
                results.append(result)
                print(_format(result), flush=True)
    if args.json:
        args.json.write_text(
            json.dumps([r.__dict__ | {"ratio": r.ratio} for r in results], indent=2)
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
