"""Least-squares plumbing shared by the model-based fitters: cancel/progress, edges."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hrt_gui.record import FloatArray
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report


def monitored(
    func: Callable[[FloatArray], FloatArray],
    progress: ProgressCallback | None,
    cancel: CancelToken | None,
    budget: int,
    start: float,
    end: float,
    message: str,
) -> Callable[[FloatArray], FloatArray]:
    """Wrap a residual function so every evaluation checks ``cancel`` and reports progress.

    Progress rises from ``start`` towards ``end`` as evaluations approach ``budget``
    (least squares rarely says in advance how many it will need).
    """
    count = [0]

    def wrapped(x: FloatArray) -> FloatArray:
        check(cancel)
        count[0] += 1
        report(progress, start + (end - start) * min(count[0] / budget, 1.0), message)
        return func(x)

    return wrapped


def fractional_delay(
    values: FloatArray, delay_samples: float, initial: float | None = None
) -> FloatArray:
    """``values`` delayed by a non-integer number of samples (linear interpolation).

    Before the start the signal is ``initial`` (default: its first value), as the
    model assumes steady state there. A continuous delay makes the least-squares cost
    smooth in the dead time; the result is rounded to the sample grid afterwards
    (eq. 25).
    """
    values = np.asarray(values, dtype=np.float64)
    before = values[0] if initial is None else float(initial)
    padded = np.concatenate(([before], values))
    index = np.arange(values.size, dtype=np.float64) - delay_samples
    # Sample -1 of ``padded`` is the value before the start; interp holds it further back.
    return np.interp(index, np.arange(-1, values.size, dtype=np.float64), padded)


def drive_edges(drive_V: FloatArray) -> list[tuple[int, int, float]]:
    """Steps of a piecewise-constant drive: ``(first, last, change)`` sample ranges.

    Consecutive samples that change the drive form one edge (a ramped step counts as
    one); changes below 0.1 % of the drive's peak are ignored as noise.
    """
    drive = np.asarray(drive_V, dtype=np.float64)
    diff = np.diff(drive)
    peak = float(np.max(np.abs(drive))) if drive.size else 0.0
    moving = np.abs(diff) > max(1e-3 * peak, 1e-9)
    edges: list[tuple[int, int, float]] = []
    i = 0
    while i < moving.size:
        if moving[i]:
            j = i
            while (
                j + 1 < moving.size and moving[j + 1] and np.sign(diff[j + 1]) == np.sign(diff[i])
            ):
                j += 1
            edges.append((i, j + 1, float(drive[j + 1] - drive[i])))
            i = j + 1
        else:
            i += 1
    return edges
