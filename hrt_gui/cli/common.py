"""Argument types and helpers shared by the sub-commands.

Numeric arguments have a plausible range (:data:`ARGUMENT_RANGES`, SI units) enforced by
their argparse ``type=``, so ``--rate 1e12`` or ``--cutoff 1e-9`` is one usage line naming
the argument instead of a huge allocation or a singular filter design later on.
Every command that writes calls :func:`check_output` before doing any work: an existing
output needs ``--force``, and a folder that cannot be written is reported up front.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import check_target

if TYPE_CHECKING:
    from hrt_gui.io.import_options import ImportOptions
    from hrt_gui.record import Record

#: ``kind -> (low, high, unit)`` of the command-line arguments. Rates cover data
#: acquisition from 1 Hz to 10 MHz; a high-rate test lasts far less than the 10 s allowed;
#: velocities and forces are a few times the largest machines' ratings.
ARGUMENT_RANGES: dict[str, tuple[float, float, str]] = {
    "rate": (1.0, 1e7, "Hz"),
    "duration": (1e-6, 10.0, "s"),
    # A generated drive's length: wider, so that 75 (ms typed as s) reaches the stroke
    # check of hrt_gui.learning.plausibility, which names the distance and the slip.
    "drive-duration": (1e-6, 1000.0, "s"),
    "cutoff": (1.0, 1e6, "Hz"),
    "velocity": (-100.0, 100.0, "m/s"),
    "speed": (1e-3, 100.0, "m/s"),
    "force": (1e-3, 1e7, "N"),
    "threshold": (0.0, 1e7, "N"),
    "voltage": (1e-3, 1000.0, "V"),
    "drive": (-1000.0, 1000.0, "V"),
    "slew": (1e-3, 1e9, "V/s"),
    "window": (0.0, 10.0, "s"),
    "offset": (-1e4, 1e4, "s"),
    "time": (1e-6, 10.0, "s"),
    "frequency": (1e-3, 1e6, "Hz"),
    "fraction": (0.0, 10.0, "1"),
    "pole": (0.0, 0.999999, "1"),
    "c1": (0.0, 100.0, "1"),
}


def bounded_float(kind: str) -> Callable[[str], float]:
    """argparse type: a finite number in ``ARGUMENT_RANGES[kind]``.

    argparse names the argument in its message (``argument --rate: ...``).
    """
    low, high, unit = ARGUMENT_RANGES[kind]

    def parse(text: str) -> float:
        value = finite_float(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"{text} {unit} is outside the allowed range [{low:g}, {high:g}] {unit}"
            )
        return value

    parse.__name__ = f"{kind} ({unit})"
    return parse


def check_output(path: Path, force: bool, *, folder: bool = False) -> None:
    """Refuse an output before any work is done if it cannot or may not be written.

    Parameters
    ----------
    path
        The ``-o`` argument.
    force
        ``--force`` given: an existing file may be replaced.
    folder
        The output is a folder of several files (created if missing); without
        ``force`` an existing folder must be empty.

    Raises
    ------
    InputError
        The output exists (without ``--force``), is a folder where a file is expected
        (or the reverse), or its folder is missing or not writable.
    """
    if folder:
        if path.exists() and not path.is_dir():
            raise InputError("must be a folder for a procedure with several runs", path)
        if path.is_dir():
            if not force and any(path.iterdir()):
                raise InputError("folder is not empty (use --force to overwrite)", path)
            _check_writable(path)
            return
        parent = _nearest_existing(path)
        _check_writable(parent)
        return
    if path.is_dir():
        raise InputError("is a folder; give a file name", path)
    # The same rules as the atomic writer applies at the end (regular files only, links
    # and existing files need --force, the folder must exist), checked before any work.
    check_target(path, overwrite=force)
    parent = path.parent if str(path.parent) else Path(".")
    _check_writable(parent)


def _nearest_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if candidate.exists():
            if not candidate.is_dir():
                raise InputError("is not a folder", candidate)
            return candidate
    return Path(".")


def _check_writable(folder: Path) -> None:
    # os.access answers for the real user, as the write itself will be checked; a
    # write can still fail later (full disk), which the entry point reports as one line.
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError("folder is not writable", folder)


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def non_negative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {text}")
    return value


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def existing_file(text: str) -> Path:
    """argparse type: a path that exists and is a file."""
    path = Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"no such file: {text}")
    return path


def machine_description(text: str) -> Path:
    """argparse type: a machine description TOML, or the name of a shipped machine.

    A shipped machine's name stands for its operator's datasheet
    (:func:`hrt_gui.datasheets.datasheet_path`), what an operator of that machine has;
    never its truth file.
    """
    path = Path(text)
    if path.is_file():
        return path
    from hrt_gui.datasheets import datasheet_path

    try:
        return datasheet_path(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(f"no such file: {text}, and {exc}") from exc


def print_progress(fraction: float, message: str) -> None:
    """A plain progress line on stderr (overwritten in place on a terminal)."""
    end = "\r" if sys.stderr.isatty() and fraction < 1.0 else "\n"
    width = 30
    filled = round(fraction * width)
    sys.stderr.write(
        f"[{'#' * filled}{'.' * (width - filled)}] {fraction * 100:5.1f}% {message}{end}"
    )
    sys.stderr.flush()


def add_confirm_full_scale(parser: argparse.ArgumentParser) -> None:
    """Add ``--confirm-full-scale VOLTS``: admit a machine full scale above 10 V.

    The value must equal the machine's full scale, so the operator confirms that very
    number rather than switching the plausibility bound off.
    """
    parser.add_argument(
        "--confirm-full-scale",
        type=positive_float,
        metavar="VOLTS",
        help="confirm a drive full scale above 10 V (the machine's value, V)",
    )


def _pair(text: str) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return key.strip(), value.strip()


def _column_key(text: str) -> str | int:
    return int(text) if text.isdigit() else text


def add_import_options(parser: argparse.ArgumentParser) -> None:
    """Add the record import options, the same on every command that reads a record.

    :func:`import_options_from_args` turns them into one
    :class:`~hrt_gui.io.import_options.ImportOptions`. Without any, files are
    auto-detected; ``--import-profile NAME`` starts from a stored profile and the
    explicit options override it.
    """
    group = parser.add_argument_group(
        "record import options (CSV layout; --map/--unit/--flip also RPC III, TDMS, HDF5)"
    )
    group.add_argument(
        "--import-profile",
        metavar="NAME",
        help="stored import profile (user file $XDG_CONFIG_HOME/hrt_gui/import_profiles.json"
        " or the GUI's 'save as profile'); the options below override it",
    )
    group.add_argument("--delimiter", choices=("comma", "semicolon", "tab"), help="default: detect")
    group.add_argument("--decimal", choices=(".", ","), help="decimal mark (default: detect)")
    group.add_argument(
        "--skip-rows", type=int, default=None, help="lines to skip at the top (default 0)"
    )
    units = group.add_mutually_exclusive_group()
    units.add_argument("--units-row", dest="units_row", action="store_true", default=None)
    units.add_argument("--no-units-row", dest="units_row", action="store_false")
    group.add_argument(
        "--encoding", default=None, help="text encoding: utf-8 (default), latin-1, cp1252, ..."
    )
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


def import_options_from_args(args: argparse.Namespace) -> ImportOptions:
    """The import options of :func:`add_import_options`, a named profile merged first.

    Raises
    ------
    InputError
        An unknown profile, a broken profile file or contradictory options.
    """
    from hrt_gui.io.csv_import import CsvImportOptions
    from hrt_gui.io.import_options import ImportOptions, ProfileStore

    if args.skip_rows is not None and args.skip_rows < 0:
        raise InputError("must not be negative", location="argument --skip-rows")
    values: dict[str, Any] = {
        "delimiter": args.delimiter,
        "decimal": args.decimal,
        "skip_rows": args.skip_rows or 0,
        "units_row": args.units_row,
        **_typed_mapping(args),
        "time_column": None if args.time_column is None else _column_key(args.time_column),
        "sample_rate_Hz": args.sample_rate,
    }
    if args.encoding is not None:
        values["encoding"] = args.encoding
    try:
        explicit = ImportOptions(CsvImportOptions(**values), args.group, args.name)
    except InputError as exc:
        raise InputError(exc.reason, location="import options") from None
    if args.import_profile is None:
        return explicit
    return ProfileStore().get(args.import_profile).options.merged(explicit)


def _typed_mapping(args: argparse.Namespace) -> dict[str, Any]:
    """The channel mapping, unit overrides and sign flips typed as ``--map/--unit/--flip``."""
    return {
        "columns": {k: _column_key(v) for k, v in args.map},
        "units": dict(args.unit),
        "flip": tuple(args.flip),
    }


def read_record_arg(path: Path, args: argparse.Namespace) -> Record:
    """Read the record file ``path`` with the command's import options."""
    from hrt_gui.io.import_options import read_imported

    options = getattr(args, "_import_options", None)
    if options is None:
        options = args._import_options = import_options_from_args(args)
    _refuse_ignored_hdf5_options(Path(path), args)
    return read_imported(path, options)


def _refuse_ignored_hdf5_options(path: Path, args: argparse.Namespace) -> None:
    """Refuse ``--map``/``--unit``/``--flip`` an HDF5 record would silently ignore.

    An HDF5 record's channels are named and in SI; options apply to it only when they name
    its own channels (:func:`hrt_gui.io.channel_preview.maps_record_channels`), so a profile
    made for a controller's CSV does not flip a record twice. Typed on the command line,
    options that would be ignored are an error instead of a surprise.
    """
    from hrt_gui.io.channel_preview import HDF5_SUFFIXES, maps_record_channels
    from hrt_gui.io.csv_import import CsvImportOptions

    typed = _typed_mapping(args)
    if not any(typed.values()) or path.suffix.lower() not in HDF5_SUFFIXES:
        return
    explicit = CsvImportOptions(**typed)
    if not maps_record_channels(explicit):
        raise InputError(
            "--map/--unit/--flip apply to an HDF5 record only when --map names its own "
            "channels (time_s, drive_V, position_m, force_N, ...), e.g. "
            "--map force_N=force_N --flip force_N",
            location=str(path),
        )
