"""A learning series as the product runs it, for the benchmarks that replay one.

The iteration panel and ``hrt iterate --history`` learn from their series: the run the
policy picks (:mod:`hrt_gui.learning.base_run`, a shorter step after a worse shot for
``"trust"``), the ratio test of the earlier forecasts
(:mod:`hrt_gui.learning.model_based.agreement`) and, for the default method, the forecast
plant a shot that missed its forecast fixes (:mod:`hrt_gui.learning.model_based.plant_choice`).
:func:`learn_series` is that loop for a benchmark that plays each drive on the virtual
machine: ``hrt bench machines`` (:mod:`.family_bench`) and ``hrt bench table1 --beyond``
(:mod:`.beyond`) share it, so neither judges a method the product does not run.

A drive the safety gate refuses, or a method that cannot compute one, is never played:
the latest played drive is shot again and the step says why.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

from hrt_gui.errors import HrtError
from hrt_gui.learning.base_run import base_run_index, trust_scale
from hrt_gui.learning.methods import iterate
from hrt_gui.learning.model_based.agreement import ForecastOutcome
from hrt_gui.learning.model_based.change_agreement import (
    ChangeAgreement,
    change_agreement,
    series_penalty_scale,
)
from hrt_gui.learning.model_based.plant_choice import plant_after_shot
from hrt_gui.learning.series import TEST_METRIC
from hrt_gui.learning.settings import DEFAULT_METHOD, IterationSettings, default_limits
from hrt_gui.learning.trust import shrink_result
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record
from hrt_gui.tasks import CancelToken, check

#: The figure of ``measure`` the series ranks runs by: e_max over the test, m/s (the key
#: the iteration history stores it under).
TEST_KEY = TEST_METRIC


@dataclass(frozen=True)
class SeriesStep:
    """One iteration of a series: the drive played, its record and how it was made.

    Attributes
    ----------
    iteration
        1, 2, ...
    drive, record
        The drive played (the latest played one again after a refusal) and its record.
    refusal
        Why no new drive was played (None: the update's drive was played).
    figures
        What ``measure`` returned for the record.
    base
        Index of the run the update learnt from (0: the initial run).
    forecast_e_max_test_m_s
        The update's forecast e_max over the test, m/s (NaN: none, or a shortened step).
    plant
        The forecast plant the series holds after this shot ("auto", "linear", ...).
    forecast_velocity_m_s
        The update's forecast of the shot's velocity on the drive's clock, m/s (None:
        none, a refusal or a shortened step).
    """

    iteration: int
    drive: DriveSignal
    record: Record
    refusal: str | None
    figures: Mapping[str, float]
    base: int
    forecast_e_max_test_m_s: float
    plant: str
    forecast_velocity_m_s: FloatArray | None = None


def learn_series(
    method: str,
    model: PlantModel,
    initial: DriveSignal,
    first: Record,
    shot: Callable[[DriveSignal, int], Record],
    measure: Callable[[Record], Mapping[str, float]],
    target_m_s: float,
    settings: IterationSettings,
    iterations: int,
    policy: str,
    cancel: CancelToken | None = None,
    *,
    first_figures: Mapping[str, float] | None = None,
) -> Iterator[SeriesStep]:
    """Iterate ``method`` from the initial run, playing each drive with ``shot``.

    Parameters
    ----------
    method
        Registry name of the method (:func:`hrt_gui.learning.methods.iterate`);
        ``settings.method`` is set to it.
    model
        The identified model (never the machine's truth).
    initial, first
        The initial drive and its record.
    shot
        Plays ``(drive, iteration)`` and returns the record.
    measure
        The figures of a record; its ``"e_max_test_m_s"`` (e_max over the test, hit →
        break, m/s) is what the policy ranks the runs by and the ratio test compares
        forecasts with. Called once per record.
    target_m_s
        Constant target velocity, m/s.
    settings
        Iteration settings (the series sets ``q_penalty_scale`` and ``forecast_plant``).
    iterations
        Number of updates.
    policy
        Run to learn from (:data:`hrt_gui.learning.base_run.POLICIES`).
    cancel
        Checked before every update.
    first_figures
        ``measure(first)`` where the caller has it already (not measured again).

    Yields
    ------
    SeriesStep
        One per iteration, after its shot.
    """
    settings = settings.with_updates(method=method)
    limits = default_limits(model.machine.drive_full_scale)
    drives, records = [initial], [first]
    tests = [float((measure(first) if first_figures is None else first_figures)[TEST_KEY])]
    parents: list[int | None] = [None]
    outcomes: list[ForecastOutcome] = []
    # Per run: how the update that made it foresaw its change (None: no forecast).
    changes: list[ChangeAgreement | None] = [None]
    plant = "auto"
    drive = initial
    for k in range(1, iterations + 1):
        check(cancel)
        refusal = None
        base = base_run_index(tests, policy, parents)
        scale = trust_scale(tests, parents, base) if policy == "trust" else 1.0
        forecast = math.nan
        predicted = None
        step_settings = settings.with_updates(
            q_penalty_scale=series_penalty_scale(outcomes, changes[base]), forecast_plant=plant
        )
        try:
            result = iterate(method, model, drives[base], records[base], target_m_s, step_settings)
            result = shrink_result(result, drives[base], scale, limits)
            if result.safety.ok:
                drive = result.drive
                if scale == 1.0:
                    forecast = float(result.details.get("forecast_e_max_test_m_s", math.nan))
                if math.isfinite(forecast):
                    predicted = result.predicted_velocity
            else:
                refusal = "unsafe drive: " + "; ".join(result.safety.problems)
        except HrtError as exc:
            refusal = f"{type(exc).__name__}: {exc}"
        record = shot(drive, k)
        figures = measure(record)
        measured = float(figures[TEST_KEY])
        change = (
            None
            if predicted is None
            else change_agreement(records[base], record, drive.time_s, predicted)
        )
        if refusal is None and math.isfinite(forecast):
            outcomes.append(ForecastOutcome(tests[base], forecast, measured))
            if method == DEFAULT_METHOD and plant == "auto":
                plant, _ = plant_after_shot(
                    model,
                    drives[base],
                    records[base],
                    drive,
                    record,
                    forecast,
                    target_m_s,
                    step_settings,
                )
        drives.append(drive)
        records.append(record)
        tests.append(measured)
        changes.append(change)
        parents.append(base if refusal is None else parents[-1])
        yield SeriesStep(k, drive, record, refusal, figures, base, forecast, plant, predicted)
