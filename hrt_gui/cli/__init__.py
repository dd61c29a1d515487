"""The ``hrt`` command: headless access to everything the application does.

Each sub-command lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``handler`` to a function
``handler(args) -> int``. Errors caused by the user's input are
:class:`~hrt_gui.errors.InputError`: they are printed as one line on stderr and the
command exits with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from hrt_gui import __version__
from hrt_gui.errors import Cancelled, HrtError, InputError

#: Sub-command modules, in the order ``hrt --help`` lists them.
COMMAND_MODULES = (
    "hrt_gui.cli.metrics_cmd",
    "hrt_gui.cli.identify_cmd",
    "hrt_gui.cli.import_cmd",
    "hrt_gui.cli.drive_cmd",
    "hrt_gui.cli.iterate_cmd",
    "hrt_gui.cli.warm_start_cmd",
    "hrt_gui.cli.bench_cmd",
    "hrt_gui.cli.simulate_cmd",
    "hrt_gui.cli.report_cmd",
)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors exit 2 with a single line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The full ``hrt`` argument parser."""
    parser = _Parser(
        prog="hrt",
        description="Identification and learning control for hydraulic high-rate testing machines.",
    )
    parser.add_argument("--version", action="version", version=f"hrt {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    subparsers.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hrt`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except InputError as exc:
        print(f"hrt: error: {exc}", file=sys.stderr)
        return 2
    except Cancelled:
        print("hrt: cancelled", file=sys.stderr)
        return 130
    except HrtError as exc:
        print(f"hrt: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("hrt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
