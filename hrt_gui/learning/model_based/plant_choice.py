"""Which plant the model-based update forecasts with, from how well each foresaw a shot.

With ``plant="auto"`` the update forecasts with the linear coupled plant (Figure 3, the
load factor of eq. 18–19) or, above ``nonlinear_load_ratio`` of the stall force, with the
nonlinear one (eq. 1–4, 29–31): a constant-drive first run cannot tell them apart, and
near stall the orifice law's square root usually matters
(:class:`~hrt_gui.learning.model_based.options.ModelBasedOptions`). Usually, not always:
on one development machine near stall (compact25 "90%-short", 0.89 of the stall force)
the nonlinear plant's forecasts promised 18, 6 and 6 % of the initial run and the shots
read 46, 41 and 37 %, while the linear plant foresaw them.

After each shot the history knows better than the load. When the shot's e_max over the
test (hit → break) is more than :data:`MISS_RATIO` times what its forecast promised,
both plants forecast that shot again from the run it was learnt from, under the drive it
played (:func:`foresight`). Where the linear plant's forecast is the closer one (RMS over
the shot's test, both on the drive's clock), the later updates of that series use the
linear plant (:func:`plant_after_shot`); the iteration panel and ``hrt bench machines``
keep the choice with the series, like the ratio test of
:mod:`~hrt_gui.learning.model_based.agreement`; so does ``hrt iterate --history``
(:mod:`hrt_gui.learning.series`). Without a history it learns from one record and keeps
``"auto"``.

Both conditions are needed (docs/beyond-the-paper.md §6, development machines only): the
miss alone also switched figure2 "90%-long" (0.92 of the stall force), whose nonlinear
forecast was far off as well but whose linear one was further off, and it lost there
(66 → 80 % after iteration 3); the closer forecast alone switched near-stall cases
whose nonlinear forecasts had been right (heavy45 "90%-short" 9 → 11 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hrt_gui.errors import HrtError
from hrt_gui.learning.model_based.full_grid import prepare_full
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.model_based.problem import build_problem
from hrt_gui.learning.settings import IterationSettings
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import trial_errors

#: A shot whose e_max over the test exceeds its forecast's by this factor is looked at.
MISS_RATIO = 2.0


@dataclass(frozen=True)
class Foresight:
    """How well each plant foresaw a shot from the run it was learnt from.

    Attributes
    ----------
    linear_rms_m_s, nonlinear_rms_m_s
        RMS of the forecast velocity minus the shot's over the shot's test (hit → break),
        m/s.
    """

    linear_rms_m_s: float
    nonlinear_rms_m_s: float

    @property
    def closer(self) -> str:
        """The plant whose forecast was closer to the shot ("linear" only if strictly)."""
        return "linear" if self.linear_rms_m_s < self.nonlinear_rms_m_s else "nonlinear"


def foresight(
    model: PlantModel,
    learnt_from_drive: DriveSignal,
    learnt_from_record: Record,
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
    options: ModelBasedOptions | None = None,
) -> Foresight:
    """Both plants' forecasts of the shot ``(drive, record)`` against the shot itself.

    Each forecast is the model-based update's (:func:`~.problem.build_problem`,
    ``options`` with its plant set) from ``learnt_from_record`` under ``drive``; the shot
    is read on the drive's clock as the update reads a record (:func:`~.full_grid.prepare_full`).
    """
    options = options or ModelBasedOptions()
    settings = settings.for_method("model-based")
    before = prepare_full(
        model,
        learnt_from_drive,
        learnt_from_record,
        target_velocity_m_s,
        settings,
        event_alignment=options.event_alignment,
    )
    shot = prepare_full(
        model, drive, record, target_velocity_m_s, settings, event_alignment=options.event_alignment
    )
    velocity = np.asarray(shot.aligned.velocity_m_s, dtype=np.float64)
    test = np.asarray(shot.aligned.covered, dtype=bool) & shot.test_mask
    new = np.asarray(drive.drive_V, dtype=np.float64)
    rms = {}
    for plant in ("linear", "nonlinear"):
        problem = build_problem(
            model, learnt_from_drive, before, settings, replace(options, plant=plant)
        )
        forecast = problem.forecast(new).velocity_m_s
        miss = forecast[test] - velocity[test]
        rms[plant] = float(np.sqrt(np.mean(miss * miss))) if miss.size else math.nan
    return Foresight(rms["linear"], rms["nonlinear"])


def plant_after_shot(
    model: PlantModel,
    learnt_from_drive: DriveSignal,
    learnt_from_record: Record,
    drive: DriveSignal,
    record: Record,
    forecast_e_max_test_m_s: float,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
    options: ModelBasedOptions | None = None,
) -> tuple[str, Foresight | None]:
    """The plant of the series' later updates after this shot: "linear" or "auto".

    Parameters
    ----------
    learnt_from_drive, learnt_from_record
        The run the shot's drive was learnt from.
    drive, record
        The shot: the drive played and its record.
    forecast_e_max_test_m_s
        e_max over the test the update forecast for ``drive``
        (``result.details["forecast_e_max_test_m_s"]``).

    Returns
    -------
    plant, foresight
        "linear" when the shot missed its forecast by more than :data:`MISS_RATIO` and
        the linear plant foresaw it better (module docstring), else "auto" (also when
        a record cannot answer: the choice is advisory and never stops an update); the
        :class:`Foresight` when the shot missed (None otherwise).
    """
    if not math.isfinite(forecast_e_max_test_m_s) or forecast_e_max_test_m_s <= 0.0:
        return "auto", None
    try:
        measured = record_e_max_test(record, target_velocity_m_s, settings.force_threshold_N)
        if not measured > MISS_RATIO * forecast_e_max_test_m_s:
            return "auto", None
        seen = foresight(
            model,
            learnt_from_drive,
            learnt_from_record,
            drive,
            record,
            target_velocity_m_s,
            settings,
            options,
        )
    except HrtError:  # advisory: records that cannot answer leave the plant to the load
        return "auto", None
    return ("linear" if seen.closer == "linear" else "auto"), seen


def record_e_max_test(
    record: Record, target_velocity_m_s: FloatArray | float, threshold_N: float
) -> float:
    """e_max over a record's test (hit → break), m/s: the headline figure of a shot."""
    return trial_errors(
        record.time_s,
        np.asarray(record_velocity(record), dtype=np.float64),
        target_velocity_m_s,
        record.force_N,
        threshold_N,
        source=record.source,
    ).hit_to_break.e_max_m_s
