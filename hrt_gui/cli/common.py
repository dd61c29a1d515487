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

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import check_target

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
