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


def _change_history(tmp_path, shot, sign):
    """Drive 1 stored with a forecast of ``sign`` times the change its shot then measured.

    Both records carry a velocity channel, so the change is exactly the one added here: a
    200 Hz ripple of 0.2 m/s over the whole record.
    """
    import dataclasses

    import numpy as np

    from hrt_gui.signals.filters import record_velocity

    drive, record = shot
    before_m_s = record_velocity(record)
    change = 0.2 * np.sin(2 * np.pi * 200.0 * record.time_s)
    parent = dataclasses.replace(record, velocity_m_s=before_m_s.copy())
    measured = dataclasses.replace(record, velocity_m_s=before_m_s + change)
    history = IterationHistory(tmp_path / "h")
    history.add_drive(drive)
    history.attach_record(0, parent, {TEST_METRIC: 1.0})
    forecast = np.interp(drive.time_s, record.time_s, before_m_s + sign * change)
    history.add_drive(
        drive,
        parent=0,
        settings=IterationSettings(),
        forecast_e_max_test_m_s=0.9,
        forecast_velocity_m_s=forecast,
    )
    return history, drive, measured


def test_a_change_foreseen_worse_than_none_makes_the_next_update_cautious(
    tmp_path, shot, model
) -> None:
    """Closed form: a forecast of the opposite change has relative residual 2 (λ_Q × 4)."""
    from hrt_gui.learning.model_based.change_agreement import PENALTY_FACTOR

    history, drive, measured = _change_history(tmp_path, shot, -1.0)
    assert IterationHistory(tmp_path / "h")[1].forecast_velocity_m_s is not None
    out = series_settings(history, 1, model, drive, measured, VELOCITY_M_S, IterationSettings())
    assert out.change is not None and out.change.relative_residual == pytest.approx(2.0, rel=1e-3)
    assert out.settings.q_penalty_scale == pytest.approx(
        PENALTY_FACTOR * penalty_scale(list(out.outcomes))
    )
    assert "the last change foreseen worse than none" in out.summary()


def test_a_change_foreseen_right_leaves_the_trust_to_the_ratio_test(tmp_path, shot, model) -> None:
    history, drive, measured = _change_history(tmp_path, shot, 1.0)
    out = series_settings(history, 1, model, drive, measured, VELOCITY_M_S, IterationSettings())
    assert out.change is not None and out.change.relative_residual == pytest.approx(0.0, abs=1e-3)
    assert out.settings.q_penalty_scale == penalty_scale(list(out.outcomes))


def test_a_damaged_forecast_file_leaves_the_change_unrated_and_says_so(
    tmp_path, shot, model
) -> None:
    history, drive, measured = _change_history(tmp_path, shot, -1.0)
    (history.folder / "forecast_001.csv").write_text("not a forecast\n")
    out = series_settings(history, 1, model, drive, measured, VELOCITY_M_S, IterationSettings())
    assert out.change is None
    assert out.settings.q_penalty_scale == penalty_scale(list(out.outcomes))
    assert "the last change not rated" in out.summary() and "forecast_001.csv" in out.summary()
