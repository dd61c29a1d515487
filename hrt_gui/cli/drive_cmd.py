"""``hrt drive``: the first run's drive from the model's calibration table."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hrt_gui.cli.common import add_confirm_full_scale, bounded_float, check_output, existing_file


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``drive`` sub-command with ``constant`` and ``profile``."""
    parser = subparsers.add_parser(
        "drive",
        help="initial drive from the calibration table (the paper's first run)",
        description="Make the drive for the first test: the steady-state calibration-table"
        " voltage of the target velocity, starting at t = 0 (paper, Sections 2 and 5.2).",
    )
    kinds = parser.add_subparsers(dest="kind", metavar="KIND")
    kinds.required = True
    for kind in ("constant", "profile"):
        sub = kinds.add_parser(
            kind,
            help="constant target velocity" if kind == "constant" else "time-varying target",
        )
        sub.add_argument(
            "--model", type=existing_file, required=True, help="model JSON, or a project .h5"
        )
        target = sub.add_mutually_exclusive_group(required=True)
        target.add_argument(
            "--velocity", type=bounded_float("velocity"), help="target velocity, m/s"
        )
        target.add_argument(
            "--profile", type=existing_file, help="target CSV with columns time_s,velocity_m_s"
        )
        sub.add_argument(
            "--duration", type=bounded_float("drive-duration"), help="drive length, s (constant)"
        )
        sub.add_argument(
            "--rate", type=bounded_float("rate"), required=True, help="sample rate, Hz"
        )
        sub.add_argument("--limit", type=bounded_float("voltage"), help="user drive limit, V")
        sub.add_argument("-o", "--output", type=Path, required=True, help="drive file to write")
        sub.add_argument("--force", action="store_true", help="overwrite an existing file")
        add_confirm_full_scale(sub)
        sub.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Build, check and write the drive."""
    from hrt_gui.cli.plausibility_checks import print_warnings
    from hrt_gui.errors import InputError
    from hrt_gui.io.model_file import read_model
    from hrt_gui.learning.paper.initial import constant_drive, profile_drive, read_target_profile
    from hrt_gui.learning.plausibility import check_constant_target, check_profile_target
    from hrt_gui.learning.safety.gate import write_checked_drive
    from hrt_gui.learning.settings import default_limits

    check_output(args.output, args.force)
    model = read_model(args.model, confirmed_full_scale_V=args.confirm_full_scale)
    if args.profile is not None:
        time_s, velocity = read_target_profile(args.profile)
        print_warnings(args.model, check_profile_target(model, time_s, velocity, args.model))
        drive = profile_drive(model, time_s, velocity, args.rate)
        what = f"profile {args.profile}"
    else:
        if args.duration is None:
            raise InputError("--duration is required with --velocity", location="--duration")
        found = check_constant_target(model, args.velocity, args.duration, args.model)
        print_warnings(args.model, found)
        drive = constant_drive(model, args.velocity, args.duration, args.rate)
        what = f"constant {args.velocity:g} m/s"
    limits = default_limits(
        model.machine.drive_full_scale,
        args.limit,
        full_scale_confirmed=args.confirm_full_scale is not None,
    )
    written, report = write_checked_drive(
        args.output, drive, None, None, limits, overwrite=args.force, machine_source=args.model
    )
    print(
        f"wrote {args.output}: {what}, {written.n_samples} samples at {args.rate:g} Hz,"
        f" drive {written.drive_V.min():.4g}..{written.drive_V.max():.4g} V ({report.summary()})",
        file=sys.stdout,
    )
    return 0
