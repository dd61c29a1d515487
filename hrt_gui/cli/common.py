"""Argument types and helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path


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
