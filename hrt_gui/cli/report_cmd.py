"""``hrt report``: an HTML or PDF report (and CSV tables) of a project's machine, model, shots."""

from __future__ import annotations

import argparse
from pathlib import Path

from hrt_gui.cli.common import existing_file


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``report`` sub-command."""
    parser = subparsers.add_parser(
        "report",
        help="write an HTML or PDF report of a project (machine, model, shots), optionally CSV",
        description="Render a project's machine datasheet, identified model with 1σ and fit"
        " figures, and every shot with both error figures (over the test from hit to break,"
        " and eq. 35 as written), its velocity, force and drive and the check before it, as one"
        " self-contained HTML file or as a PDF file of numbered A4 pages (by the suffix).",
    )
    parser.add_argument("project", type=existing_file, help="project file (.h5)")
    parser.add_argument(
        "-o", "--output", type=Path, required=True, help="report file (.html or .pdf)"
    )
    parser.add_argument("--csv", type=Path, metavar="DIR", help="also write the tables as CSV here")
    parser.add_argument("--title", default=None, help="heading (default: the project's name)")
    parser.add_argument("--force", action="store_true", help="replace existing files")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Build and write the report."""
    from hrt_gui.io.project import load_project
    from hrt_gui.report import build_report, write_report
    from hrt_gui.report.render import report_format

    report_format(args.output)  # a wrong suffix fails before the project is read
    project = load_project(args.project)
    content = build_report(project, title=args.title or f"hrt_gui report: {args.project.stem}")
    written = write_report(content, args.output, csv_dir=args.csv, overwrite=args.force)
    print(f"report written to {written[0]} ({len(content.shots)} shots)")
    if len(written) > 1:
        print(f"{len(written) - 1} CSV files written to {args.csv}")
    return 0
