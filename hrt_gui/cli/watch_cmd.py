"""``hrt watch``: take each record a controller drops into a folder into the shot log.

``hrt shot-log``: export a project's shot log as CSV.

``hrt watch FOLDER --project P.h5 [--drive D.drv] [--interval 1] [--once]`` polls the
folder (:class:`hrt_gui.learning.intake.ShotIntake`), checks every new complete record
against the drive just exported and attaches it to the run waiting for it; one line per
record. ``--once`` takes what is complete now (every file present, none ignored) and
stops (records already in the log are skipped): exit 0 when every record was taken, 1
when one was refused or unreadable.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from hrt_gui.cli.common import check_output, existing_file, positive_float


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``watch`` and ``shot-log`` sub-commands."""
    parser = subparsers.add_parser(
        "watch",
        help="take each record a controller writes into a folder into the project's shot log",
        description="Poll FOLDER for new, completely written record files; check each against"
        " the drive just exported and attach it, with both error figures and a shot log"
        " (date, record file, check, model SHA-256), to the project's run waiting for it."
        " A record refused by the check is kept aside (role 'refused'), never attached.",
    )
    parser.add_argument("folder", type=Path, help="the controller's export folder")
    parser.add_argument("--project", type=existing_file, required=True, help="project file (.h5)")
    parser.add_argument(
        "--drive", type=existing_file, default=None, help="the drive file just exported"
    )
    parser.add_argument(
        "--interval", type=positive_float, default=1.0, help="seconds between polls (default 1)"
    )
    parser.add_argument("--once", action="store_true", help="take the records present now and stop")
    parser.set_defaults(handler=run)

    log = subparsers.add_parser(
        "shot-log",
        help="export a project's shot log as CSV",
        description="One row per run: specimen, material, nominal strength, operator, date,"
        " notes, both error figures, model SHA-256, record file, check and drive SHA-256.",
    )
    log.add_argument("project", type=existing_file, help="project file (.h5)")
    log.add_argument("-o", "--output", type=Path, required=True, help="CSV file")
    log.add_argument("--force", action="store_true", help="replace an existing file")
    log.set_defaults(handler=run_shot_log)


def run(args: argparse.Namespace) -> int:
    """Watch the folder (until interrupted, or once)."""
    from hrt_gui.learning.intake import ShotIntake

    intake = ShotIntake(args.project, args.folder, args.drive, settle_polls=1)
    if args.once:
        results = [intake.take(path) for path in _complete_now(intake)]
        for result in results:
            _print(result)
        if not results:
            print(f"no record files in {args.folder}")
        return 0 if all(r.status in ("ok", "warning", "known") for r in results) else 1
    print(f"watching {args.folder} (every {args.interval:g} s; Ctrl+C stops)")
    while True:
        for result in intake.poll():
            _print(result)
        time.sleep(args.interval)


def _complete_now(intake) -> list[Path]:
    # With --once there is no later poll to wait for: every record file present counts.
    intake.watcher.ignore_existing = False
    found = []
    for _ in range(intake.watcher.settle_polls + 1):
        found += intake.watcher.poll()
    return found


def _print(result) -> None:
    where = "" if result.run_index is None else f" -> run {result.run_index}"
    print(f"{result.path.name}: {result.status}{where}: {result.message}")


def run_shot_log(args: argparse.Namespace) -> int:
    """Write the shot log CSV."""
    from hrt_gui.io.project import load_project
    from hrt_gui.io.runs import write_shot_log_csv

    check_output(args.output, args.force)
    runs = load_project(args.project).iterations
    write_shot_log_csv(args.output, runs)
    print(f"shot log of {len(runs)} runs written to {args.output}")
    return 0
