"""The forecast velocity a history keeps beside a model-based drive (history_forecast.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.learning.history import INDEX_FILE, IterationHistory
from hrt_gui.learning.settings import default_limits
from hrt_gui.record import DriveSignal

RATE_HZ = 10_000.0


def _drive(n: int = 200) -> DriveSignal:
    return DriveSignal.uniform(np.full(n, 2.5), RATE_HZ)


def _forecast(n: int = 200) -> np.ndarray:
    return 5.0 + 0.1 * np.sin(np.arange(n) / 7.0)


def test_a_forecast_round_trips_exactly_beside_its_drive(tmp_path) -> None:
    history = IterationHistory(tmp_path / "h", default_limits(10.0))
    entry, _ = history.add_drive(_drive(), forecast_velocity_m_s=_forecast())
    assert entry.forecast_file == "forecast_000.csv"
    reopened = IterationHistory(tmp_path / "h")
    np.testing.assert_array_equal(reopened[0].forecast_velocity_m_s, _forecast())
    # A drive stored without one has none.
    history.add_drive(_drive())
    assert IterationHistory(tmp_path / "h")[1].forecast_velocity_m_s is None


@pytest.mark.parametrize(
    ("forecast", "message"),
    [
        (_forecast(150), "has 150 samples; the drive has 200"),
        (np.where(np.arange(200) == 17, np.nan, 5.0), "sample 17 is nan"),
        (np.full(200, 2e3), "at most 1000 m/s"),
    ],
    ids=["length", "not finite", "not a velocity"],
)
def test_a_bad_forecast_is_refused_by_name_and_nothing_is_stored(tmp_path, forecast, message):
    history = IterationHistory(tmp_path / "h", default_limits(10.0))
    with pytest.raises(InputError, match=message) as info:
        history.add_drive(_drive(), forecast_velocity_m_s=forecast)
    assert info.value.location == "forecast_velocity_m_s"
    assert history.entries == [] and not list((tmp_path / "h").glob("forecast_*"))


def test_a_damaged_forecast_file_names_itself(tmp_path) -> None:
    history = IterationHistory(tmp_path / "h", default_limits(10.0))
    history.add_drive(_drive(), forecast_velocity_m_s=_forecast())
    path = tmp_path / "h" / "forecast_000.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:50]) + "\n")  # cut short
    with pytest.raises(InputError, match="not the drive's") as info:
        _ = IterationHistory(tmp_path / "h")[0].forecast_velocity_m_s
    assert "forecast_000.csv" in str(info.value)
    path.write_text("velocity\n1\n")
    with pytest.raises(InputError, match="first line"):
        _ = IterationHistory(tmp_path / "h")[0].forecast_velocity_m_s


def test_the_index_names_only_files_inside_the_folder(tmp_path) -> None:
    history = IterationHistory(tmp_path / "h", default_limits(10.0))
    history.add_drive(_drive(), forecast_velocity_m_s=_forecast())
    index = json.loads((tmp_path / "h" / INDEX_FILE).read_text())
    index["entries"][0]["forecast_file"] = "../elsewhere.csv"
    (tmp_path / "h" / INDEX_FILE).write_text(json.dumps(index))
    with pytest.raises(InputError) as info:
        IterationHistory(tmp_path / "h")
    assert info.value.location == "entries[0].forecast_file"
