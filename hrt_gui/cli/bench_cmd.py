"""``hrt bench table1``: the paper's Table 1 on the virtual machine."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hrt_gui.cli.common import check_output, print_progress

#: Most iterations a benchmark run may ask for (the paper shows 3).
MAX_ITERATIONS = 50


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 1 <= value <= MAX_ITERATIONS:
        raise argparse.ArgumentTypeError(f"must be 1 to {MAX_ITERATIONS}, got {text}")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``bench`` sub-command with ``table1``."""
    parser = subparsers.add_parser(
        "bench", help="reproduce the paper's benchmarks on the virtual machine"
    )
    kinds = parser.add_subparsers(dest="bench", metavar="BENCH")
    kinds.required = True
    table1 = kinds.add_parser(
        "table1",
        help="Table 1: velocity errors of the learning methods (paper, Section 6)",
        description="Identify a model from the virtual machine's simulated tests, then run"
        " the initial test and the iterations of every method for the four cases of Table 1."
        " Prints the measured errors beside the paper's.",
    )
    table1.add_argument("--iterations", type=_positive_int, default=3, help="default 3")
    table1.add_argument("--json", action="store_true", help="print JSON instead of tables")
    table1.add_argument("--plot", type=Path, metavar="DIR", help="write Figure 6-like curves")
    table1.add_argument("--force", action="store_true", help="write into a non-empty --plot folder")
    table1.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    table1.add_argument(
        "--methods",
        help="comma-separated method keys (default all: linear_c1_0, linear_c1_0.5,"
        " linear_c1_1, nonlinear, nonlinear_with_velocity, nonlinear_then_linear)",
    )
    table1.add_argument("--quiet", action="store_true", help="no progress bar")
    table1.add_argument(
        "--beyond",
        action="store_true",
        help="run the model-based method (beyond the paper) beside linear c1 = 1 instead",
    )
    table1.add_argument(
        "--variation",
        action="store_true",
        help="with --beyond: specimen strength scatter, run-up jitter and grip tolerance",
    )
    table1.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark and print the result."""
    from hrt_gui.experiments.paper_table1 import METHOD_KEYS
    from hrt_gui.experiments.table1 import Table1Config, markdown_table, run_table1

    if args.plot is not None:
        check_output(args.plot, args.force, folder=True)
    if args.beyond:
        return _run_beyond(args)
    methods = METHOD_KEYS if not args.methods else tuple(m.strip() for m in args.methods.split(","))
    config = Table1Config(iterations=args.iterations, methods=methods, seed=args.seed)
    result = run_table1(config, progress=None if args.quiet else print_progress)
    if args.plot is not None:
        from hrt_gui.experiments.plots import write_figures

        written, message = write_figures(result, args.plot)
        print(f"wrote {len(written)} files to {args.plot}", file=sys.stderr)
        if message:
            print(message, file=sys.stderr)
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
        return 0
    print("Table 1 on the virtual machine (model identified from its simulated tests)")
    print()
    print(markdown_table(result, "e_max"))
    print()
    print(markdown_table(result, "e_mean"))
    return 0


def _run_beyond(args: argparse.Namespace) -> int:
    """Model-based iteration beside linear c1 = 1 on Table 1, optionally with scatter."""
    from hrt_gui.experiments.beyond import BeyondConfig, run_beyond, worst_case_summary

    config = BeyondConfig(iterations=args.iterations, variation=args.variation, seed=args.seed)
    result = run_beyond(config, progress=None if args.quiet else print_progress)
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
        return 0
    scenario = "with test-to-test variation" if args.variation else "nominal"
    print(f"Table 1 cases, model-based vs linear c1 = 1 ({scenario}; identified model)")
    print()
    print(result.markdown("e_max"))
    print()
    print(result.markdown("e_mean"))
    print()
    print(worst_case_summary(result))
    return 0
