"""``hrt bench table1`` and ``hrt bench machines``: benchmarks on the virtual machines.

``table1`` is the paper's Table 1 on the virtual machine; ``machines`` judges the default
method and linear c₁ = 1 on every shipped machine (:mod:`hrt_gui.experiments.family_bench`).
"""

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
    """Add the ``bench`` sub-command with ``table1`` and ``machines``."""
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
    _register_machines(kinds)


def _count(text: str, low: int, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"{what} must be at least {low}, got {text}")
    return value


def _names(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"no names in {text!r}")
    return names


def _register_machines(kinds: argparse._SubParsersAction) -> None:
    machines = kinds.add_parser(
        "machines",
        help="the default method and linear c1 = 1 on every shipped machine",
        description="Identify each shipped machine's model from its simulated Section 4.3"
        " tests, then run the initial test and the iterations of the default method and of"
        " linear c1 = 1 in each of its specimen cases. Prints per machine (held-out machines"
        " in their own block) the worst case over the cases, over the test (hit to break)"
        " and by eq. 35 as written, and a summary.",
    )
    machines.add_argument(
        "--scatter",
        nargs="?",
        const=5,
        default=0,
        type=lambda t: _count(t, 1, "--scatter"),
        metavar="N",
        help="a new specimen every shot, N independent draws (default 5 with the flag)",
    )
    machines.add_argument("--json", action="store_true", help="print JSON rows instead of tables")
    machines.add_argument(
        "--save", type=Path, metavar="FILE", help="also write the JSON rows to FILE (atomic)"
    )
    machines.add_argument("--force", action="store_true", help="replace an existing --save file")
    machines.add_argument(
        "--jobs",
        type=lambda t: _count(t, 1, "--jobs"),
        default=None,
        help="worker processes (default: all cores)",
    )
    machines.add_argument(
        "--machines", type=_names, default=(), metavar="A,B", help="default: all shipped"
    )
    machines.add_argument(
        "--cases", type=_names, default=(), metavar="C,D", help="default: all four per machine"
    )
    machines.add_argument("--iterations", type=_positive_int, default=3, help="default 3")
    machines.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    machines.add_argument("--quiet", action="store_true", help="no progress bar")
    machines.set_defaults(handler=run_machines_cmd)


def run_machines_cmd(args: argparse.Namespace) -> int:
    """Run ``hrt bench machines`` and print its tables or JSON rows."""
    from hrt_gui.experiments.family_bench import MachinesConfig, run_machines
    from hrt_gui.experiments.family_tables import result_json, text_tables
    from hrt_gui.io.atomic import atomic_write_text

    if args.save is not None:
        check_output(args.save, args.force)
    config = MachinesConfig(
        machines=args.machines,
        cases=args.cases,
        iterations=args.iterations,
        scatter=args.scatter,
        jobs=args.jobs,
        seed=args.seed,
    )
    result = run_machines(config, progress=None if args.quiet else print_progress)
    text = json.dumps(result_json(result), indent=2)
    if args.save is not None:
        atomic_write_text(args.save, text + "\n")
    if args.json:
        print(text)
        return 0
    scenario = f"scatter, {args.scatter} draws" if args.scatter else "nominal"
    print(f"Learning methods on the shipped machines ({scenario}; identified models)")
    print()
    print(text_tables(result))
    return 0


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
    print(result.markdown("e_max_test"))
    print()
    print(result.markdown("e_max"))
    print()
    print(result.markdown("e_mean"))
    print()
    print(worst_case_summary(result))
    return 0
