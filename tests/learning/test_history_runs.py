"""The history folder stores the one run type: shot logs, figures and windows survive."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.io.runs import FORECAST_SETTING, IterationRun, ShotLog
from hrt_gui.learning import IterationSettings, constant_drive, iterate
from hrt_gui.learning.history import INDEX_FILE, IterationHistory
from hrt_gui.learning.settings import default_limits
from tests.learning.helpers import make_model, rig_record

TARGET = 3.0


def _shot(n: int) -> ShotLog:
    return ShotLog(
        specimen_id=f"D-{n}",
        material="DP800",
        nominal_strength_N=30_000.0,
        notes="",
        operator="A. Operator",
        date_utc="2026-12-17T06:30:00+00:00",
        model_sha256="0" * 64,
        record_source=f"r{n}.csv",
        check={"status": "ok", "reasons": []},
    )


def _two_runs() -> list[IterationRun]:
    model = make_model(c1=0.7)
    drive = constant_drive(model, TARGET, 0.08, 10_000.0)
    record = rig_record(drive, model)
    settings = IterationSettings(c1=0.7)
    result = iterate("linear", model, drive, record, TARGET, settings)
    first = IterationRun(0, drive, record, method="initial", e_max_m_s=0.5, shot=_shot(0))
    second = IterationRun(
        1,
        result.drive,
        settings=settings.to_dict(),
        method="linear",
        parent=0,
        window=result.window,
        note="learnt",
        shot=_shot(1),
    )
    return [first, second]


def test_runs_round_trip_through_the_history_folder(tmp_path) -> None:
    runs = _two_runs()
    history = IterationHistory(tmp_path / "h", default_limits(10.0))
    for run in runs:
        history.add_run(run)
    back = IterationHistory(tmp_path / "h").runs()
    assert [r.shot for r in back] == [r.shot for r in runs]
    assert [r.method for r in back] == ["initial", "linear"]
    assert back[1].parent == 0 and back[1].window == runs[1].window
    assert back[0].e_max_m_s == 0.5 and back[1].record is None
    assert back[1].settings["c1"] == 0.7
    np.testing.assert_array_equal(back[1].drive.drive_V, runs[1].drive.drive_V)
    assert back[0].record.n_samples == runs[0].record.n_samples


def test_set_shot_is_stored(tmp_path) -> None:
    history = IterationHistory(tmp_path / "h", default_limits(10.0))
    history.add_run(_two_runs()[0])
    history.set_shot(0, ShotLog(specimen_id="D-9", nominal_strength_N=1.0))
    assert IterationHistory(tmp_path / "h")[0].shot.specimen_id == "D-9"


def test_schema_1_history_still_reads(tmp_path) -> None:
    """A history written before the shot log: schema 1, entries without 'shot'."""
    history = IterationHistory(tmp_path / "h", default_limits(10.0))
    history.add_run(_two_runs()[0])
    index = json.loads((tmp_path / "h" / INDEX_FILE).read_text())
    index["schema_version"] = 1
    for item in index["entries"]:
        del item["shot"]
    (tmp_path / "h" / INDEX_FILE).write_text(json.dumps(index))
    old = IterationHistory(tmp_path / "h")
    assert old[0].shot == ShotLog() and old.runs()[0].e_max_m_s == 0.5


def test_bad_shot_log_in_history_names_the_entry(tmp_path) -> None:
    history = IterationHistory(tmp_path / "h", default_limits(10.0))
    history.add_run(_two_runs()[0])
    index = json.loads((tmp_path / "h" / INDEX_FILE).read_text())
    index["entries"][0]["shot"]["nominal_strength_N"] = "a lot"
    (tmp_path / "h" / INDEX_FILE).write_text(json.dumps(index))
    with pytest.raises(InputError) as info:
        IterationHistory(tmp_path / "h")
    assert info.value.location == "entries[0].shot.nominal_strength_N"


def _stored(tmp_path, runs) -> IterationHistory:
    """``runs`` added to a new history folder, read back from the folder."""
    history = IterationHistory(tmp_path / "h", default_limits(10.0))
    for run in runs:
        history.add_run(run)
    return IterationHistory(tmp_path / "h")


def test_a_runs_forecast_round_trips_through_the_history_folder(tmp_path) -> None:
    """The panel keeps a drive's forecast in its run's settings; the history keeps it too."""
    runs = _two_runs()
    runs[1].settings[FORECAST_SETTING] = 0.125
    velocity = np.linspace(2.9, 3.1, runs[1].drive.time_s.size)
    runs[1].forecast_velocity_m_s = velocity
    runs[0].forecast_velocity_m_s = np.zeros(3)  # no forecast e_max: not a forecast kept
    reopened = _stored(tmp_path, runs)
    assert reopened[1].forecast_e_max_test_m_s == 0.125
    assert reopened[0].forecast_e_max_test_m_s is None
    back = reopened.runs()
    assert back[1].settings[FORECAST_SETTING] == 0.125
    assert FORECAST_SETTING not in back[0].settings
    np.testing.assert_array_equal(back[1].forecast_velocity_m_s, velocity)
    assert back[0].forecast_velocity_m_s is None


@pytest.mark.parametrize("forecast", [-1.0, math.nan, "fast", True])
def test_a_forecast_the_index_could_not_read_back_is_not_stored(tmp_path, forecast) -> None:
    runs = _two_runs()
    runs[1].settings[FORECAST_SETTING] = forecast
    runs[1].forecast_velocity_m_s = np.full(runs[1].drive.time_s.size, 3.0)
    reopened = _stored(tmp_path, runs)
    assert reopened[1].forecast_e_max_test_m_s is None
    assert reopened[1].forecast_velocity_m_s is None


def test_a_forecast_velocity_off_the_drives_grid_is_dropped(tmp_path) -> None:
    runs = _two_runs()
    runs[1].settings[FORECAST_SETTING] = 0.1
    runs[1].forecast_velocity_m_s = np.full(7, 3.0)
    reopened = _stored(tmp_path, runs)
    assert reopened[1].forecast_e_max_test_m_s == 0.1
    assert reopened[1].forecast_velocity_m_s is None


def test_add_drive_refuses_a_forecast_by_name(tmp_path) -> None:
    runs = _two_runs()
    history = IterationHistory(tmp_path / "h", default_limits(10.0))
    with pytest.raises(InputError) as info:
        history.add_drive(runs[0].drive, forecast_e_max_test_m_s=-0.5)
    assert info.value.location == "forecast_e_max_test_m_s"
    assert len(history.entries) == 0
