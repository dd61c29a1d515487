"""Where the test is in a record: hit − margin … break + margin (Qt-free).

The plots open zoomed to the specimen test, which is a few milliseconds of a record of
tens of milliseconds. Hit and break are read from the force signal alone: the hit is
the first sample above a threshold (the 1 kN of eq. 35's loading window), the break the
first sample after the peak where the force has collapsed below a fraction of the
peak. This is a deliberately thin function with the signature a shared fracture
detector can take over.
"""

from __future__ import annotations

import numpy as np

#: Margin either side of hit and break (the operator sees the run-up and the ringing).
MARGIN_S = 5e-3
#: Force above which the specimen is loaded (the loading threshold of eq. 35).
THRESHOLD_N = 1e3
#: The force has collapsed once it fell below this fraction of the peak.
COLLAPSE_FRACTION = 0.2


def hit_and_break_s(
    time_s: np.ndarray,
    force_N: np.ndarray,
    threshold_N: float = THRESHOLD_N,
    collapse_fraction: float = COLLAPSE_FRACTION,
) -> tuple[float, float] | None:
    """Instants of the hit and of the break, or None when the force never loads.

    Parameters
    ----------
    time_s, force_N
        The record's time and force (same length).
    threshold_N
        Force above which the specimen counts as loaded.
    collapse_fraction
        The break is the first sample after the peak below this fraction of the peak
        (and below ``threshold_N`` if that is higher); without a collapse the last
        loaded sample.
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    force = np.abs(np.asarray(force_N, dtype=np.float64))
    if time_s.size == 0 or time_s.size != force.size:
        return None
    loaded = np.flatnonzero(force > threshold_N)
    if loaded.size == 0:
        return None
    hit = int(loaded[0])
    peak = hit + int(np.argmax(force[hit:]))
    level = max(collapse_fraction * float(force[peak]), threshold_N)
    after = np.flatnonzero(force[peak:] < level)
    broken = peak + int(after[0]) if after.size else int(loaded[-1])
    return float(time_s[hit]), float(time_s[broken])


def zoom_to_test_s(
    time_s: np.ndarray,
    force_N: np.ndarray,
    margin_s: float = MARGIN_S,
    threshold_N: float = THRESHOLD_N,
) -> tuple[float, float] | None:
    """The time range that shows the test: hit − margin … break + margin, in the record."""
    events = hit_and_break_s(time_s, force_N, threshold_N)
    if events is None:
        return None
    t = np.asarray(time_s, dtype=np.float64)
    return max(float(t[0]), events[0] - margin_s), min(float(t[-1]), events[1] + margin_s)


def union(spans: list[tuple[float, float] | None]) -> tuple[float, float] | None:
    """The range covering every given span (None when there is none)."""
    found = [s for s in spans if s is not None]
    if not found:
        return None
    return min(s[0] for s in found), max(s[1] for s in found)
