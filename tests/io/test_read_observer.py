"""Readers show a ReadObserver the metadata first, then each channel, as the record holds it."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.io.hdf5 import READ_ORDER, read_record_h5
from hrt_gui.io.project import Project, load_project, save_project
from hrt_gui.io.records import read_record, write_record
from tests.io.conftest import make_record


class Log:
    def __init__(self) -> None:
        self.events: list[tuple[str, object]] = []

    def begin(self, metadata, channels) -> None:
        self.events.append(("begin", (dict(metadata), tuple(channels))))

    def channel(self, name, values) -> None:
        self.events.append((name, values))


@pytest.mark.parametrize("ext", [".h5", ".csv", ".rsp"])
@pytest.mark.parametrize("velocity", [True, False])
def test_observer_sees_what_the_record_holds(tmp_path, ext, velocity) -> None:
    path = tmp_path / f"r{ext}"
    write_record(path, make_record(velocity=velocity))
    log = Log()
    record = read_record(path, observer=log)
    kind, (metadata, names) = log.events[0]
    assert kind == "begin"
    assert metadata == record.metadata
    channels = record.channels()
    assert names == tuple(n for n in READ_ORDER if n in channels)
    assert [name for name, _ in log.events[1:]] == list(names)
    for name, values in log.events[1:]:
        assert values is channels[name]  # the very arrays, no copies


def test_hdf5_delivers_time_and_position_before_the_rest(tmp_path) -> None:
    path = tmp_path / "r.h5"
    write_record(path, make_record())
    log = Log()
    read_record_h5(path, observer=log)
    assert [name for name, _ in log.events[1:3]] == ["time_s", "position_m"]


def test_project_records_are_observed_too(tmp_path) -> None:
    path = tmp_path / "p.h5"
    save_project(path, Project(records={"a": ("test", make_record())}))
    log = Log()
    record = read_record(path, name="a", observer=log)
    assert [n for n, _ in log.events[1:]] == [n for n in READ_ORDER if n in record.channels()]
    assert load_project(path).records["a"][1].n_samples == record.n_samples


def test_a_record_that_fails_its_checks_is_not_returned(tmp_path) -> None:
    # The observer may have seen channels; the reader still refuses the record.
    import h5py

    path = tmp_path / "r.h5"
    write_record(path, make_record())
    with h5py.File(path, "r+") as handle:
        handle["entry/data/time_s"][5] = handle["entry/data/time_s"][4]
    log = Log()
    with pytest.raises(InputError, match="time does not increase"):
        read_record(path, observer=log)
    assert log.events and log.events[1][0] == "time_s"
    assert isinstance(log.events[1][1], np.ndarray)
