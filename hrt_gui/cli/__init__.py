"""The ``hrt`` command: headless access to everything the application does.

Each sub-command lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``handler`` to a function
``handler(args) -> int``. Errors caused by the user's input are
:class:`~hrt_gui.errors.InputError`: they are printed as one line on stderr and the
command exits with status 2, without a traceback.

Nothing else escapes as a traceback either:

* an :class:`OSError` while writing (full disk, an I/O error, a folder that became
  read-only after :func:`~hrt_gui.cli.common.check_output` looked) is one line naming the
  path, exit status 1: the arguments were fine, the environment failed. Problems that
  can be seen from the arguments (an existing output without ``--force``, ``-o`` a
  folder, a read-only or missing folder) are found before any work, as input errors
  (exit 2);
* any other exception is a defect of the program: one line
  ``hrt: internal error: <type>: <message> (details in <log>)``, the traceback written
  to a log file in the user's state folder (``$XDG_STATE_HOME/hrt_gui/``, default
  ``~/.local/state/hrt_gui/``), exit status 1.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
import traceback
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

from hrt_gui import __version__
from hrt_gui.errors import Cancelled, HrtError, InputError, WriteError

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
    "hrt_gui.cli.watch_cmd",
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
    except WriteError as exc:  # the arguments were fine; the environment failed
        print(f"hrt: error: {exc}", file=sys.stderr)
        return 1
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
    except BrokenPipeError:
        # The reader went away (``hrt simulate machines | head``): stop quietly, as the
        # shell's own tools do, and keep the interpreter's final flush from failing again.
        _silence_stdout()
        return 141  # 128 + SIGPIPE
    except OSError as exc:
        where = _os_error_path(exc, getattr(args, "output", None))
        print(f"hrt: error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # the last resort: no traceback on the operator's terminal
        print(f"hrt: internal error: {_internal_error(exc)}", file=sys.stderr)
        return 1


def _silence_stdout() -> None:
    """Point standard output at the null device (after the pipe it wrote to closed)."""
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no file descriptor (a captured stream)
        pass


def _os_error_path(exc: OSError, output: object) -> str:
    """The file an OSError is about; the target, not the atomic writer's temp file.

    A failed ``write()`` or ``fsync()`` (a full disk) names no file: it is the
    command's output then, the only file a command writes to at length.
    """
    if exc.filename is None:
        return str(output) if output is not None else "(unknown file)"
    path = Path(os.fsdecode(exc.filename))
    match = re.fullmatch(r"\.(.+)\.[^.]+\.tmp", path.name)
    return str(path.with_name(match.group(1))) if match else str(path)


def state_dir() -> Path:
    """The user's state folder of hrt_gui (``$XDG_STATE_HOME/hrt_gui`` or ``~/.local/state``)."""
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "hrt_gui"


def _internal_error(exc: Exception) -> str:
    """Write the traceback to a log file; the one-line description for stderr."""
    message = " ".join(str(exc).split())
    if len(message) > 300:
        message = message[:297] + "..."
    line = f"{type(exc).__name__}: {message}" if message else type(exc).__name__
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
    path = state_dir() / f"internal-error-{stamp}-{os.getpid()}.log"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        text = "".join(traceback.format_exception(exc))
        path.write_text(f"hrt {__version__}\nargv: {sys.argv!r}\n\n{text}", encoding="utf-8")
    except OSError as log_exc:
        return f"{line} (no log written: {log_exc.strerror or log_exc})"
    return f"{line} (details in {path})"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
