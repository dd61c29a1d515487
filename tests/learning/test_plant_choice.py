"""The forecast plant chosen by how well each plant foresaw a shot (plant_choice.py).

Closed-form decisions on the virtual machine's constant-drive test: a shot that came out
as its forecast promised asks nothing; a shot far worse than its forecast compares the
two plants' forecasts of it; the settings name a wrong plant.
"""

from __future__ import annotations

import math

import pytest

from hrt_gui.errors import InputError
from hrt_gui.learning.model_based import plant_choice
from hrt_gui.learning.model_based.plant_choice import Foresight, plant_after_shot
from hrt_gui.learning.settings import IterationSettings
from tests.learning.helpers import SHOT_VELOCITY_M_S

VELOCITY_M_S = SHOT_VELOCITY_M_S


@pytest.fixture(scope="module")
def shot(constant_drive_shot):
    return constant_drive_shot


def _measured_e_max(record) -> float:
    from hrt_gui.experiments.family_bench import measure

    return measure(record, VELOCITY_M_S)["e_max_test_m_s"]


def test_a_shot_as_good_as_its_forecast_asks_nothing(shot, model) -> None:
    drive, record = shot
    measured = _measured_e_max(record)
    settings = IterationSettings()
    for forecast in (measured, measured / plant_choice.MISS_RATIO, math.nan, 0.0):
        plant, seen = plant_after_shot(
            model, drive, record, drive, record, forecast, VELOCITY_M_S, settings
        )
        assert (plant, seen) == ("auto", None), forecast


def test_a_shot_far_worse_than_its_forecast_compares_both_plants(shot, model) -> None:
    drive, record = shot
    measured = _measured_e_max(record)
    forecast = 0.9 * measured / plant_choice.MISS_RATIO
    plant, seen = plant_after_shot(
        model, drive, record, drive, record, forecast, VELOCITY_M_S, IterationSettings()
    )
    assert isinstance(seen, Foresight)
    assert math.isfinite(seen.linear_rms_m_s) and math.isfinite(seen.nonlinear_rms_m_s)
    # The forecast of the drive a record was made with replays that record (read by
    # time or by elongation): both plants foresee it to a small part of its error.
    assert max(seen.linear_rms_m_s, seen.nonlinear_rms_m_s) < 0.2 * measured
    assert plant == ("linear" if seen.closer == "linear" else "auto")


def test_the_closer_plant_is_linear_only_when_strictly_closer() -> None:
    assert Foresight(0.1, 0.2).closer == "linear"
    assert Foresight(0.2, 0.2).closer == "nonlinear"
    assert Foresight(0.3, 0.2).closer == "nonlinear"


def test_a_wrong_forecast_plant_is_refused_by_name() -> None:
    with pytest.raises(InputError, match="forecast_plant"):
        IterationSettings(forecast_plant="quadratic")
    assert IterationSettings(forecast_plant="linear").forecast_plant == "linear"
