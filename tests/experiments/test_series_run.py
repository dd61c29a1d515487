"""The benchmarks' learning series (hrt_gui/experiments/series_run.py), with a stand-in method.

The stand-in adds a 1 V bump (zero at the window's edges, so the drive stays safe) to the
drive it learns from; a drive is known by its level at the bump's centre, and the
"shots" are looked up by that level, so every figure below is set here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.experiments import series_run
from hrt_gui.experiments.series_run import TEST_KEY, learn_series
from hrt_gui.learning.model_based.agreement import ForecastOutcome, penalty_scale
from hrt_gui.learning.model_based.change_agreement import PENALTY_FACTOR, ChangeAgreement
from hrt_gui.learning.safety.checks import SafetyReport
from hrt_gui.learning.settings import IterationResult, IterationSettings
from hrt_gui.record import DriveSignal
from tests.learning.helpers import make_model

RATE_HZ = 1000.0
SAMPLES = 51
CENTRE = SAMPLES // 2
BUMP_V = np.hanning(SAMPLES)  # 1 V at the centre, 0 V at both ends


@dataclass(frozen=True)
class FakeRecord:
    """A 'record': the centre level of the drive it was shot with, and its shot number."""

    level_V: float
    iteration: int


def _level(drive: DriveSignal) -> float:
    return round(float(drive.drive_V[CENTRE]), 9)


class StandIn:
    """A method: each update adds the 1 V bump to its drive and forecasts ``forecast``."""

    def __init__(
        self, forecast: float = 0.1, refuse_at: int | None = None, predicts: bool = False
    ) -> None:
        self.forecast = forecast
        self.refuse_at = refuse_at
        self.predicts = predicts
        self.calls: list[tuple[float, IterationSettings]] = []

    def __call__(self, method, model, drive, record, target, settings) -> IterationResult:
        self.calls.append((_level(drive), settings))
        if self.refuse_at == len(self.calls):
            raise InputError("the record has no test in it")
        new = DriveSignal(drive.time_s, drive.drive_V + BUMP_V)
        return IterationResult(
            new,
            BUMP_V.copy(),
            (0.0, (SAMPLES - 1) / RATE_HZ),
            SafetyReport(True),
            method,
            predicted_velocity=np.zeros(SAMPLES) if self.predicts else None,
            details={"forecast_e_max_test_m_s": self.forecast},
        )


def _run(monkeypatch, stand_in, errors_by_level, policy="latest", iterations=3):
    monkeypatch.setattr(series_run, "iterate", stand_in)
    initial = DriveSignal.uniform(np.zeros(SAMPLES), RATE_HZ)
    first = FakeRecord(0.0, 0)
    return list(
        learn_series(
            "linear",
            make_model(),
            initial,
            first,
            lambda drive, k: FakeRecord(_level(drive), k),
            lambda record: {TEST_KEY: errors_by_level[record.level_V]},
            3.0,
            IterationSettings(),
            iterations,
            policy,
        )
    )


def test_each_update_learns_from_the_shot_before_and_its_figures_are_kept(monkeypatch) -> None:
    stand_in = StandIn()
    steps = _run(monkeypatch, stand_in, {0.0: 1.0, 1.0: 0.5, 2.0: 0.25, 3.0: 0.2})
    assert [s.iteration for s in steps] == [1, 2, 3]
    assert [s.base for s in steps] == [0, 1, 2]
    assert [c[0] for c in stand_in.calls] == [0.0, 1.0, 2.0]
    assert [s.figures[TEST_KEY] for s in steps] == [0.5, 0.25, 0.2]
    assert [s.record.iteration for s in steps] == [1, 2, 3]
    assert all(s.refusal is None for s in steps)


def test_the_forecasts_outcomes_set_the_next_updates_trust(monkeypatch) -> None:
    """A shot four times worse than its forecast makes the next update more cautious."""
    stand_in = StandIn(forecast=0.1)
    _run(monkeypatch, stand_in, {0.0: 1.0, 1.0: 0.9, 2.0: 0.3, 3.0: 0.2})
    scales = [c[1].q_penalty_scale for c in stand_in.calls]
    assert scales[0] == 1.0
    assert scales[1] > 1.0


def test_a_refused_update_replays_the_last_played_drive_and_says_why(monkeypatch) -> None:
    stand_in = StandIn(refuse_at=2)
    steps = _run(monkeypatch, stand_in, {0.0: 1.0, 1.0: 0.5, 2.0: 0.4})
    assert steps[1].refusal is not None and "no test" in steps[1].refusal
    assert _level(steps[1].drive) == 1.0  # the drive of iteration 1, shot again
    assert math.isnan(steps[1].forecast_e_max_test_m_s)
    assert steps[2].refusal is None and _level(steps[2].drive) == 2.0


def test_the_best_policy_replays_the_best_run_once_then_takes_the_latest(monkeypatch) -> None:
    """After a worse shot the best run is learnt from again; its drive worse twice, the latest."""
    stand_in = StandIn()
    steps = _run(monkeypatch, stand_in, {0.0: 1.0, 1.0: 2.0, 2.0: 0.5}, policy="best")
    assert [s.base for s in steps] == [0, 0, 2]
    assert [c[0] for c in stand_in.calls] == [0.0, 0.0, 1.0]


def test_the_trust_policy_shortens_the_step_after_a_worse_shot(monkeypatch) -> None:
    stand_in = StandIn()
    steps = _run(monkeypatch, stand_in, {0.0: 1.0, 1.0: 2.0, 0.5: 0.8}, "trust", 2)
    # Learnt from the initial run again with half the step: 0 + 0.5 × 1 V.
    assert steps[1].base == 0 and steps[1].refusal is None
    assert _level(steps[1].drive) == pytest.approx(0.5)
    assert math.isnan(steps[1].forecast_e_max_test_m_s)  # a shortened step has no forecast


def test_a_change_foreseen_worse_than_none_makes_the_next_update_from_its_shot_cautious(
    monkeypatch,
) -> None:
    """The change agreement of the update that made the base run multiplies λ_Q by 4."""
    rated = []

    def agreement(before, shot, forecast_time_s, forecast):
        rated.append((before.level_V, shot.level_V))
        # The update that made the shot of level 1 V foresaw its change worse than none.
        residual = 2.0 if shot.level_V == 1.0 else 0.5
        return ChangeAgreement(residual, 0.5, 40)

    monkeypatch.setattr(series_run, "change_agreement", agreement)
    stand_in = StandIn(forecast=0.5, predicts=True)
    _run(monkeypatch, stand_in, {0.0: 1.0, 1.0: 0.5, 2.0: 0.25, 3.0: 0.2})
    assert rated == [(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)]
    scales = [c[1].q_penalty_scale for c in stand_in.calls]
    # Update 2 learns from the shot of level 1 V; update 3 from a well-foreseen one.
    outcomes = [ForecastOutcome(1.0, 0.5, 0.5), ForecastOutcome(0.5, 0.5, 0.25)]
    assert scales[1] == PENALTY_FACTOR * penalty_scale(outcomes[:1])
    assert scales[2] == penalty_scale(outcomes)
