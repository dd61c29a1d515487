"""The folder-backed iteration history: store, reload, go back, never store unsafe drives."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrt_gui.errors import InputError, UnsafeDriveError
from hrt_gui.io.csv_records import read_drive_csv
from hrt_gui.learning import IterationSettings, constant_drive, iterate
from hrt_gui.learning.history import IterationHistory
from hrt_gui.learning.settings import default_limits
from hrt_gui.record import DriveSignal
from tests.learning.helpers import make_model, rig_record

TARGET = 3.0


def test_history_keeps_drives_records_settings_and_metrics(tmp_path) -> None:
    model = make_model(c1=0.7)
    history = IterationHistory(tmp_path / "h", default_limits(10.0))
    drive = constant_drive(model, TARGET, 0.08, 10_000.0)
    entry, _ = history.add_drive(drive, note="first run")
    settings = IterationSettings(c1=0.7)
    for _ in range(2):
        record = rig_record(history.drive(entry.index), model)
        result = iterate("linear", model, history.drive(entry.index), record, TARGET, settings)
        history.attach_record(entry.index, record, result.metrics)
        entry, report = history.add_result(result, entry.index, settings)
        assert report.ok
    reopened = IterationHistory(tmp_path / "h")
    assert len(reopened) == 3
    assert [e.parent for e in reopened.entries] == [None, 0, 1]
    assert reopened[1].settings == settings and reopened[1].method == "linear"
    assert reopened[0].metrics["e_max_m_s"] > reopened[1].metrics["e_max_m_s"]
    assert reopened.record(0).n_samples == rig_record(drive, model).n_samples
    assert reopened.record(2) is None
    # Drives read back bit for bit.
    assert np.array_equal(reopened.drive(0).drive_V, drive.drive_V)
    assert reopened.lineage(2) == [0, 1, 2]
    assert np.array_equal(reopened[2].drive.drive_V, reopened.drive(2).drive_V)
    assert reopened[0].record is not None and reopened[2].record is None
    index = json.loads((tmp_path / "h" / "history.json").read_text())
    assert index["schema_version"] == 2 and len(index["entries"]) == 3


def test_going_back_to_an_older_drive(tmp_path) -> None:
    model = make_model()
    history = IterationHistory(tmp_path / "h")
    first, _ = history.add_drive(constant_drive(model, TARGET, 0.08, 10_000.0))
    record = rig_record(history.drive(0), model)
    result = iterate("linear", model, history.drive(0), record, TARGET)
    history.add_result(result, 0, IterationSettings())
    out = tmp_path / "back.csv"
    history.restore(first.index, out)
    assert np.array_equal(read_drive_csv(out).drive_V, history.drive(0).drive_V)
    with pytest.raises(InputError, match="exists"):
        history.restore(first.index, out)
    # Branch from the old drive again: a new entry with parent 0, nothing lost.
    again, _ = history.add_result(result, 0, IterationSettings(c1=1.0))
    assert again.index == 2 and again.parent == 0 and len(history) == 3
    with pytest.raises(InputError, match="no iteration 7"):
        history.drive(7)


def test_history_refuses_an_unsafe_drive(tmp_path) -> None:
    history = IterationHistory(tmp_path / "h")
    history.add_drive(DriveSignal.uniform(np.full(100, 2.0), 10_000.0))
    changed = DriveSignal.uniform(np.full(100, 2.5), 10_000.0)
    with pytest.raises(UnsafeDriveError, match="outside the profiling window"):
        history.add_drive(changed, parent=0, window=(0.002, 0.004))
    assert len(IterationHistory(tmp_path / "h")) == 1
    assert not (tmp_path / "h" / "drive_001.csv").exists()
