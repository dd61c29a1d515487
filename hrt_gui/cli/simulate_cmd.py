"""``hrt simulate``: run tests on the virtual machine and write the records.

Sub-commands::

    hrt simulate specimen --velocity V --breaking-force F [--drive D.csv] -o REC.csv
    hrt simulate calibration [--drives 0.5,1,-1] -o DIR
    hrt simulate shut-valve [--velocity 1.0] -o REC.csv
    hrt simulate square-wave [--velocities 1,2.5,5] -o DIR
    hrt simulate sample-data -o sample_data
    hrt simulate machines

Procedures that produce several records (calibration, square-wave, sample-data) write
one file per run into the directory given with ``-o`` (created if needed). Records are
CSV (``.csv``); other extensions go through :func:`hrt_gui.io.records.write_record`
(e.g. ``.h5``). An existing record file, or a non-empty output folder, is replaced only
with ``--force``; this is checked before the simulation runs. Without ``--drive`` a
specimen test plays the constant drive of the machine's velocity calibration, as the
paper's initial run.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from hrt_gui.cli.common import (
    ARGUMENT_RANGES,
    bounded_float,
    check_output,
    existing_file,
    print_progress,
)
from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_folder

if TYPE_CHECKING:  # `hrt --help` imports no numpy
    from hrt_gui.record import DriveSignal, Record

#: Names of the machines shipped with hrt_gui (hrt_gui.machine.truth.SHIPPED_MACHINES;
#: a literal so that argument parsing needs no numba start-up). "default" is "table1".
SHIPPED_MACHINE_NAMES = (
    "default",
    "table1",
    "figure2",
    "compact25",
    "medium50",
    "seal80",
    "slowvalve",
    "heavy45",
    "longhose",
)


def _machine_file(text: str) -> str:
    """argparse type: an existing truth file or the name of a shipped machine."""
    if text in SHIPPED_MACHINE_NAMES and not Path(text).exists():
        return text
    return str(existing_file(text))


def _machine(args: argparse.Namespace):  # -> VirtualMachine (imported lazily: numba start-up)
    from hrt_gui.machine import VirtualMachine

    return VirtualMachine.from_file(args.machine) if args.machine else VirtualMachine.default()


def _float_list(text: str, kind: str = "velocity") -> list[float]:
    """argparse type: comma-separated finite numbers, each in ``ARGUMENT_RANGES[kind]``."""
    try:
        values = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"not a comma-separated list of numbers: {text!r}"
        ) from None
    if not values or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"needs finite numbers, got {text!r}")
    low, high, unit = ARGUMENT_RANGES[kind]
    if len(values) > _MAX_LIST:
        raise argparse.ArgumentTypeError(f"at most {_MAX_LIST} values, got {len(values)}")
    for value in values:
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"{value:g} {unit} is outside the allowed range [{low:g}, {high:g}] {unit}"
            )
    return values


def _drive_list(text: str) -> list[float]:
    """argparse type: drive levels, V (checked against the machine's full scale later)."""
    return _float_list(text, "drive")


#: Most runs one procedure may be asked for (each is a simulated test).
_MAX_LIST = 100


def _key_value(text: str) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return key.strip(), value.strip()


def _write(path: Path, record: Record, overwrite: bool) -> None:
    if path.suffix.lower() == ".csv":
        from hrt_gui.io.csv_records import write_record_csv

        write_record_csv(path, record, overwrite=overwrite)
    else:
        from hrt_gui.io.records import write_record

        write_record(path, record, overwrite=overwrite)


def _read_drive(path: Path) -> DriveSignal:
    if path.suffix.lower() == ".csv":
        from hrt_gui.io.csv_records import read_drive_csv

        return read_drive_csv(path)
    from hrt_gui.io.drives import read_drive

    return read_drive(path)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` command and its sub-commands."""
    parser = subparsers.add_parser(
        "simulate",
        help="run tests on the virtual machine (specimen, calibration, shut-valve, ...)",
        description="Simulate tests on the virtual high-rate machine and write the records.",
    )
    sub = parser.add_subparsers(dest="procedure", metavar="PROCEDURE", parser_class=type(parser))
    sub.required = True

    def common(p: argparse.ArgumentParser, output_help: str) -> None:
        p.add_argument(
            "--machine",
            type=_machine_file,
            help="machine truth file (TOML) or a shipped machine: "
            + ", ".join(SHIPPED_MACHINE_NAMES)
            + " (default: table1; see 'hrt simulate machines')",
        )
        p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
        p.add_argument("-o", "--output", type=Path, required=True, help=output_help)
        p.add_argument(
            "--force", action="store_true", help="overwrite an existing output (file or folder)"
        )

    spec = sub.add_parser("specimen", help="a specimen test (initial run or a given drive)")
    common(spec, "record file (.csv)")
    spec.add_argument(
        "--velocity", type=bounded_float("speed"), required=True, help="target velocity, m/s"
    )
    spec.add_argument(
        "--breaking-force",
        type=bounded_float("force"),
        required=True,
        help="specimen breaking force, N",
    )
    spec.add_argument("--drive", type=existing_file, help="drive file to play (default: constant)")
    spec.add_argument(
        "--rate", type=bounded_float("rate"), help="drive/log rate, Hz (default 10000)"
    )
    spec.add_argument(
        "--duration", type=bounded_float("duration"), help="test duration, s (default 0.075)"
    )
    spec.add_argument(
        "--specimen-type",
        choices=("elastic-plastic", "rate-sensitive"),
        default="elastic-plastic",
        help="specimen model (default elastic-plastic)",
    )
    spec.add_argument("--mode", choices=("tension", "compression"), default="tension")
    spec.add_argument(
        "--specimen-param",
        type=_key_value,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a specimen parameter, e.g. elongation_at_break_m=0.008 (repeatable)",
    )
    spec.add_argument(
        "--hit-time",
        type=bounded_float("time"),
        default=0.042,
        help="time at which the constant drive's run-up reaches the grips, s (sets the slack)",
    )
    spec.add_argument(
        "--variation", action="store_true", help="apply test-to-test scatter (default off)"
    )
    spec.set_defaults(handler=run_specimen)

    cal = sub.add_parser("calibration", help="constant-drive runs without specimen")
    common(cal, "output directory (one CSV per run)")
    cal.add_argument("--drives", type=_drive_list, help="drive levels, V, e.g. 0.5,1,-1")
    cal.add_argument("--rate", type=bounded_float("rate"), default=10_000.0, help="rate, Hz")
    cal.add_argument(
        "--duration", type=bounded_float("duration"), default=0.08, help="longest run, s"
    )
    cal.set_defaults(handler=run_calibration)

    shut = sub.add_parser("shut-valve", help="accelerate, shut the valve at mid stroke")
    common(shut, "record file (.csv)")
    shut.add_argument("--velocity", type=bounded_float("speed"), default=1.0, help="velocity, m/s")
    shut.add_argument("--rate", type=bounded_float("rate"), default=10_000.0, help="rate, Hz")
    shut.set_defaults(handler=run_shut_valve)

    sq = sub.add_parser("square-wave", help="square-wave drives around mean velocities")
    common(sq, "output directory (one CSV per run)")
    sq.add_argument(
        "--velocities", type=_float_list, default=[1.0, 2.5, 5.0], help="mean velocities, m/s"
    )
    sq.add_argument(
        "--amplitude", type=bounded_float("fraction"), default=0.2, help="fraction of mean"
    )
    sq.add_argument("--frequency", type=bounded_float("frequency"), default=40.0, help="Hz")
    sq.add_argument("--rate", type=bounded_float("rate"), default=10_000.0, help="rate, Hz")
    sq.set_defaults(handler=run_square_wave)

    listing = sub.add_parser(
        "machines", help="list the shipped machines: class, held out or not, specimen cases"
    )
    listing.set_defaults(handler=run_list_machines)

    sample = sub.add_parser(
        "sample-data", help="regenerate sample_data/ (identification set + Table 1 runs)"
    )
    common(sample, "output directory")
    sample.set_defaults(handler=run_sample_data)


def _parse_value(key: str, text: str) -> float | str:
    if key == "mode":
        return text
    try:
        value = float(text)
    except ValueError:
        raise InputError(
            f"not a number: {text!r}", location=f"specimen parameter '{key}'"
        ) from None
    # Specimen parameters are SI values from ~1e-6 (m) to ~1e10 (N/m); finiteness and
    # sign are the specimen's own checks.
    if math.isfinite(value) and abs(value) > _MAX_SPECIMEN_VALUE:
        raise InputError(
            f"{value:g} is beyond the plausible magnitude {_MAX_SPECIMEN_VALUE:g} (SI units)",
            location=f"specimen parameter '{key}'",
        )
    return value


#: Largest magnitude of a --specimen-param value.
_MAX_SPECIMEN_VALUE = 1e13


def run_specimen(args: argparse.Namespace) -> int:
    """``hrt simulate specimen``."""
    from hrt_gui.machine import Variation
    from hrt_gui.machine.procedures import (
        DEFAULT_SPECIMEN_DURATION_S,
        slack_for_hit_time,
        specimen_test,
        table1_specimen,
    )
    from hrt_gui.machine.specimens import make_specimen

    check_output(args.output, args.force)
    vm = _machine(args)
    if args.drive is not None:
        drive = _read_drive(args.drive)
        rate = drive.sample_rate_Hz
        if args.rate is not None and abs(rate - args.rate) > 1e-6 * args.rate:
            raise InputError(
                f"drive is sampled at {rate:.6g} Hz, but --rate asks for {args.rate:g} Hz",
                args.drive,
            )
        length = drive.time_s[-1] - drive.time_s[0]
        # `hrt drive constant --duration D` writes round(D * rate) samples, which span
        # D - 1/rate from the first to the last: both readings of D name this drive.
        if args.duration is not None and not (
            length - 0.5 / rate <= args.duration <= length + 1.5 / rate
        ):
            raise InputError(
                f"drive lasts {length:.6g} s ({drive.n_samples} samples at {rate:g} Hz),"
                f" but --duration asks for {args.duration:g} s",
                args.drive,
            )
        vm.check_drive(drive)
        duration = length
    else:
        rate = args.rate if args.rate is not None else 10_000.0
        duration = args.duration if args.duration is not None else DEFAULT_SPECIMEN_DURATION_S
        drive = vm.constant_drive(args.velocity, duration, rate)
    # The slack adaptor is set once for the velocity (constant calibrated drive), so that
    # iterated drives meet the same set-up as the initial run.
    reference = vm.constant_drive(args.velocity, max(duration, args.hit_time + 0.002), rate)
    slack = slack_for_hit_time(vm, reference, args.hit_time)
    base = table1_specimen(args.breaking_force, slack, mode=args.mode).parameters()
    overrides = {key: _parse_value(key, value) for key, value in args.specimen_param}
    specimen = make_specimen(args.specimen_type, **{**base, **overrides})
    variation = Variation() if args.variation else None
    record = specimen_test(vm, drive, specimen, seed=args.seed, variation=variation)
    record.metadata.update(
        {
            "target_velocity_m_s": f"{args.velocity:g}",
            "breaking_force_N": f"{args.breaking_force:g}",
        }
    )
    _write(args.output, record, args.force)
    print(f"wrote {args.output} ({record.n_samples} samples, {specimen.describe()})")
    return 0


def run_calibration(args: argparse.Namespace) -> int:
    """``hrt simulate calibration``."""
    from hrt_gui.machine.procedures import calibration_runs

    check_output(args.output, args.force, folder=True)
    vm = _machine(args)
    if args.drives is not None:
        for level in args.drives:
            if level == 0 or abs(level) > vm.drive_full_scale_V:
                raise InputError(
                    f"calibration drive {level:g} V must be non-zero and within"
                    f" ±{vm.drive_full_scale_V:g} V",
                    location="--drives",
                )
    records = calibration_runs(
        vm,
        args.drives,
        duration_s=args.duration,
        rate_Hz=args.rate,
        seed=args.seed,
        progress=print_progress,
    )
    # The folder appears complete or not at all (a full disk midway leaves no half set).
    with atomic_folder(args.output, overwrite=args.force) as out:
        for i, record in enumerate(records):
            level = float(record.metadata["drive_level_V"])
            _write(out / f"calibration_{i:02d}_{level:+.3f}V.csv", record, False)
    print(f"wrote {len(records)} calibration records to {args.output}")
    return 0


def run_shut_valve(args: argparse.Namespace) -> int:
    """``hrt simulate shut-valve``."""
    from hrt_gui.machine.procedures import shut_valve_test

    check_output(args.output, args.force)
    vm = _machine(args)
    record = shut_valve_test(vm, velocity_m_s=args.velocity, rate_Hz=args.rate, seed=args.seed)
    _write(args.output, record, args.force)
    print(f"wrote {args.output} (valve shut at {record.metadata['shut_time_s']} s)")
    return 0


def run_square_wave(args: argparse.Namespace) -> int:
    """``hrt simulate square-wave``."""
    from hrt_gui.machine.procedures import square_wave_tests

    check_output(args.output, args.force, folder=True)
    vm = _machine(args)
    records = square_wave_tests(
        vm,
        args.velocities,
        amplitude_fraction=args.amplitude,
        frequency_Hz=args.frequency,
        rate_Hz=args.rate,
        seed=args.seed,
        progress=print_progress,
    )
    with atomic_folder(args.output, overwrite=args.force) as out:
        for i, (velocity, record) in enumerate(zip(args.velocities, records, strict=True)):
            _write(out / f"square_wave_{i:02d}_{velocity:+.2f}m_s.csv", record, False)
    print(f"wrote {len(records)} square-wave records to {args.output}")
    return 0


def run_sample_data(args: argparse.Namespace) -> int:
    """``hrt simulate sample-data``."""
    from hrt_gui.machine.sample_data import write_sample_data

    check_output(args.output, args.force, folder=True)
    vm = _machine(args)
    with atomic_folder(args.output, overwrite=args.force) as out:
        paths = write_sample_data(out, vm, seed=args.seed, progress=print_progress)
    print(f"wrote {len(paths)} files to {args.output}")
    return 0


def run_list_machines(args: argparse.Namespace) -> int:
    """``hrt simulate machines``: the machine family (hrt_gui.machine.family)."""
    from hrt_gui.machine.family import members

    print(f"{'name':<10} {'held out':<8}  class / specimen cases (v m/s, F kN, elongation mm)")
    for m in members():
        alias = " (alias: default)" if m.name == "table1" else ""
        print(f"{m.name:<10} {'yes' if m.held_out else 'no':<8}  {m.machine_class}{alias}")
        cases = ", ".join(
            f"{c.name} {c.velocity_m_s:g}/{c.breaking_force_N / 1e3:g}/"
            f"{c.elongation_at_break_m * 1e3:g}"
            for c in m.cases
        )
        print(f"{'':<20}{cases}")
    return 0
