"""The one record-velocity rule and the one cached design of the velocity filter."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from hrt_gui.errors import InputError
from hrt_gui.record import Record
from hrt_gui.signals.filters import (
    VELOCITY_CHANNEL,
    _cached_sos,
    cutoff_for_rate,
    record_velocity,
    record_velocity_source,
    velocity_filter_sos,
    velocity_from_position,
)


def _record(rate_Hz: float, with_channel: bool) -> Record:
    t = np.arange(4000) / rate_Hz
    position = 0.01 * np.sin(2 * np.pi * 5 * t)
    channel = 0.5 + 0.0 * t if with_channel else None
    return Record(t, np.zeros_like(t), position, np.zeros_like(t), velocity_m_s=channel)


def test_velocity_filter_design_is_scipys_butterworth() -> None:
    # Reference: scipy.signal.butter, the design of the paper's ref. 11 filter.
    expected = signal.butter(4, 500.0 / 5000.0, btype="low", output="sos")
    np.testing.assert_array_equal(velocity_filter_sos(500.0, 10_000.0), expected)
    second = signal.butter(2, 100.0 / 5000.0, btype="low", output="sos")
    np.testing.assert_array_equal(velocity_filter_sos(100.0, 10_000.0, order=2), second)


def test_velocity_filter_design_is_made_once_per_cutoff_and_rate() -> None:
    _cached_sos.cache_clear()
    first = velocity_filter_sos(432.0, 12_345.0)
    first[0, 0] = 99.0  # a caller scribbling on its copy does not reach the cache
    again = velocity_filter_sos(432.0, 12_345.0)
    info = _cached_sos.cache_info()
    assert (info.misses, info.hits) == (1, 1)
    assert again[0, 0] != 99.0
    velocity_filter_sos(433.0, 12_345.0)
    assert _cached_sos.cache_info().misses == 2


def test_velocity_filter_design_refuses_a_cutoff_beyond_nyquist() -> None:
    with pytest.raises(InputError, match="Nyquist"):
        velocity_filter_sos(600.0, 1000.0)


def test_record_velocity_prefers_the_velocity_channel() -> None:
    record = _record(10_000.0, with_channel=True)
    np.testing.assert_array_equal(record_velocity(record), record.velocity_m_s)
    assert record_velocity_source(record) == VELOCITY_CHANNEL
    # From the position on request (the identification fits' choice).
    derived = record_velocity(record, channel=False)
    np.testing.assert_array_equal(
        derived, velocity_from_position(record.position_m, 10_000.0, 500.0)
    )
    assert "500 Hz" in record_velocity_source(record, channel=False)


def test_record_velocity_from_the_lvdt_is_its_derivative() -> None:
    record = _record(10_000.0, with_channel=False)
    velocity = record_velocity(record)
    t = record.time_s
    expected = 0.01 * 2 * np.pi * 5 * np.cos(2 * np.pi * 5 * t)  # closed form
    inner = slice(200, -200)
    np.testing.assert_allclose(velocity[inner], expected[inner], atol=1e-3 * expected.max())


def test_record_velocity_limits_the_cutoff_at_low_rates() -> None:
    # 500 Hz does not fit under a 1 kHz record's Nyquist frequency: 0.45 × 1 kHz is used.
    record = _record(1000.0, with_channel=False)
    assert cutoff_for_rate(500.0, 1000.0) == pytest.approx(450.0)
    np.testing.assert_array_equal(
        record_velocity(record), velocity_from_position(record.position_m, 1000.0, 450.0)
    )
    assert "450 Hz" in record_velocity_source(record)


def test_record_velocity_of_some_samples_is_that_of_the_slice() -> None:
    record = _record(10_000.0, with_channel=False)
    part = slice(1000, 2000)
    np.testing.assert_array_equal(
        record_velocity(record, samples=part),
        velocity_from_position(record.position_m[part], 10_000.0, 500.0),
    )
