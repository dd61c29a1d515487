"""Finding the steady-state part of a constant-drive run (step 2 of Section 4.3).

A calibration run holds the drive at one level; the piston accelerates, rings at the
actuator frequency, settles, and later slows again at the end of the stroke or when the
drive is removed. The steady-state window is the longest stretch of the constant-drive
plateau in which the slowly varying part of the velocity has no significant slope.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrt_gui.errors import RecordContentError
from hrt_gui.record import FloatArray


@dataclass(frozen=True)
class SteadyStateSettings:
    """Tuning of the automatic steady-state window.

    Attributes
    ----------
    trend_window_s
        Length of the running straight-line fit (Savitzky–Golay, order 1) that gives
        the velocity's trend and slope: about one period of the actuator ringing, so
        ringing and noise average out. Being local, it is not disturbed by the impact
        on the end stops the way a recursive low-pass would be.
    relative_slope_per_s
        Largest trend slope counted as steady, as a fraction of the velocity per
        second (5 /s = 5 % per 10 ms). Not much tighter: at high drives the
        accumulator discharges so fast that the velocity falls by ~2 /s during the
        whole run, and such a run still has to give its (mean) steady velocity.
    velocity_floor_m_s
        Velocity scale used instead of |U| for slow runs, so that zero-velocity runs
        (valve deadband) have a finite tolerance.
    band
        Largest deviation of the trend from the window's median, relative to |U|.
    min_duration_s, min_samples
        Shortest acceptable window.
    settle_margin
        Fraction of the steady stretch dropped at its start, where the ringing of the
        run-up has not quite died out.
    """

    trend_window_s: float = 5e-3
    relative_slope_per_s: float = 5.0
    velocity_floor_m_s: float = 0.05
    band: float = 0.02
    min_duration_s: float = 5e-3
    min_samples: int = 20
    settle_margin: float = 0.1


def drive_plateau(drive_V: FloatArray, tolerance_V: float | None = None) -> tuple[int, int, float]:
    """The longest run of constant drive, preferring non-zero levels.

    Returns ``(start, stop, level)`` with ``stop`` exclusive. A zero-drive plateau is
    returned only if the drive is never held constant at a non-zero level.
    """
    drive = np.asarray(drive_V, dtype=np.float64)
    scale = float(np.max(np.abs(drive))) if drive.size else 0.0
    tol = tolerance_V if tolerance_V is not None else max(5e-3 * scale, 1e-6)
    # Split where the drive jumps by more than the tolerance; within a run it may drift
    # by no more than the tolerance from the run's first value.
    starts = [0]
    for i in range(1, drive.size):
        if abs(drive[i] - drive[starts[-1]]) > tol:
            starts.append(i)
    bounds = [*starts, drive.size]
    runs = [(bounds[k], bounds[k + 1]) for k in range(len(starts))]
    levels = [float(np.median(drive[a:b])) for a, b in runs]
    nonzero = [(b - a, a, b, lv) for (a, b), lv in zip(runs, levels, strict=True) if abs(lv) > tol]
    pool = nonzero or [(b - a, a, b, lv) for (a, b), lv in zip(runs, levels, strict=True)]
    _, start, stop, level = max(pool, key=lambda item: item[0])
    return start, stop, level


def steady_window(
    drive_V: FloatArray,
    velocity_m_s: FloatArray,
    sample_rate_Hz: float,
    source: str,
    settings: SteadyStateSettings | None = None,
) -> tuple[int, int]:
    """Sample range ``[start, stop)`` of the steady-state window of a constant-drive run.

    Raises
    ------
    RecordContentError
        If no constant-drive plateau exists or the velocity never settles long enough.
    """
    cfg = settings or SteadyStateSettings()
    start, stop, level = drive_plateau(drive_V)
    dt = 1.0 / sample_rate_Hz
    need = max(cfg.min_samples, int(np.ceil(cfg.min_duration_s / dt)))
    if stop - start < need:
        raise RecordContentError(
            f"no steady state: the drive is never held constant for {cfg.min_duration_s * 1e3:g} ms"
            f" (longest constant stretch {(stop - start) * dt * 1e3:.3g} ms at {level:.4g} V)",
            source,
        )
    v = np.asarray(velocity_m_s, dtype=np.float64)
    moving = _moving_stretch(v, start, stop, cfg.velocity_floor_m_s)
    if moving is None:
        # The piston does not move (valve deadband): the whole plateau but its start
        # is a steady state at zero velocity.
        a = start + int(cfg.settle_margin * (stop - start))
        return a, stop
    m0, m1 = moving
    if m1 - m0 < need:
        raise RecordContentError(
            f"no steady state: the piston moves for only {(m1 - m0) * dt * 1e3:.3g} ms during"
            f" the constant drive of {level:.4g} V (need {cfg.min_duration_s * 1e3:g} ms)",
            source,
        )
    # Running straight-line fit over about one ringing period: local, so the impact on
    # the end stops (or the drive being switched off) affects only half a window.
    width = max(5, round(cfg.trend_window_s * sample_rate_Hz) | 1)
    width = min(width, (m1 - m0) - (1 - (m1 - m0) % 2))
    from scipy import signal  # scipy.signal: ~1 s to import (scipy.stats), only when used

    trend = signal.savgol_filter(v[m0:m1], width, 1)
    slope = np.abs(signal.savgol_filter(v[m0:m1], width, 1, deriv=1, delta=dt))
    scale = max(float(np.max(np.abs(trend))), cfg.velocity_floor_m_s)
    # First pass: slope criterion against the largest velocity of the stretch (an upper
    # bound of the steady value, so the tolerance is never too tight).
    ok = slope <= cfg.relative_slope_per_s * scale
    a, b = _longest_true_run(ok)
    if b - a >= need:
        # Second pass: with the steady level known, tighten the scale and trim the ends
        # that drift out of the band around the median.
        level_v = float(np.median(trend[a:b]))
        scale = max(abs(level_v), cfg.velocity_floor_m_s)
        ok = (slope <= cfg.relative_slope_per_s * scale) & (
            np.abs(trend - level_v) <= cfg.band * scale
        )
        a, b = _longest_true_run(ok)
        a += int(cfg.settle_margin * (b - a))
    a, b = a + m0, b + m0
    if b - a < need:
        raise RecordContentError(
            f"no steady state: the velocity does not settle during the constant drive of"
            f" {level:.4g} V (longest steady stretch {max(b - a, 0) * dt * 1e3:.3g} ms,"
            f" need {cfg.min_duration_s * 1e3:g} ms)",
            source,
        )
    return a, b


def _moving_stretch(
    velocity: FloatArray, start: int, stop: int, floor_m_s: float
) -> tuple[int, int] | None:
    """Longest stretch of the plateau moving at ≥ half the peak speed; None if at rest.

    This cuts off the run-up and the stop at the end of the stroke, where a constant
    drive leaves the piston resting on the bump stops (velocity zero, trivially
    "steady").
    """
    speed = np.abs(velocity[start:stop])
    # 99th percentile rather than the maximum: one noise spike must not set the scale.
    peak = float(np.percentile(speed, 99.0))
    if peak < floor_m_s:
        return None
    a, b = _longest_true_run(speed >= 0.5 * peak)
    return start + a, start + b


def _longest_true_run(mask: np.ndarray) -> tuple[int, int]:
    if not np.any(mask):
        return 0, 0
    padded = np.concatenate(([False], mask, [False])).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    starts, stops = edges[0::2], edges[1::2]
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k])
