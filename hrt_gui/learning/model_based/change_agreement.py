"""Whether the model foresaw the change a drive change made to the test.

The ratio test of :mod:`.agreement` compares one figure per shot, e_max over the test.
This compares the whole change over the test: with ``v_before`` the velocity of the run
the drive was learnt from, ``v_shot`` that of its shot and ``v_forecast`` the update's
forecast of the shot,

    r = ‖(v_shot − v_before) − (v_forecast − v_before)‖ / ‖v_shot − v_before‖

over the samples from the later of the two hits to the earlier of the two breaks, without
the last :data:`BEFORE_BREAK_S` (the surge after the break reaches back into them through
the zero-phase velocity filter). ``r = 0`` is a forecast that got the change right,
``r = 1`` one no better than forecasting no change, above 1 one that was worse than that.

Measured with ``python -m benchmarks.bench_family_changes`` on the development machines'
long tests (2026-12-18, docs/beyond-the-paper.md §6, with the forecast on the drive's
clock), the median r is 0.28 / 0.39 / 0.64 for updates 1 / 2 / 3 (models and shots of
seed 1: 0.33 / 0.44 / 0.55): the model foresees the first, large change and less of the
later, small ones. After an update whose r exceeded :data:`RESIDUAL_POOR` the next update
from its shot trusts the model less above the valve bandwidth: ``λ_Q`` times
:data:`PENALTY_FACTOR`, on top of the ratio test (:func:`change_penalty_factor`).

A compared span under :data:`MIN_SAMPLES` samples (a short test once its dip is corrected,
0.5–1 ms) says nothing about the change's shape and gives no figure; nor does a measured
change within sensor noise (:data:`NOISE_FLOOR_M_S`, e.g. after an update that kept the
last drive).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hrt_gui.errors import RecordContentError
from hrt_gui.learning.model_based.agreement import SCALE_LIMIT, ForecastOutcome, penalty_scale
from hrt_gui.record import FloatArray, Record
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.fracture import detect_fracture

#: The last part of the test left out of the comparison, s.
BEFORE_BREAK_S = 0.3e-3
#: Fewer compared samples give no figure.
MIN_SAMPLES = 10
#: A measured change below this RMS over the test gives no figure, m/s: two shots of one
#: drive differ by about 0.002 m/s RMS from sensor noise alone (slowvalve "90%-long" on
#: the virtual machine, 2026-12-18), and a change of that size has no shape to foresee
#: (an update that kept the last drive).
NOISE_FLOOR_M_S = 0.01
#: Above this relative residual the forecast of the change was worse than no forecast.
RESIDUAL_POOR = 1.0
#: Factor on ``λ_Q`` for the next update after such a forecast.
PENALTY_FACTOR = 4.0


@dataclass(frozen=True)
class ChangeAgreement:
    """How an update's forecast change met the measured one over the test.

    Attributes
    ----------
    relative_residual
        ``r`` of the module docstring (NaN: too few samples, or no change).
    ratio
        ``⟨Δv_measured, Δv_forecast⟩ / ‖Δv_forecast‖²``: the share of the forecast change
        the machine delivered (NaN likewise).
    samples
        Number of samples compared.
    """

    relative_residual: float
    ratio: float
    samples: int

    @property
    def poor(self) -> bool:
        """Whether the forecast of the change was worse than forecasting none."""
        return change_penalty_factor(self) != 1.0


def change_agreement(
    before: Record, shot: Record, forecast_time_s: FloatArray, forecast_m_s: FloatArray
) -> ChangeAgreement:
    """The agreement of the forecast change with the measured one (module docstring).

    Parameters
    ----------
    before
        The record the update learnt from.
    shot
        The record of the update's drive.
    forecast_time_s, forecast_m_s
        The update's forecast velocity of the shot, m/s, on the drive's clock.

    The three are compared on the shot's samples (the others interpolated to them),
    each on its own clock: the drive's and the records' start together, as on the
    virtual machine. A record whose clock is offset from its drive's (a controller that
    starts logging late) shows the offset as a change the model did not foresee, so it
    errs on the side of caution.
    """
    t = np.asarray(shot.time_s, dtype=np.float64)
    v_shot = record_velocity(shot)
    v_before = np.interp(t, before.time_s, record_velocity(before))
    forecast = np.interp(
        t, np.asarray(forecast_time_s, dtype=np.float64), np.asarray(forecast_m_s, np.float64)
    )
    try:
        a = detect_fracture(before.time_s, before.force_N)
        b = detect_fracture(shot.time_s, shot.force_N)
    except RecordContentError:  # a record without a hit has no test to compare
        return ChangeAgreement(math.nan, math.nan, 0)
    last = min(t[-1], float(before.time_s[-1]), float(np.asarray(forecast_time_s)[-1]))
    end = min(a.break_s if a.broke else last, b.break_s if b.broke else last, last)
    test = (t >= max(a.hit_s, b.hit_s)) & (t <= end - BEFORE_BREAK_S)
    measured = (v_shot - v_before)[test]
    foreseen = (forecast - v_before)[test]
    norm_measured = float(np.dot(measured, measured))
    norm_foreseen = float(np.dot(foreseen, foreseen))
    quiet = norm_measured <= measured.size * NOISE_FLOOR_M_S**2  # RMS within the floor
    if measured.size < MIN_SAMPLES or quiet or norm_foreseen == 0.0:
        return ChangeAgreement(math.nan, math.nan, int(measured.size))
    residual = float(np.linalg.norm(measured - foreseen) / math.sqrt(norm_measured))
    ratio = float(np.dot(measured, foreseen) / norm_foreseen)
    return ChangeAgreement(residual, ratio, int(measured.size))


def change_penalty_factor(change: ChangeAgreement | float | None) -> float:
    """Factor on ``λ_Q`` for an update from a shot whose change was foreseen as ``change``
    rates it (an agreement, or its relative residual; None: no figure, factor 1)."""
    residual = change.relative_residual if isinstance(change, ChangeAgreement) else change
    if residual is None or isinstance(residual, bool) or not math.isfinite(residual):
        return 1.0
    return PENALTY_FACTOR if residual > RESIDUAL_POOR else 1.0


def series_penalty_scale(
    outcomes: Sequence[ForecastOutcome], change: ChangeAgreement | float | None
) -> float:
    """``λ_Q`` factor of an update in a series: the ratio test of ``outcomes``
    (:func:`~.agreement.penalty_scale`) times :func:`change_penalty_factor` of how the
    run it learns from was foreseen, at most :data:`~.agreement.SCALE_LIMIT`."""
    return min(penalty_scale(outcomes) * change_penalty_factor(change), SCALE_LIMIT)


def caution_summary(scale: float, earlier: str, change: str = "") -> str:
    """The operator's words for an update's ``λ_Q`` factor ``scale`` and its reasons.

    ``earlier`` names the ratio test's part (the earlier forecasts), ``change`` the
    change rule's (empty when it did not apply). Also said when the two cancel
    (``scale`` 1), so the operator sees why the update is as cautious as the first.
    The command line (:class:`hrt_gui.learning.series.SeriesSettings`) and the iteration
    panel word it through this one function.
    """
    if scale == 1.0:
        head = "as cautious above the valve bandwidth as the first update"
    else:
        head = f"{'more cautious' if scale > 1.0 else 'sharper'} above the valve bandwidth"
    why = f"{earlier}; {change}" if change else earlier
    return f"{head} (λ_Q × {scale:g}: {why})"
