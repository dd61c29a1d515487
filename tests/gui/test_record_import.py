"""Preparing a record's display while it is read gives what the serial path computes."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.gui import backend
from hrt_gui.gui.record_import import PartialRecord, PrepareWhileReading
from hrt_gui.identification.physical import initial_model
from hrt_gui.io.records import read_record, write_record
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.record import Record


@pytest.fixture(scope="module")
def model():
    return initial_model(load_reference_machine())


def _record(n=40_000, velocity=False, metadata=None) -> Record:
    rate = 2e4
    t = np.arange(n) / rate
    v = 3.0 * (1.0 - np.exp(-t / 0.02))
    rng = np.random.default_rng(1)
    return Record(
        t,
        np.full(n, 1.2) + 0.3 * (t > 1.0),
        np.cumsum(v) / rate + 1e-6 * rng.standard_normal(n),
        np.where(t > 1.5, 2e4, 0.0),
        velocity_m_s=v if velocity else None,
        metadata=metadata or {},
    )


def _threads() -> set[str]:
    return {t.name for t in threading.enumerate() if t.name.startswith("hrt-import")}


@pytest.mark.parametrize("suffix", [".h5", ".csv"])
@pytest.mark.parametrize("role", ["calibration", "specimen", "square_wave"])
@pytest.mark.parametrize("velocity", [False, True])
def test_prepared_overlay_equals_the_serial_one(tmp_path, model, suffix, role, velocity):
    path = tmp_path / f"run{suffix}"
    write_record(path, _record(velocity=velocity, metadata={"mean_velocity_m_s": "2.9"}))
    seen = []

    def display(overlay):
        seen.append(overlay)

    prep = PrepareWhileReading(role, "run", model, display=display)
    try:
        record = read_record(path, observer=prep)
        assert prep.attach(record)
    finally:
        prep.close()
    assert _threads() == set()
    cached = record._gui_overlay[2]
    assert seen and seen[0] is cached
    reference = read_record(path)  # the serial path on a fresh copy
    expected = backend.step_overlay(role, "run", model, reference)
    np.testing.assert_array_equal(cached.measured, expected.measured)
    np.testing.assert_array_equal(cached.model, expected.model)
    np.testing.assert_array_equal(np.asarray(cached.residual), np.asarray(expected.residual))
    assert cached.fit_percent == expected.fit_percent
    # The panel's own call finds the prepared overlay instead of computing again.
    assert backend.step_overlay(role, "run", model, record).model is cached.model


def test_shut_valve_records_get_only_the_velocity(tmp_path, model):
    path = tmp_path / "shut.h5"
    write_record(path, _record())
    prep = PrepareWhileReading("shut_valve", "shut", model)
    try:
        record = read_record(path, observer=prep)
        assert not prep.attach(record)
    finally:
        prep.close()
    assert not hasattr(record, "_gui_overlay")
    np.testing.assert_array_equal(
        backend.measured_velocity(record), backend.measured_velocity(read_record(path))
    )


def test_nothing_is_attached_to_another_record(tmp_path, model):
    path = tmp_path / "a.h5"
    write_record(path, _record())
    prep = PrepareWhileReading("calibration", "a", model)
    try:
        read_record(path, observer=prep)
        other = read_record(path)  # equal values, other arrays
        assert not prep.attach(other)
    finally:
        prep.close()
    assert not hasattr(other, "_gui_overlay") and not hasattr(other, "_gui_velocity")


def test_a_failed_read_leaves_no_thread_behind(tmp_path, model):
    path = tmp_path / "bad.h5"
    good = _record()
    t = good.time_s.copy()
    t[500] += 0.4 * good.dt_s  # not uniform: the reader refuses it after all channels
    write_record(path, good)
    import h5py

    with h5py.File(path, "r+") as handle:
        handle["entry/data/time_s"][...] = t
    prep = PrepareWhileReading("calibration", "bad", model)
    with pytest.raises(InputError, match="not uniformly sampled"):
        try:
            read_record(path, observer=prep)
        finally:
            prep.close()
    assert _threads() == set()


def test_partial_record_uses_the_record_formulas():
    record = _record(n=1234)
    partial = PartialRecord(record.channels(), record.metadata)
    assert partial.n_samples == record.n_samples
    assert partial.dt_s == record.dt_s
    assert partial.sample_rate_Hz == record.sample_rate_Hz


def test_window_import_draws_the_prepared_overlay(window, qtbot, tmp_path):
    # A record above the level-of-detail threshold: envelopes and the on-demand
    # residual are exercised; the panel draws the overlay prepared during the read.
    from hrt_gui.gui.overlay_kernels import AVAILABLE, Difference
    from hrt_gui.gui.plots import LOD_SAMPLES

    n = LOD_SAMPLES + 50_001
    path = tmp_path / "long_run.h5"
    write_record(path, _record(n=n))
    panel = window.panels["calibration"]
    window.tabs.setCurrentWidget(panel)
    with qtbot.waitSignal(window.record_imported, timeout=60_000) as signal:
        window.import_record(path)
    name = signal.args[0]
    role, record = window.session.records[name]
    assert role == "calibration" and hasattr(record, "_gui_overlay")
    names = [panel.record_list.item(i).text() for i in range(panel.record_list.count())]
    panel.record_list.setCurrentRow(names.index(name))
    model_curve = panel.overlay.model_curves[0]
    assert model_curve.full_data[1] is record._gui_overlay[2].model
    assert model_curve.full_data[1].size == n
    assert panel.overlay.measured_curves[0].yData.size < n  # an envelope was drawn
    residual = panel.overlay.residual_curves[0].full_data[1]
    assert isinstance(residual, Difference) or not AVAILABLE
    expected = backend.step_overlay("calibration", name, window.session.model, read_record(path))
    np.testing.assert_array_equal(model_curve.full_data[1], expected.model)
