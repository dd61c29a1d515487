"""``hrt convert``: convert records (and drives) between CSV, HDF5, RPC III and TDMS.

Examples::

    hrt convert export.csv -o test1.h5 --delimiter ';' --decimal , --units-row \\
        --map time_s=Zeit --map position_m=Weg --map force_N=Kraft --map drive_V=Soll \\
        --unit Weg=mm --flip force_N
    hrt convert drive.csv -o drive.drv --drive --template previous.drv --force

The output format follows the extension. An existing output is replaced only with
``--force``. Every bad input file gives one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hrt_gui.cli.common import add_confirm_full_scale, bounded_float, check_output, existing_file


def _pair(text: str) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return key.strip(), value.strip()


def add_csv_import_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the CSV import options (usable by any command that reads records)."""
    group = parser.add_argument_group(
        "import options (CSV; --map/--unit/--flip also RPC III, TDMS)"
    )
    group.add_argument("--delimiter", choices=("comma", "semicolon", "tab"), help="default: detect")
    group.add_argument("--decimal", choices=(".", ","), help="decimal mark (default: detect)")
    group.add_argument("--skip-rows", type=int, default=0, help="lines to skip at the top")
    units = group.add_mutually_exclusive_group()
    units.add_argument("--units-row", dest="units_row", action="store_true", default=None)
    units.add_argument("--no-units-row", dest="units_row", action="store_false")
    group.add_argument("--encoding", default="utf-8", help="text encoding (default utf-8)")
    group.add_argument(
        "--map",
        type=_pair,
        action="append",
        default=[],
        metavar="CHANNEL=COLUMN",
        help="map a record channel (time_s, drive_V, position_m, force_N, velocity_m_s,"
        " acceleration_m_s2) to a column name or 0-based index",
    )
    group.add_argument(
        "--unit",
        type=_pair,
        action="append",
        default=[],
        metavar="COLUMN=UNIT",
        help="unit of a column (mm, kN, mm/s, ms, mV, g, ...), converted to SI",
    )
    group.add_argument(
        "--flip", action="append", default=[], metavar="CHANNEL", help="invert a channel's sign"
    )
    group.add_argument("--time-column", help="time column (name or index)")
    group.add_argument(
        "--sample-rate", type=bounded_float("rate"), help="sample rate, Hz (no time column)"
    )
    group.add_argument("--group", help="TDMS group (default: the first)")
    group.add_argument("--name", help="record name inside an HDF5 project file")


def _column_key(text: str) -> str | int:
    return int(text) if text.isdigit() else text


def import_options_from_args(args: argparse.Namespace, path: Path) -> dict[str, Any]:
    """Keyword arguments for :func:`hrt_gui.io.records.read_record` from the options."""
    mapping: dict[str, Any] = {
        "columns": {k: _column_key(v) for k, v in args.map},
        "units": dict(args.unit),
        "flip": tuple(args.flip),
        "time_column": None if args.time_column is None else _column_key(args.time_column),
        "sample_rate_Hz": args.sample_rate,
    }
    suffix = path.suffix.lower()
    if suffix == ".csv":
        csv_only = {
            "delimiter": args.delimiter,
            "decimal": args.decimal,
            "skip_rows": args.skip_rows or None,
            "units_row": args.units_row,
            "encoding": None if args.encoding == "utf-8" else args.encoding,
        }
        # No option at all: read_record recognises the project's own CSV form.
        return {k: v for k, v in {**mapping, **csv_only}.items() if v not in (None, {}, ())}
    if suffix == ".tdms":
        mapping["group"] = args.group
    if suffix in (".h5", ".hdf5"):
        return {} if args.name is None else {"name": args.name}
    return {k: v for k, v in mapping.items() if v not in (None, {}, ())}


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
    add_csv_import_arguments(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Convert and print one summary line."""
    from hrt_gui.io.records import read_record, write_record

    check_output(args.output, args.force)
    if args.drive:
        return _convert_drive(args)
    record = read_record(args.input, **import_options_from_args(args, args.input))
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
    from hrt_gui.learning.output import write_checked_drive
    from hrt_gui.learning.settings import default_limits

    channel = None if args.channel is None else _column_key(args.channel)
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
