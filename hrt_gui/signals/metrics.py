"""The test window and the velocity error metrics of eq. 35.

:func:`velocity_errors` is eq. 35 as written (every sample above the force threshold);
:func:`trial_errors` adds the same figures over the test itself, from the hit to the
break that :func:`hrt_gui.signals.fracture.detect_fracture` finds, and the velocity
overshoot after the break.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrt_gui.errors import RecordContentError
from hrt_gui.record import FloatArray
from hrt_gui.signals.fracture import FractureEvents, detect_fracture
from hrt_gui.signals.running import running_median

DEFAULT_FORCE_THRESHOLD_N = 1000.0
#: Length of the running median that takes the load cell's ringing out of a force peak,
#: s: a few periods of the grip/load-cell ringing (kHz), short against the loading; a
#: median keeps the fracture edge (a low-pass overshoots it).
SPECIMEN_FORCE_MEDIAN_S = 1.0e-3


def specimen_peak_force(force_N: FloatArray, sample_rate_Hz: float) -> float:
    """Peak force the specimen carried, N: the load-cell peak without its ringing.

    The raw load-cell peak includes the ringing the impact excites (on the virtual
    machine 68 kN for a 50 kN specimen at 5 m/s), so the peak is taken of a running
    median over :data:`SPECIMEN_FORCE_MEDIAN_S` of the force up to the fracture
    (:func:`fracture_index`). Without the cut the median window reaches past the break
    into the unloaded samples and a specimen whose force rises until it breaks reads low
    (a brittle specimen with a 2.6 ms test at 10 kHz: 44 kN for 59 kN).
    """
    force = np.asarray(force_N, dtype=np.float64)
    if force.size == 0:
        return float("nan")
    loaded = force[: fracture_index(force, sample_rate_Hz) + 1]
    return float(np.max(_without_ringing(loaded, sample_rate_Hz)))


def _without_ringing(force_N: FloatArray, sample_rate_Hz: float) -> FloatArray:
    """The force through the running median of :data:`SPECIMEN_FORCE_MEDIAN_S`."""
    force = np.asarray(force_N, dtype=np.float64)
    width = round(SPECIMEN_FORCE_MEDIAN_S * sample_rate_Hz) | 1
    if 3 <= width < force.size:
        return running_median(force, width)  # ndimage's median_filter, mode "nearest"
    return force


def loading_mask(force_N: FloatArray, threshold_N: float = DEFAULT_FORCE_THRESHOLD_N) -> FloatArray:
    """Samples that belong to the test: measured force above the threshold (eq. 35)."""
    return np.asarray(force_N) > threshold_N


def loading_window(
    time_s: FloatArray,
    force_N: FloatArray,
    threshold_N: float = DEFAULT_FORCE_THRESHOLD_N,
    source: str | None = None,
) -> tuple[float, float]:
    """First and last instant (s) at which the force exceeds the threshold.

    Raises
    ------
    RecordContentError
        If the force never exceeds the threshold.
    """
    mask = loading_mask(force_N, threshold_N)
    if not np.any(mask):
        raise RecordContentError(
            f"no force above the threshold of {threshold_N:g} N (peak {np.max(force_N):.4g} N)",
            source,
        )
    index = np.flatnonzero(mask)
    return float(time_s[index[0]]), float(time_s[index[-1]])


@dataclass(frozen=True)
class ErrorMetrics:
    """Velocity tracking errors over the test window (eq. 35)."""

    e_max_m_s: float
    e_mean_m_s: float
    n_samples: int
    window_start_s: float
    window_end_s: float

    def as_dict(self) -> dict[str, float | int]:
        """Plain dictionary for JSON output."""
        return {
            "e_max_m_s": self.e_max_m_s,
            "e_mean_m_s": self.e_mean_m_s,
            "n_samples": self.n_samples,
            "window_start_s": self.window_start_s,
            "window_end_s": self.window_end_s,
        }


def velocity_errors(
    time_s: FloatArray,
    velocity_m_s: FloatArray,
    target_m_s: FloatArray | float,
    force_N: FloatArray,
    threshold_N: float = DEFAULT_FORCE_THRESHOLD_N,
    source: str | None = None,
    *,
    until_fracture: bool = False,
) -> ErrorMetrics:
    """e_max and e_mean of eq. 35 over the samples with ``force_N > threshold_N``.

    ``e_max = max |U - U_target|`` and ``e_mean = (1/n) Σ |U - U_target|`` over the n
    samples of the test window.

    With ``until_fracture`` only the test samples up to the fracture count
    (:func:`fracture_index`; for the window from hit to break see :func:`trial_errors`).
    Eq. 35 counts every sample whose measured force exceeds the threshold, and after a
    strong specimen breaks the load cell rings above 1 kN for a few milliseconds while
    the released piston surges. The paper treats that period as outside the test ("the
    velocity after the test is irrelevant", Figure 2's shading from hit to break); this
    figure is eq. 35 restricted to it, shown beside eq. 35, never instead of it.

    Raises
    ------
    RecordContentError
        If the force never exceeds the threshold.
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    force = np.asarray(force_N, dtype=np.float64)
    loading_window(time_s, force, threshold_N, source)  # refuses a record without a test
    mask = loading_mask(force, threshold_N)
    if not until_fracture:
        return _errors_over(time_s, velocity_m_s, target_m_s, mask)
    rate = (time_s.size - 1) / (time_s[-1] - time_s[0]) if time_s.size > 1 else 1.0
    last = fracture_index(force, rate)
    mask &= np.arange(force.size) <= last
    if not np.any(mask):
        raise RecordContentError(
            f"no sample above {threshold_N:g} N before the fracture at {time_s[last]:.4g} s",
            source,
        )
    return _errors_over(time_s, velocity_m_s, target_m_s, mask)


def record_errors(
    time_s: FloatArray,
    velocity_m_s: FloatArray,
    target_m_s: FloatArray | float,
    force_N: FloatArray,
    threshold_N: float = DEFAULT_FORCE_THRESHOLD_N,
    source: str | None = None,
) -> tuple[ErrorMetrics, ErrorMetrics]:
    """The two error figures every report of a test shows: eq. 35 as written, and over the test.

    ``(eq35, test)`` of :func:`trial_errors`: the figures of the paper's Table 1 (every
    sample above the threshold, the load cell's ringing after the break included) and
    the headline figures over the test itself, from the hit to the break. Every command,
    panel and report takes both from here, so one record gives one pair of figures.

    Raises
    ------
    RecordContentError
        If the force never exceeds the threshold.
    """
    errors = trial_errors(time_s, velocity_m_s, target_m_s, force_N, threshold_N, source)
    return errors.eq35, errors.hit_to_break


def _errors_over(
    time_s: FloatArray,
    velocity_m_s: FloatArray,
    target_m_s: FloatArray | float,
    mask: FloatArray,
) -> ErrorMetrics:
    """e_max, e_mean (eq. 35) over the samples of ``mask`` (at least one)."""
    velocity = np.asarray(velocity_m_s, dtype=np.float64)
    target = np.broadcast_to(np.asarray(target_m_s, dtype=np.float64), velocity.shape)
    error = np.abs(velocity[mask] - target[mask])
    index = np.flatnonzero(mask)
    return ErrorMetrics(
        e_max_m_s=float(error.max()),
        e_mean_m_s=float(error.mean()),
        n_samples=int(index.size),
        window_start_s=float(time_s[index[0]]),
        window_end_s=float(time_s[index[-1]]),
    )


def fracture_index(force_N: FloatArray, sample_rate_Hz: float) -> int:
    """Index of the last loaded sample before the fracture.

    The last sample before the force collapse found by
    :func:`hrt_gui.signals.fracture.detect_fracture` (robust to the load cell's ringing,
    noise and the logging rate). After it the specimen carries nothing; what the load
    cell reads then is its own ringing. Without a collapse (the specimen still carries
    load at the end), the last sample.
    """
    force = np.asarray(force_N, dtype=np.float64)
    time_s = np.arange(force.size) / float(sample_rate_Hz)
    events = detect_fracture(time_s, force, threshold_N=_hit_threshold(force))
    return events.break_index if events.broke else force.size - 1


def _hit_threshold(force: FloatArray) -> float:
    """Threshold for :func:`fracture_index`, which has none: eq. 35's, or less for small tests."""
    peak = float(np.max(force)) if force.size else 0.0
    return min(DEFAULT_FORCE_THRESHOLD_N, 0.1 * peak) if peak > 0 else DEFAULT_FORCE_THRESHOLD_N


#: Time after the break over which the post-break overshoot is taken, s: the released
#: piston surges within a few ms (the valve's delay and the oil column's quarter period).
POST_BREAK_WINDOW_S = 10.0e-3


@dataclass(frozen=True)
class TrialErrors:
    """Velocity errors of one specimen test: eq. 35 as written, and over the test itself.

    Attributes
    ----------
    eq35
        e_max, e_mean of eq. 35 over every sample whose force exceeds the threshold
        (:func:`velocity_errors`), unchanged.
    hit_to_break
        The same figures over the test itself, from the hit to the break of
        :attr:`fracture` (Figure 2's shading): eq. 35's window also counts the load
        cell's ringing above the threshold after the break, when the piston surges.
    post_break_overshoot_m_s
        Peak velocity within :data:`POST_BREAK_WINDOW_S` after the break minus the
        target there, m/s (NaN without a break).
    fracture
        Hit, break, peak force and confidence (:func:`~hrt_gui.signals.fracture.detect_fracture`).
    """

    eq35: ErrorMetrics
    hit_to_break: ErrorMetrics
    post_break_overshoot_m_s: float
    fracture: FractureEvents

    def as_dict(self) -> dict[str, object]:
        """Plain dictionary for JSON output."""
        return {
            "eq35": self.eq35.as_dict(),
            "hit_to_break": self.hit_to_break.as_dict(),
            "post_break_overshoot_m_s": self.post_break_overshoot_m_s,
            "fracture": self.fracture.as_dict(),
        }


def trial_errors(
    time_s: FloatArray,
    velocity_m_s: FloatArray,
    target_m_s: FloatArray | float,
    force_N: FloatArray,
    threshold_N: float = DEFAULT_FORCE_THRESHOLD_N,
    source: str | None = None,
) -> TrialErrors:
    """Eq. 35's errors, the errors from hit to break and the post-break overshoot.

    Raises
    ------
    RecordContentError
        If the force never exceeds the threshold.
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    velocity = np.asarray(velocity_m_s, dtype=np.float64)
    target = np.broadcast_to(np.asarray(target_m_s, dtype=np.float64), velocity.shape)
    eq35 = velocity_errors(time_s, velocity, target, force_N, threshold_N, source)
    events = detect_fracture(time_s, force_N, threshold_N, source)
    end = events.break_s if events.broke else float(time_s[-1])
    mask = (time_s >= events.hit_s) & (time_s <= end)
    if not np.any(mask):
        # Hit and break within one sample interval: the sample nearest the test.
        mask = np.zeros(time_s.size, dtype=bool)
        mask[min(events.hit_index + 1, time_s.size - 1)] = True
    overshoot = post_break_overshoot(
        time_s, velocity, target, events.break_s if events.broke else None
    )
    return TrialErrors(
        eq35=eq35,
        hit_to_break=_errors_over(time_s, velocity, target, mask),
        post_break_overshoot_m_s=overshoot,
        fracture=events,
    )


def post_break_overshoot(
    time_s: FloatArray,
    velocity_m_s: FloatArray,
    target_m_s: FloatArray | float,
    break_s: float | None,
) -> float:
    """Peak velocity within :data:`POST_BREAK_WINDOW_S` after ``break_s`` minus the target
    there, m/s; NaN without a break or a sample after it."""
    if break_s is None:
        return math.nan
    time_s = np.asarray(time_s, dtype=np.float64)
    velocity = np.asarray(velocity_m_s, dtype=np.float64)
    after = (time_s > break_s) & (time_s <= break_s + POST_BREAK_WINDOW_S)
    if not np.any(after):
        return math.nan
    i = np.flatnonzero(after)[int(np.argmax(velocity[after]))]
    return float(
        velocity[i] - np.broadcast_to(np.asarray(target_m_s, dtype=np.float64), velocity.shape)[i]
    )


def metric_label(cutoff_Hz: float) -> str:
    """How an e_max shown to the user names its metric and velocity filter.

    Eq. 35 on velocity derived from position with a zero-phase Butterworth of
    ``cutoff_Hz``: ``"(eq. 35, 500 Hz)"``. Every figure the CLI prints and the GUI shows
    carries it, so two figures from one record computed with different filters (the
    reported 500 Hz metric and a learning method's 300 Hz filter) are never confused.
    """
    return f"(eq. 35, {cutoff_Hz:.0f} Hz)"
