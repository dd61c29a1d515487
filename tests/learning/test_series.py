"""The series of an iteration history: ratio test and forecast plant (learning/series.py).

Built by hand on a history folder: the initial drive, a model-based drive with its
stored forecast, and the records measured with them (the virtual machine's constant-drive
test stands for both). Reference values: ``agreement.penalty_scale`` of the one outcome
(closed form: λ_Q × 4 below a ratio of 1/4).
"""

from __future__ import annotations

import pytest

from hrt_gui.learning.history import IterationHistory
from hrt_gui.learning.model_based.agreement import ForecastOutcome, penalty_scale
from hrt_gui.learning.series import TEST_METRIC, series_settings
from hrt_gui.learning.settings import IterationSettings
from tests.learning.helpers import SHOT_VELOCITY_M_S

VELOCITY_M_S = SHOT_VELOCITY_M_S


@pytest.fixture(scope="module")
def shot(constant_drive_shot):
    return constant_drive_shot


def _history(tmp_path, shot, *, forecast, plant="auto"):
    drive, record = shot
    history = IterationHistory(tmp_path / "h")
    history.add_drive(drive)
    history.attach_record(0, record, {TEST_METRIC: 1.0})
    settings = IterationSettings(forecast_plant=plant)
    history.add_drive(drive, parent=0, settings=settings, forecast_e_max_test_m_s=forecast)
    return history


def test_no_series_without_the_drive_in_the_history_or_with_a_target_profile(
    tmp_path, shot, model
) -> None:
    drive, record = shot
    history = _history(tmp_path, shot, forecast=0.1)
    settings = IterationSettings()
    assert (
        series_settings(history, None, model, drive, record, VELOCITY_M_S, settings).settings
        == settings
    )
    profile = [VELOCITY_M_S, VELOCITY_M_S]
    assert series_settings(history, 1, model, drive, record, profile, settings).settings == settings


def test_the_ratio_test_reads_the_stored_forecast_and_the_record_just_measured(
    tmp_path, shot, model
) -> None:
    drive, record = shot
    history = _history(tmp_path, shot, forecast=0.2, plant="linear")
    out = series_settings(history, 1, model, drive, record, VELOCITY_M_S, IterationSettings())
    (outcome,) = out.outcomes
    assert outcome.before_m_s == 1.0 and outcome.forecast_m_s == 0.2
    assert out.settings.q_penalty_scale == penalty_scale([outcome])
    expected = penalty_scale([ForecastOutcome(1.0, 0.2, outcome.measured_m_s)])
    assert out.settings.q_penalty_scale == expected
    # A plant a drive of the lineage was made with holds for the series, and says where
    # it came from.
    assert out.settings.forecast_plant == "linear" and out.plant_from_shot == 0
    assert "forecast with the linear plant (it foresaw the shot of drive 0 better)" in out.summary()


def test_a_stored_forecast_must_be_a_velocity(tmp_path, shot) -> None:
    import json

    from hrt_gui.errors import InputError
    from hrt_gui.learning.history import validate_index

    history = _history(tmp_path, shot, forecast=0.2)
    data = json.loads((history.folder / "history.json").read_text())
    assert data["entries"][1]["forecast_e_max_test_m_s"] == 0.2
    data["entries"][1]["forecast_e_max_test_m_s"] = -3.0
    with pytest.raises(InputError, match=r"entries\[1\].forecast_e_max_test_m_s"):
        validate_index(data)
