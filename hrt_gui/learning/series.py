"""What an iteration history says about the model, for ``hrt iterate --history``.

The model-based update of the iteration panel and of ``hrt bench machines`` learns from
its series, not from the last record alone: the ratio test of the earlier forecasts sets
how far the model is trusted above the valve bandwidth
(:mod:`hrt_gui.learning.model_based.agreement`, ``IterationSettings.q_penalty_scale``),
a shot whose change the update foresaw worse than no forecast makes the next update from
it more cautious too (:mod:`hrt_gui.learning.model_based.change_agreement`), and a shot
that the linear plant foresaw better than the nonlinear one fixes the forecast plant for
the rest of the series (:mod:`hrt_gui.learning.model_based.plant_choice`,
``IterationSettings.forecast_plant``). :func:`series_settings` reads them from an
:class:`~hrt_gui.learning.history.IterationHistory`: the lineage of the drive being
learnt from, the forecast each model-based drive was stored with
(``IterationEntry.forecast_e_max_test_m_s`` and its forecast velocity), and the record
just measured, which is not stored yet. ``hrt iterate`` without ``--history`` has no
series and uses none of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.learning.history import IterationEntry, IterationHistory
from hrt_gui.learning.model_based.agreement import ForecastOutcome, penalty_scale
from hrt_gui.learning.model_based.change_agreement import (
    ChangeAgreement,
    caution_summary,
    change_agreement,
    change_penalty_factor,
    series_penalty_scale,
)
from hrt_gui.learning.model_based.plant_choice import plant_after_shot, record_e_max_test
from hrt_gui.learning.settings import IterationSettings
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record

#: The metric key of a stored record's e_max over the test (hit → break).
TEST_METRIC = "e_max_test_m_s"


@dataclass(frozen=True)
class SeriesSettings:
    """The settings of the next update with what the series says, and why.

    Attributes
    ----------
    settings
        The given settings with ``q_penalty_scale`` and ``forecast_plant`` from the series.
    outcomes
        Forecast against shot of each model-based drive of the lineage (the ratio test's
        input), the drive being learnt from last.
    plant_from_shot
        Index of the history entry whose shot fixed the linear plant (None: not fixed).
    change
        How the update of the drive being learnt from foresaw the change its shot
        measured (None: not a model-based drive with a stored forecast).
    unread
        Why a stored forecast velocity could not be read ("" when it could, or when
        there is none): the change is then not rated, and the update goes on without it.
    """

    settings: IterationSettings
    outcomes: tuple[ForecastOutcome, ...]
    plant_from_shot: int | None
    change: ChangeAgreement | None = None
    unread: str = ""

    def summary(self) -> str:
        """One line for the operator ("" when the series changes nothing)."""
        parts = []
        scale = self.settings.q_penalty_scale
        change = self.change if self.change is not None and self.change.poor else None
        if scale != 1.0 or change is not None:
            earlier = f"{len(self.outcomes)} earlier forecast(s) × {penalty_scale(self.outcomes):g}"
            rated = ""
            if change is not None:
                rated = (
                    "the last change foreseen worse than none (relative residual"
                    f" {change.relative_residual:.2f}) × {change_penalty_factor(change):g}"
                )
            parts.append(caution_summary(scale, earlier, rated))
        if self.unread:
            parts.append(f"the last change not rated ({self.unread})")
        if self.settings.forecast_plant != "auto":
            where = "" if self.plant_from_shot is None else f" of drive {self.plant_from_shot}"
            parts.append(
                f"forecast with the {self.settings.forecast_plant} plant (it foresaw the"
                f" shot{where} better)"
            )
        return "; ".join(parts)


def series_settings(
    history: IterationHistory,
    played: int | None,
    model: PlantModel,
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
) -> SeriesSettings:
    """The next model-based update's settings from the history (module docstring).

    Parameters
    ----------
    history
        The iteration history.
    played
        Entry of ``drive`` in the history (None: not stored yet, so no series).
    drive, record
        The drive played and its record, which the update learns from.
    target_velocity_m_s
        The constant target velocity; a target profile gets no series (the settings as
        given).
    """
    if played is None or np.ndim(target_velocity_m_s) != 0:
        return SeriesSettings(settings, (), None)
    lineage = [history.entry(i) for i in history.lineage(played)]
    measured_now = record_e_max_test(record, target_velocity_m_s, settings.force_threshold_N)
    outcomes = []
    for position, entry in enumerate(lineage[1:], start=1):
        parent = lineage[position - 1]
        measured = measured_now if entry.index == played else entry.metrics.get(TEST_METRIC)
        outcome = _outcome(parent, entry, measured)
        if outcome is not None:
            outcomes.append(outcome)
    plant, source = "auto", None
    fixed = [e for e in lineage if e.settings is not None and e.settings.forecast_plant != "auto"]
    if fixed:
        # The first drive made with it was learnt from the shot that fixed it.
        plant, source = fixed[0].settings.forecast_plant, fixed[0].parent  # type: ignore[union-attr]
    elif len(lineage) >= 2 and lineage[-1].forecast_e_max_test_m_s is not None:
        before = lineage[-2]
        before_record = before.record
        if before_record is not None:
            plant, _ = plant_after_shot(
                model,
                before.drive,
                before_record,
                drive,
                record,
                lineage[-1].forecast_e_max_test_m_s,
                target_velocity_m_s,
                settings,
            )
            source = played if plant != "auto" else None
    try:
        change, unread = _change(lineage, record), ""
    except InputError as exc:  # advisory: a damaged forecast file must not stop the update
        change, unread = None, str(exc)
    trust = series_penalty_scale(outcomes, change)
    updated = settings.with_updates(q_penalty_scale=trust, forecast_plant=plant)
    return SeriesSettings(updated, tuple(outcomes), source, change, unread)


def _change(lineage: list[IterationEntry], record: Record) -> ChangeAgreement | None:
    """How the played drive's update foresaw the change ``record`` measured."""
    if len(lineage) < 2:
        return None
    played, parent = lineage[-1], lineage[-2]
    forecast = played.forecast_velocity_m_s
    before = parent.record
    if forecast is None or before is None:
        return None
    return change_agreement(before, record, played.drive.time_s, forecast)


def _outcome(
    parent: IterationEntry, entry: IterationEntry, measured: float | None
) -> ForecastOutcome | None:
    before = parent.metrics.get(TEST_METRIC)
    forecast = entry.forecast_e_max_test_m_s
    if before is None or forecast is None or measured is None:
        return None
    if not all(math.isfinite(v) for v in (before, forecast, measured)):
        return None
    return ForecastOutcome(float(before), float(forecast), float(measured))
