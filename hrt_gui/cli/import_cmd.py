"""``hrt convert``: convert records (and drives) between CSV, HDF5, RPC III and TDMS.

Examples::

    hrt convert export.csv -o test1.h5 --encoding latin-1 --delimiter semicolon \\
        --decimal , --units-row --map time_s=Zeit --map position_m=Weg \\
        --map force_N=Kraft --map drive_V=Sollwert --unit Weg=mm --flip force_N
    hrt convert export.csv -o test1.h5 --import-profile "MTS FlexTest"
    hrt convert drive.csv -o drive.drv --drive --template previous.drv --force

Records are read through :func:`hrt_gui.io.import_options.read_imported` with the
import options every record-reading command shares
(:func:`hrt_gui.cli.common.add_import_options`).
The output format follows the extension. An existing output is replaced only with
``--force``. Every bad input file gives one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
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
    """Add the ``convert`` sub-command."""
    parser = subparsers.add_parser(
        "convert",
        help="convert a record or drive between CSV, HDF5, RPC III and TDMS",
        description="Read a record (any supported format, with import options) and write"
        " it in the format of the output's extension. With --drive, read and write a drive"
        " (.csv or RPC III .drv/.rsp/.tim).",
    )
    parser.add_argument("input", type=existing_file, help="input file")
    parser.add_argument("-o", "--output", type=Path, required=True, help="output file")
    parser.add_argument("--drive", action="store_true", help="convert a drive signal")
    parser.add_argument("--template", type=existing_file, help="RPC III drive template")
    parser.add_argument(
        "--full-scale",
        type=bounded_float("voltage"),
        help="drive full scale the drive is checked against and RPC III int16 is scaled to, V"
        " (default: the template's, else 10 V)",
    )
    parser.add_argument("--float32", action="store_true", help="RPC III float32 samples")
    parser.add_argument("--channel", help="drive channel of a multi-channel RPC III file")
    parser.add_argument("--force", action="store_true", help="overwrite an existing output")
    add_confirm_full_scale(parser)
    add_import_options(parser)
    parser.set_defaults(handler=run)


def _channel_key(text: str) -> str | int:
    return int(text) if text.isdigit() else text


def run(args: argparse.Namespace) -> int:
    """Convert and print one summary line."""
    from hrt_gui.io.records import write_record

    check_output(args.output, args.force)
    if args.drive:
        return _convert_drive(args)
    record = read_record_arg(args.input, args)
    write_record(args.output, record, overwrite=args.force)
    channels = ", ".join(record.channels())
    print(
        f"{args.output}: record, {record.n_samples} samples at {record.sample_rate_Hz:.6g} Hz"
        f" ({channels})"
    )
    return 0


def _convert_drive(args: argparse.Namespace) -> int:
    """Convert a drive through the writing gate (no previous drive: no window checks)."""
    from hrt_gui.io.drives import read_drive, template_full_scale_V
    from hrt_gui.io.model_file import check_full_scale
    from hrt_gui.io.rpc3 import DEFAULT_DRIVE_FULL_SCALE_V
    from hrt_gui.learning.safety.gate import write_checked_drive
    from hrt_gui.learning.settings import default_limits

    channel = None if args.channel is None else _channel_key(args.channel)
    drive = read_drive(args.input, channel=channel)
    full_scale = args.full_scale
    source = "--full-scale"
    if full_scale is None and args.template is not None:
        full_scale, source = template_full_scale_V(args.template), str(args.template)
    if full_scale is None:
        full_scale, source = DEFAULT_DRIVE_FULL_SCALE_V, "default full scale"
    check_full_scale(full_scale, source, args.confirm_full_scale, location=None)
    limits = default_limits(full_scale, full_scale_confirmed=args.confirm_full_scale is not None)
    written, report = write_checked_drive(
        args.output,
        drive,
        None,
        None,
        limits,
        overwrite=args.force,
        template=args.template,
        float32=args.float32,
        machine_source=source,
    )
    print(
        f"{args.output}: drive, {written.n_samples} samples at {written.sample_rate_Hz:.6g} Hz,"
        f" full scale {full_scale:g} V ({report.summary()})"
    )
    return 0
