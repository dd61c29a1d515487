"""``hrt warm-start``: a first drive for a new specimen from the last converged one.

A new specimen of similar strength should not start from the constant drive again: the
last converged drive, adapted to the expected breaking force (through the identified
model, or by plain force scaling), saves the specimens the first iterations would cost.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hrt_gui.cli.common import (
    add_confirm_full_scale,
    add_import_options,
    bounded_float,
    check_output,
    existing_file,
    read_record_arg,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``warm-start`` sub-command."""
    parser = subparsers.add_parser(
        "warm-start",
        help="first drive for a new specimen from the last converged drive",
        description="Adapt the last converged drive to a specimen of another expected breaking"
        " force. The drive is safety-checked like every iterated drive before it is written.",
    )
    parser.add_argument(
        "--model", type=existing_file, required=True, help="model JSON, or a project .h5"
    )
    parser.add_argument("--drive", type=existing_file, required=True, help="converged drive")
    parser.add_argument("--record", type=existing_file, required=True, help="its test record")
    parser.add_argument(
        "--velocity", type=bounded_float("velocity"), required=True, help="target, m/s"
    )
    parser.add_argument(
        "--breaking-force",
        dest="expected_force",
        type=bounded_float("force"),
        required=True,
        help="expected breaking force of the new specimen, N",
    )
    parser.add_argument(
        "--reference-force",
        type=bounded_float("force"),
        help="breaking force of the converged specimen, N (default: the record's peak force)",
    )
    parser.add_argument(
        "--mode",
        choices=("model", "scale"),
        default="model",
        help="through the identified model (default) or by scaling with the force",
    )
    parser.add_argument("-o", "--output", type=Path, required=True, help="new drive file")
    parser.add_argument("--force", action="store_true", help="overwrite an existing drive file")
    add_confirm_full_scale(parser)
    add_import_options(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Compute, check and write the warm-start drive.

    The record must belong to the drive
    (:mod:`hrt_gui.learning.drive_record_check`): a pair that does not is refused (exit 2)
    before anything is computed; a record without a drive channel gives a warning.
    """
    from hrt_gui.cli.plausibility_checks import read_model_for_learning
    from hrt_gui.io.drives import RPC3_EXTENSIONS, read_drive
    from hrt_gui.learning.model_based.warm_start import warm_start
    from hrt_gui.learning.plausibility import check_target_in_table
    from hrt_gui.learning.safety.gate import write_checked_drive
    from hrt_gui.learning.settings import default_limits

    check_output(args.output, args.force)
    model = read_model_for_learning(args.model, confirmed_full_scale_V=args.confirm_full_scale)
    check_target_in_table(model, args.velocity, "--velocity")
    drive = read_drive(args.drive)
    record = read_record_arg(args.record, args)
    limits = default_limits(
        model.machine.drive_full_scale, full_scale_confirmed=args.confirm_full_scale is not None
    )
    result = warm_start(
        model,
        drive,
        record,
        args.velocity,
        args.expected_force,
        reference_force_N=args.reference_force,
        mode=args.mode,
        limits=limits,
    )
    # An RPC III drive's header is kept, so the controller accepts the new file.
    both_rpc3 = {args.output.suffix.lower(), args.drive.suffix.lower()} <= set(RPC3_EXTENSIONS)
    template = args.drive if both_rpc3 else None
    written, report = write_checked_drive(
        args.output,
        result.drive,
        drive,
        result.window,
        limits,
        overwrite=args.force,
        template=template,
        machine_source=args.model,
    )
    pair = result.drive_record
    for reason in () if pair is None else pair.warnings:
        print(f"warning: {pair.record_source} with {pair.drive_source}: {reason}", file=sys.stderr)
    print(f"wrote {args.output} ({written.n_samples} samples at {written.sample_rate_Hz:g} Hz)")
    print(f"warm start      {args.mode}, expected force {args.expected_force:g} N")
    print(f"window          {result.window[0] * 1e3:.3f} ms to {result.window[1] * 1e3:.3f} ms")
    print(f"safety          {report.summary()}")
    return 0
