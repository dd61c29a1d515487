"""``hrt identify``: identify the plant model from test records (Section 4.3) and save it."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from hrt_gui.cli.common import (
    add_confirm_full_scale,
    add_import_options,
    bounded_float,
    check_output,
    existing_file,
    machine_description,
    print_progress,
    read_record_arg,
)
from hrt_gui.errors import InputError

if TYPE_CHECKING:  # the modules are imported by run(): `hrt --help` needs no numpy
    from hrt_gui.identification.pipeline import Identification
    from hrt_gui.record import Record

#: Which step fits which model parameter, for the printed table.
_STEP_OF = {
    "omega2": "shut_valve",
    "zeta20": "shut_valve",
    "zeta21": "square_wave",
    "omega1": "square_wave",
    "zeta1": "square_wave",
    "delay": "square_wave",
    "c1": "specimen",
}


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``identify`` sub-command."""
    parser = subparsers.add_parser(
        "identify",
        help="identify the plant model from calibration, shut-valve, square-wave"
        " and specimen records (Section 4.3)",
        description="Run the identification steps of Section 4.3 in order and write the"
        " model file (JSON). Records are read by extension (.csv, .h5, .rsp, .tdms), all"
        " with the same import options.",
    )
    parser.add_argument(
        "--machine",
        type=machine_description,
        help="machine description TOML, or a shipped machine's name for its operator's"
        " datasheet (default: the shipped reference machine)",
    )
    parser.add_argument(
        "--calibration",
        type=existing_file,
        nargs="+",
        required=True,
        metavar="RECORD",
        help="constant-drive runs without specimen",
    )
    parser.add_argument(
        "--shut-valve",
        type=existing_file,
        required=True,
        metavar="RECORD",
        help="run that accelerates the piston and shuts the valve",
    )
    parser.add_argument(
        "--square-wave",
        type=existing_file,
        nargs="+",
        required=True,
        metavar="RECORD",
        help="square-wave drive runs without specimen",
    )
    parser.add_argument(
        "--specimen",
        type=existing_file,
        nargs="*",
        default=[],
        metavar="RECORD",
        help="specimen tests for c1 (optional)",
    )
    parser.add_argument(
        "--specimen-velocity",
        type=bounded_float("velocity"),
        nargs="*",
        default=None,
        metavar="V",
        help="test velocity (m/s) of each specimen record, or one for all (default: the"
        " record's target_velocity_m_s metadata, else the velocity measured before loading)",
    )
    parser.add_argument(
        "-o", "--output", type=Path, required=True, help="model file to write (JSON)"
    )
    parser.add_argument(
        "--mass",
        choices=("auto", "fit", "datasheet"),
        default="auto",
        help="moving mass of the force path in step 5: fitted, the datasheet's, or fitted"
        " only if that improves the specimen fit by more than 2 points (default auto)",
    )
    parser.add_argument("--force", action="store_true", help="overwrite an existing model file")
    add_confirm_full_scale(parser)
    parser.add_argument("--progress", action="store_true", help="show progress on stderr")
    add_import_options(parser)
    parser.set_defaults(handler=run)


def _metadata_velocity(record: Record) -> float | None:
    """The record's ``target_velocity_m_s`` metadata (as controllers log it), if valid."""
    try:
        value = float(record.metadata.get("target_velocity_m_s", "nan"))
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def run(args: argparse.Namespace) -> int:
    """Read the records, identify, print the table and write the model."""
    from hrt_gui.identification.pipeline import identify
    from hrt_gui.io.model_file import check_full_scale, read_machine_description, write_model
    from hrt_gui.model.parameters import load_reference_machine

    check_output(args.output, args.force)
    machine = read_machine_description(args.machine) if args.machine else load_reference_machine()
    # Before hours of fitting: the model would be refused by every command reading it.
    check_full_scale(
        machine.drive_full_scale, args.machine or "reference machine", args.confirm_full_scale
    )
    velocities = args.specimen_velocity
    if velocities is not None and len(velocities) not in (0, 1, len(args.specimen)):
        raise InputError(
            f"{len(velocities)} --specimen-velocity values for {len(args.specimen)}"
            " specimen records (give one per record, or one for all)",
            location="argument --specimen-velocity",
        )
    if velocities is not None and len(velocities) == 1:
        velocities = velocities * len(args.specimen)

    def _read(path: Path) -> Record:
        return read_record_arg(path, args)

    specimen = [_read(p) for p in args.specimen]
    if not velocities:
        velocities = [_metadata_velocity(r) for r in specimen]
    result = identify(
        machine,
        [_read(p) for p in args.calibration],
        _read(args.shut_valve),
        [_read(p) for p in args.square_wave],
        specimen,
        specimen_velocities_m_s=velocities,
        fit_mass={"auto": None, "fit": True, "datasheet": False}[args.mass],
        progress=print_progress if args.progress else None,
    )
    check_full_scale(result.model.machine.drive_full_scale, args.output, args.confirm_full_scale)
    for message in result.warnings:
        print(f"warning: {args.output}: {message}", file=sys.stderr)
    write_model(args.output, result.model, overwrite=True)
    print(format_table(result))
    print(f"model written to {args.output}")
    return 0


def format_table(result: Identification) -> str:
    """Parameters ± uncertainties with the step that fitted them, then the fit figures."""
    from hrt_gui.model.plant_model import MODEL_PARAMETER_UNITS

    model = result.model
    lines = [f"{'parameter':<10} {'value':>14} {'± 1σ':>12}  {'unit':<6} step"]
    for key, unit in MODEL_PARAMETER_UNITS.items():
        step = _STEP_OF[key]
        fit = result.fits.get(step)
        sigma = fit.uncertainties.get(key, math.nan) if fit is not None else math.nan
        source = step if fit is not None else "physical estimate"
        lines.append(
            f"{key:<10} {getattr(model, key):>14.6g} {_fmt(sigma):>12}  {unit:<6} {source}"
        )
    for speed, c1 in sorted(model.c1_by_velocity.items()):
        key = f"c1@{speed:.4g}m/s"
        sigma = result.fits["specimen"].uncertainties.get(key, math.nan)
        lines.append(f"{key:<10} {c1:>14.6g} {_fmt(sigma):>12}  {'1':<6} specimen")
    specimen_fit = result.fits.get("specimen")
    if specimen_fit is not None and "M" in specimen_fit.parameters:
        lines.append(
            f"{'M':<10} {specimen_fit.parameters['M']:>14.6g}"
            f" {_fmt(specimen_fit.uncertainties['M']):>12}  {'kg':<6} specimen"
            f" (effective force-path mass; datasheet {specimen_fit.details['mass_datasheet_kg']:g})"
        )
    elif specimen_fit is not None and "fit_percent_fitted_mass" in specimen_fit.details:
        gain = (
            specimen_fit.details["fit_percent_fitted_mass"]
            - specimen_fit.details["fit_percent_datasheet_mass"]
        )
        lines.append(
            f"M kept at the datasheet's {specimen_fit.details['mass_datasheet_kg']:g} kg"
            f" (fitting it would change the specimen fit by {gain:+.1f} points)"
        )
    rate_fit = result.fits.get("spool_rate")
    if rate_fit is not None and math.isfinite(model.spool_rate_per_s):
        lines.append(
            f"{'spool rate':<10} {model.spool_rate_per_s:>14.6g} {'':>12}  {'1/s':<6} spool_rate"
            f" (calibration run-ups; {rate_fit.cost_ratio:.2f} of their error without a limit)"
        )
    elif rate_fit is not None:
        lines.append("spool rate: no limit (the calibration run-ups show none)")
    table = model.calibration
    lines.append(
        f"calibration table: {table.drive_V.size} points,"
        f" {table.drive_V[0]:+.3g} V → {table.velocity_m_s[0]:+.4g} m/s"
        f" … {table.drive_V[-1]:+.3g} V → {table.velocity_m_s[-1]:+.4g} m/s"
    )
    lines.append("")
    lines.append(f"{'step':<12} {'fit %':>8}  records")
    for name, fit in result.fits.items():
        if name == "calibration":
            # One constant model per run: per-run NRMSE figures would mean nothing.
            per_record = f"{len(fit.segments)} runs, table vs steady-state windows"
        else:
            per_record = "[" + ", ".join(f"{s.fit_percent:.1f}" for s in fit.segments) + "]"
        lines.append(f"{name:<12} {fit.fit_percent:>8.2f}  {per_record}")
    specimen = result.fits.get("specimen")
    if specimen is not None:
        lines.append(
            f"{'(c1 = 0)':<12} {specimen.details['fit_percent_c1_zero']:>8.2f}"
            "  specimen fit without the load factor, for comparison"
        )
    return "\n".join(lines)


def _fmt(value: float) -> str:
    if not math.isfinite(value):
        return "—"
    return f"{value:.3g}"
