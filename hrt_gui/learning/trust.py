"""The trust region on a correction: a smaller step towards the drive a method computed.

After a shot that came out worse than the best run so far, the next drive is learnt from
the best run (:mod:`hrt_gui.learning.base_run`, policy ``"trust"``) and its change is
scaled by :func:`~hrt_gui.learning.base_run.trust_scale`. A scaled change stays safe: the
drive ``previous + s·(new - previous)`` with ``0 < s ≤ 1`` lies between two drives that
pass :func:`~hrt_gui.learning.safety.checks.check_drive` (amplitude, slew, window and edge
checks are all convex), and it is checked again all the same.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hrt_gui.learning.safety.checks import DriveLimits, check_drive
from hrt_gui.learning.settings import IterationResult, default_limits
from hrt_gui.record import DriveSignal


def shrink_result(
    result: IterationResult,
    previous: DriveSignal,
    scale: float,
    limits: DriveLimits | None = None,
) -> IterationResult:
    """The result with its change scaled by ``scale`` (1 returns ``result`` itself).

    Parameters
    ----------
    result
        An iteration's result computed from ``previous``.
    previous
        The drive the result improves.
    scale
        Factor in (0, 1] on the change.
    limits
        Limits of the re-check (default: ±full scale of the drive and the default slew).
    """
    if scale == 1.0:
        return result
    if not 0.0 < scale < 1.0:
        raise ValueError(f"trust scale must be in (0, 1], got {scale}")
    old = np.asarray(previous.drive_V, dtype=np.float64)
    change = scale * (np.asarray(result.drive.drive_V, dtype=np.float64) - old)
    # Outside the window the change is exactly zero, so the drive stays bit-identical there.
    drive = DriveSignal(previous.time_s, old + change, dict(result.drive.metadata))
    if limits is None:
        full_scale = float(result.drive.metadata.get("drive_full_scale_V", 10.0))
        limits = default_limits(full_scale)
    report = check_drive(drive, previous, result.window, limits)
    report.projected = list(result.safety.projected)
    details = {**result.details, "trust_scale": scale}
    return dataclasses.replace(
        result, drive=drive, correction=change, safety=report, details=details
    )
