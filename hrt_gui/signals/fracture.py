"""The specimen's hit and fracture in a measured force: one detector for every consumer.

A high-rate tensile test shows in the load cell as: noise around zero during the run-up,
the **hit** (the grips take the specimen; the force rises through the threshold of the
paper's eq. 35 window), loading with the load cell's and grip's ringing superposed (1.5-5
kHz, 2-30 % of critical damping), and the **break**: the specimen force collapses within
microseconds and the load cell rings freely about zero. Figure 2 of the paper shades the
test from hit to break ("the velocity after the test is irrelevant").

:func:`detect_fracture` finds both instants, robust to the ringing, to sensor noise and to
logging rates from 2 to 50 kHz:

1. **Smoothing without moving the edge.** A running median over
   :data:`RINGING_MEDIAN_S` (about one ringing period, short against a ductile
   specimen's loading) takes most of the ringing out and keeps a step in place; the
   peak of the median is the specimen's peak force, and the last sample where the median
   holds half of it is a first estimate of the break.
2. **The collapse among the ringing.** Near that estimate, every downward crossing of
   half the local loading level by the raw force is a candidate; the break is the one
   with the largest drop of the mean force over :data:`DROP_WINDOW_S` (before minus
   after; the earliest of those within :data:`COLLAPSE_SHARE` of the largest). Ringing
   crossings have a small drop (the force swings about the same level), the collapse a
   large one (about the whole loading level, since the load cell then rings about
   zero). The crossing instant is interpolated linearly between samples.
3. **The hit** is the first upward crossing of the threshold by the raw force after
   which the median force also exceeds the threshold (a noise spike does not qualify),
   interpolated between samples.

The break instant so found is the instant the load cell's force has fallen to half: it
lags the specimen's own collapse by a part of the ringing period (tens of µs).
At coarse logging (sample interval above :data:`COARSE_INTERVAL_S`, e.g. 2 kHz) the
sample after the collapse shows the free ringing at an unknown phase and a brittle
specimen's loading spans one or two samples: both instants are then taken midway between
the samples either side, known to within half an interval (0.25 ms at 2 kHz) plus the
load cell's lag (:attr:`FractureEvents.resolution_s`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrt_gui.errors import RecordContentError
from hrt_gui.record import FloatArray
from hrt_gui.signals.running import running_median

#: Force threshold of the test window (eq. 35), N: the hit is where the force rises above it.
DEFAULT_HIT_THRESHOLD_N = 1000.0
#: Running median for the peak and the first break estimate, s: about one period of the
#: grip/load-cell ringing (1.5-5 kHz) and shorter than the ~0.7 ms a 3 mm specimen is
#: loaded at 5 m/s.
RINGING_MEDIAN_S = 0.5e-3
#: Window either side of a candidate crossing over which the force drop is measured, s.
DROP_WINDOW_S = 0.4e-3
#: Sample intervals above this (s) are coarse: instants are then taken midway between
#: the samples either side of the event instead of interpolated (below 6.7 kHz).
COARSE_INTERVAL_S = 0.15e-3
#: Crossing level, as a share of the loading level, at coarse sampling (0.5 otherwise).
COARSE_CROSSING_SHARE = 0.75
#: A candidate crossing whose drop is at least this share of the largest counts as the
#: collapse; the earliest such one is taken.
COLLAPSE_SHARE = 0.7
#: Candidate crossings are searched this far (s) either side of the median's estimate.
SEARCH_WINDOW_S = 1.0e-3


@dataclass(frozen=True)
class FractureEvents:
    """Hit and break of a specimen test, found in its force record.

    Attributes
    ----------
    hit_s
        Instant the force rises above the threshold (the grips take the specimen), s.
    break_s
        Instant the force collapses after the peak (the fracture), s; NaN if the
        specimen still carries load at the end of the record.
    peak_N
        Peak force the specimen carried, N (of the running median: without the ringing).
    confidence
        0-1: the force drop at the break as a share of the peak (1: the force falls
        from the full peak to zero), times 0 if no break was found.
    hit_index, break_index
        Last sample before the hit, last loaded sample before the break (``-1`` if no
        break): the sample ranges of the test.
    resolution_s
        Sample interval of the record, s: below about 0.2 ms the instants are
        interpolated to tens of µs; above, to within about one interval.
    """

    hit_s: float
    break_s: float
    peak_N: float
    confidence: float
    hit_index: int
    break_index: int
    resolution_s: float

    @property
    def broke(self) -> bool:
        """Whether a fracture was found."""
        return self.break_index >= 0

    @property
    def loading_s(self) -> float:
        """Hit to break, s (the paper's "total loading period"); NaN without a break."""
        return self.break_s - self.hit_s

    def as_dict(self) -> dict[str, float | int]:
        """Plain dictionary for JSON output."""
        return {
            "hit_s": self.hit_s,
            "break_s": self.break_s,
            "peak_N": self.peak_N,
            "confidence": self.confidence,
        }


def ringing_median(force_N: FloatArray, sample_rate_Hz: float, length_s: float) -> FloatArray:
    """The force through a running median of ``length_s``.

    Unfiltered when ``length_s`` spans fewer than 3 samples: at low logging rates a
    median of 3 would be longer than a brittle specimen's whole loading.
    """
    force = np.asarray(force_N, dtype=np.float64)
    width = round(length_s * sample_rate_Hz) | 1
    if 3 <= width < force.size:
        return running_median(force, width)  # ndimage's median_filter, mode "nearest"
    return force


def _window(rate: float) -> int:
    """Samples of :data:`DROP_WINDOW_S`, at least 3 (a mean over fewer is one ringing sample)."""
    return max(3, round(DROP_WINDOW_S * rate))


def detect_fracture(
    time_s: FloatArray,
    force_N: FloatArray,
    threshold_N: float = DEFAULT_HIT_THRESHOLD_N,
    source: str | None = None,
) -> FractureEvents:
    """Hit and break instants of a specimen test (see the module docstring).

    Parameters
    ----------
    time_s
        Sample instants, s (uniform).
    force_N
        Measured (load-cell) force, N; tension positive.
    threshold_N
        Hit threshold, N (the eq. 35 window threshold).
    source
        Record name for error messages.

    Raises
    ------
    RecordContentError
        If the force never rises above the threshold.
    """
    t = np.asarray(time_s, dtype=np.float64)
    f = np.asarray(force_N, dtype=np.float64)
    if t.size < 3 or t.size != f.size:
        raise RecordContentError("a fracture needs at least 3 force samples", source)
    dt = float((t[-1] - t[0]) / (t.size - 1))
    rate = 1.0 / dt
    above = f > threshold_N
    if not np.any(above):
        raise RecordContentError(
            f"no force above the threshold of {threshold_N:g} N (peak {np.max(f):.4g} N)",
            source,
        )
    smooth = ringing_median(f, rate, RINGING_MEDIAN_S)
    if np.max(smooth) <= threshold_N:
        smooth = f  # a loading shorter than the median: the raw force is all there is
    i_peak = int(np.argmax(smooth))
    peak = float(smooth[i_peak])
    hit_index, hit_s = _hit(t, f, smooth, threshold_N, i_peak)

    loaded = np.flatnonzero(smooth[i_peak:] >= 0.5 * peak)
    j = i_peak + int(loaded[-1])
    tail = f[j + 1 :]
    if tail.size == 0 or np.median(tail[: _window(rate)]) > 0.5 * peak:
        return FractureEvents(hit_s, math.nan, peak, 0.0, hit_index, -1, dt)
    k, drop = _collapse(f, j, hit_index, rate)
    if dt > COARSE_INTERVAL_S:
        # The sample after the collapse shows the free ringing at an unknown phase, so
        # interpolating to it means nothing: the midpoint bounds the error by dt / 2.
        frac = 0.5
    else:
        level = 0.5 * _level(f, k, hit_index, rate)
        a, b = f[k - 1], f[k]
        frac = (a - level) / (a - b) if a > level > b else 0.5
    break_s = float(t[k - 1] + frac * dt)
    # The peak again, from medians whose window lies before the collapse: a window
    # straddling it mixes loading crests with the free ringing.
    half_width = round(RINGING_MEDIAN_S * rate) // 2
    before = smooth[hit_index + 1 : k - half_width]
    if before.size:
        peak = float(np.max(before))
    confidence = float(min(max(drop / peak, 0.0), 1.0)) if peak > 0 else 0.0
    return FractureEvents(hit_s, break_s, peak, confidence, hit_index, k - 1, dt)


def _hit(
    t: FloatArray, f: FloatArray, smooth: FloatArray, threshold_N: float, i_peak: int
) -> tuple[int, float]:
    """Last sample before the hit and the interpolated threshold crossing."""
    ups = np.flatnonzero((f[1:] > threshold_N) & (f[:-1] <= threshold_N)) + 1
    ups = ups[ups <= i_peak]
    sustained = np.flatnonzero(smooth[: i_peak + 1] > threshold_N)
    first_loaded = int(sustained[0]) if sustained.size else i_peak
    # The crossing that leads into the loading: the last upward crossing before the
    # median force is above the threshold (earlier ones are noise or pre-load spikes).
    candidates = ups[ups <= first_loaded]
    if candidates.size == 0:
        k = int(ups[0]) if ups.size else max(1, first_loaded)
    else:
        k = int(candidates[-1])
    if k == 0 or f[k - 1] > threshold_N:
        return max(k - 1, 0), float(t[k])
    if t[k] - t[k - 1] > COARSE_INTERVAL_S:
        # The force rises within ~0.2 ms: at coarse sampling the sample after the
        # crossing already shows the load, so the midpoint is the better estimate.
        return k - 1, float(0.5 * (t[k - 1] + t[k]))
    a, b = f[k - 1], f[k]
    return k - 1, float(t[k - 1] + (threshold_N - a) / (b - a) * (t[k] - t[k - 1]))


def _level(f: FloatArray, k: int, hit_index: int, rate: float) -> float:
    """Loading level just before sample ``k``: mean force over the drop window (after the hit)."""
    n = _window(rate)
    lo = max(hit_index + 1, k - n)
    return float(np.mean(f[lo:k])) if k > lo else float(f[max(k - 1, 0)])


def _collapse(f: FloatArray, j: int, hit_index: int, rate: float) -> tuple[int, float]:
    """First sample after the collapse near ``j`` and the force drop across it, N.

    Candidates are the downward crossings of half the local loading level within
    :data:`SEARCH_WINDOW_S` of ``j``; the collapse is the one whose mean force over
    :data:`DROP_WINDOW_S` falls most.
    """
    n = _window(rate)
    reach = max(2, round(SEARCH_WINDOW_S * rate))
    # At coarse sampling the first sample after the collapse shows the free ringing at
    # any phase, often still above half the load: a higher crossing level catches it.
    share = COARSE_CROSSING_SHARE if 1.0 / rate > COARSE_INTERVAL_S else 0.5
    candidates: list[tuple[int, float]] = []
    for k in range(max(hit_index + 2, j - reach), min(f.size, j + reach + 1)):
        before = _level(f, k, hit_index, rate)
        if f[k - 1] >= share * before > f[k]:
            candidates.append((k, before - float(np.mean(f[k : k + n]))))
    if not candidates:
        k = min(j + 1, f.size - 1)
        return k, _level(f, k, hit_index, rate) - float(np.mean(f[k : k + n]))
    # The earliest crossing that drops nearly as much as the largest: a crossing a little
    # later can score higher only because its "before" window already holds the
    # collapse's first samples.
    best = max(drop for _, drop in candidates)
    return next((k, drop) for k, drop in candidates if drop >= COLLAPSE_SHARE * best)
