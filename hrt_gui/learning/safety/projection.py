"""Projection of a drive onto the safe set of :func:`~hrt_gui.learning.safety.checks.check_drive`.

An addition to the paper (docs/beyond-the-paper.md, "Limits inside the update"): the paper
adds the filtered correction of eq. 28 to the previous drive and leaves the limits to the
machine; a drive that asks for 15 V only hides what the valve will do (the servo
amplifier saturates at full scale). Here every learning method, and ``--clip``, maps its
candidate drive onto the set of drives that pass the five checks of
:mod:`hrt_gui.learning.safety.checks`:

1. non-finite samples become the previous drive's (0 V without one);
2. outside the profiling window the previous drive is restored bit for bit;
3. where the change ``new - previous`` steps at a window edge by more than the edge-step
   limit, it is faded in (out) over :data:`EDGE_FADE_S` by a raised cosine that is exactly
   zero on the edge sample;
4. the amplitude is clipped to the limit (a convex combination of two drives within the
   limit stays within it, so the fade never breaks it);
5. the slew rate is limited inside the window with the outside samples and the edge
   samples held (:func:`_slew_project`): a forward pass that never leaves the set of values
   from which the window's end is still reachable, the same pass on the reversed drive,
   and their mean (both are safe and the safe set is convex, so the mean is safe and has
   no lag in either direction).

Whenever the previous drive itself passes :func:`check_drive` (without a previous drive
of its own), the result passes :func:`check_drive` against it for every finite or
non-finite input drive, window and limits (property test
``tests/learning/test_projection_property.py``).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from hrt_gui._jit import njit
from hrt_gui.record import FloatArray


class DriveLimits(Protocol):
    """What the projection reads of :class:`hrt_gui.learning.safety.checks.DriveLimits`.

    A protocol, because the safety module imports this one (its ``clip_drive`` projects).
    """

    @property
    def amplitude_V(self) -> float: ...

    @property
    def edge_step_V(self) -> float: ...

    @property
    def max_slew_V_s(self) -> float | None: ...


#: Length of the fade of a change that steps at a window edge, s (as the methods' taper).
EDGE_FADE_S = 0.001
#: Margin on the limits the projection aims at, relative: the mean of the forward and the
#: backward pass and the fade are rounded in the last digit, and the checks of
#: :mod:`hrt_gui.learning.safety.checks` have no tolerance on the edge step.
MARGIN = 1e-9


def window_indices(time_s: FloatArray, window: tuple[float, float] | None) -> tuple[int, int]:
    """First and last sample index inside the window (``last < first`` when it is empty).

    Same membership as :func:`~hrt_gui.learning.safety.checks.window_mask` (``start <= t <= end``)
    for a sorted axis; :func:`~hrt_gui.learning.safety.checks.check_drive` judges the edges at
    these very samples.
    """
    if window is None:
        return 0, time_s.size - 1
    first = int(np.searchsorted(time_s, window[0], side="left"))
    last = int(np.searchsorted(time_s, window[1], side="right")) - 1
    return first, last


@njit
def _forward_envelope(
    x: FloatArray,
    low: FloatArray,
    high: FloatArray,
    step: float,
    anchor_before: float,
    has_before: bool,
    anchor_after: float,
    has_after: bool,
) -> FloatArray:  # pragma: no cover - compiled
    """Slew-limited copy of ``x`` within per-sample bounds, ends anchored if given."""
    n = x.size
    reach_low = np.empty(n)
    reach_high = np.empty(n)
    # Backward reachability: the values at sample i from which every later bound (and
    # the anchor after the window) can still be met with steps of at most ``step``.
    lo = anchor_after if has_after else -np.inf
    hi = anchor_after if has_after else np.inf
    for i in range(n - 1, -1, -1):
        lo = max(low[i], lo - step)
        hi = min(high[i], hi + step)
        if lo > hi:
            mid = 0.5 * (lo + hi)
            lo = mid
            hi = mid
        reach_low[i] = lo
        reach_high[i] = hi
    y = np.empty(n)
    prev = anchor_before
    for i in range(n):
        lo = reach_low[i]
        hi = reach_high[i]
        if has_before or i > 0:
            lo = max(lo, prev - step)
            hi = min(hi, prev + step)
        if lo > hi:
            # Infeasible (an unsafe previous drive): stay as close as the slew allows.
            lo = hi = min(max(0.5 * (lo + hi), prev - step), prev + step)
        y[i] = min(max(x[i], lo), hi)
        prev = y[i]
    return y


def _slew_project(
    x: FloatArray,
    low: FloatArray,
    high: FloatArray,
    step: float,
    before: float | None,
    after: float | None,
) -> FloatArray:
    """Mean of the forward and the backward slew-limited passes (see the module docstring)."""
    has_before, has_after = before is not None, after is not None
    b = 0.0 if before is None else float(before)
    a = 0.0 if after is None else float(after)
    forward = _forward_envelope(x, low, high, step, b, has_before, a, has_after)
    backward = _forward_envelope(
        x[::-1].copy(), low[::-1].copy(), high[::-1].copy(), step, a, has_after, b, has_before
    )[::-1]
    mean = 0.5 * (forward + backward)
    return np.minimum(np.maximum(mean, low), high)


def _fade(count: int, samples: int) -> FloatArray:
    """Raised-cosine fade-in weights: 0 on the first sample, 1 after ``samples``."""
    k = max(1, min(samples, count - 1))
    weights = np.ones(count)
    weights[:k] = np.sin(0.5 * np.pi * np.arange(k) / k) ** 2
    return weights


def project_drive(
    drive_V: FloatArray,
    previous_V: FloatArray | None,
    time_s: FloatArray,
    window: tuple[float, float] | None,
    limits: DriveLimits,
    *,
    fade_s: float = EDGE_FADE_S,
) -> tuple[FloatArray, list[str]]:
    """The drive projected onto the safe set, and what the projection changed.

    Parameters
    ----------
    drive_V
        The candidate drive, V (any values, also non-finite).
    previous_V
        The drive it improves on the same grid, or ``None`` for a first drive (then the
        whole drive may change and there are no edges).
    time_s
        The drive's time axis (sorted, uniform).
    window
        Profiling window ``(start_s, end_s)`` (``None``: the whole drive).
    limits
        The limits of :func:`~hrt_gui.learning.safety.checks.check_drive`.
    fade_s
        Length of the edge fade, s.

    Returns
    -------
    (drive_V, changes)
        The projected drive and one phrase per kind of change (empty if none).
    """
    x = np.array(drive_V, dtype=np.float64, copy=True)
    time_s = np.asarray(time_s, dtype=np.float64)
    n = x.size
    dt = float(time_s[1] - time_s[0]) if n > 1 else 1.0
    changes: list[str] = []
    base = None if previous_V is None else np.asarray(previous_V, dtype=np.float64)
    bad = ~np.isfinite(x)
    if np.any(bad):
        x[bad] = 0.0 if base is None else base[bad]
        changes.append(f"{int(bad.sum())} non-finite samples replaced")
    if base is None:
        first, last = 0, n - 1
    else:
        first, last = window_indices(time_s, window)
        outside = np.ones(n, dtype=bool)
        outside[first : last + 1] = False
        moved = outside & (x != base)
        if np.any(moved):
            x[moved] = base[moved]
            changes.append(f"{int(moved.sum())} samples outside the window restored")
    if last < first:
        return x, changes
    part = slice(first, last + 1)
    amplitude = limits.amplitude_V * (1.0 - MARGIN)
    low = np.full(last + 1 - first, -amplitude)
    high = np.full(last + 1 - first, amplitude)
    if base is not None:
        old = base[part]
        # The previous drive is the reference: a sample it already holds is never unsafe.
        low = np.minimum(low, old)
        high = np.maximum(high, old)
        edge = limits.edge_step_V * (1.0 - MARGIN)
        change = x[part] - old
        count = change.size
        samples = max(1, round(fade_s / dt))
        faded = []
        if abs(change[0]) > edge:
            change *= _fade(count, samples)
            faded.append("start")
        if abs(change[-1]) > edge:
            change *= _fade(count, samples)[::-1]
            faded.append("end")
        if faded:
            x[part] = old + change
            changes.append(
                f"change faded in over {samples} samples at the window {' and '.join(faded)}"
            )
        for index in (0, count - 1):
            low[index] = max(low[index], old[index] - edge)
            high[index] = min(high[index], old[index] + edge)
    inside = x[part]
    clipped = np.minimum(np.maximum(inside, low), high)
    over = clipped != inside
    if np.any(over):
        changes.append(
            f"{int(over.sum())} samples clipped to ±{limits.amplitude_V:g} V"
            f" (peak {float(np.max(np.abs(inside))):.4g} V)"
        )
    if limits.max_slew_V_s is not None and clipped.size:
        step = limits.max_slew_V_s * dt * (1.0 - MARGIN)
        before = float(x[first - 1]) if first > 0 else None
        after = float(x[last + 1]) if last + 1 < n else None
        ends_before = [] if before is None else [before]
        ends_after = [] if after is None else [after]
        joined = np.concatenate((ends_before, clipped, ends_after))
        # Judged without the margin, so a drive projected once is left as it is.
        slew_step = limits.max_slew_V_s * dt
        if joined.size > 1 and float(np.max(np.abs(np.diff(joined)))) > slew_step:
            limited = _slew_project(clipped, low, high, step, before, after)
            count = int(np.count_nonzero(limited != clipped))
            clipped = limited
            changes.append(f"{count} samples slew-limited to {limits.max_slew_V_s:g} V/s")
    x[part] = clipped
    return x, changes
