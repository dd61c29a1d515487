"""The hit/break detector on hand-made force signals, and the errors over the test.

The signals are built so the right answer is known by construction: a load that rises
through the threshold at a chosen instant, a plateau with superposed ringing, a collapse
at a chosen instant followed by free ringing about zero (the grip on the load cell), and
Gaussian sensor noise. The detector against the virtual machine's true instants is
``tests/machine/test_fracture_on_the_family.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrt_gui.errors import RecordContentError
from hrt_gui.signals.fracture import detect_fracture
from hrt_gui.signals.metrics import fracture_index, trial_errors, velocity_errors

HIT_S, BREAK_S, LEVEL_N = 0.0400, 0.0473, 60e3


def synthetic(
    rate_Hz: float, ring_Hz: float = 3000.0, zeta: float = 0.05, noise_N: float = 40.0
) -> tuple[np.ndarray, np.ndarray]:
    """Force with a 0.2 ms rise at HIT_S, a ringing plateau, a collapse at BREAK_S."""
    t = np.arange(round(0.07 * rate_Hz)) / rate_Hz
    w = 2 * np.pi * ring_Hz
    decay = zeta * w
    rise = np.clip((t - HIT_S) / 0.2e-3, 0.0, 1.0)
    since_hit = np.clip(t - HIT_S, 0.0, None)
    loading = LEVEL_N * rise * (1.0 - 0.3 * np.exp(-decay * since_hit) * np.cos(w * since_hit))
    since_break = t - BREAK_S
    free = LEVEL_N * np.exp(-decay * since_break) * np.cos(w * since_break)
    force = np.where(t < BREAK_S, loading, free)
    rng = np.random.default_rng(3)
    return t, force + rng.normal(scale=noise_N, size=t.size)


@pytest.mark.parametrize("rate_Hz", [50_000.0, 10_000.0])
@pytest.mark.parametrize("zeta", [0.02, 0.1, 0.3])
def test_hit_and_break_within_a_tenth_of_a_millisecond(rate_Hz: float, zeta: float) -> None:
    t, force = synthetic(rate_Hz, zeta=zeta)
    events = detect_fracture(t, force)
    # The free ringing starts at the full level: it reaches half a sixth of a period
    # (56 us at 3 kHz) after the collapse, the detector's crossing.
    assert events.break_s == pytest.approx(BREAK_S, abs=0.1e-3)
    assert events.hit_s == pytest.approx(HIT_S, abs=0.1e-3)
    # The median spans 1.5 periods of the 30 % ringing: with 2 % damping the ringing does
    # not decay during the loading and the median keeps up to ~10 % of it.
    assert events.peak_N == pytest.approx(LEVEL_N, rel=0.05 if zeta >= 0.1 else 0.12)
    assert events.confidence > 0.8 and events.broke
    assert events.loading_s == pytest.approx(BREAK_S - HIT_S, abs=0.2e-3)


def test_coarse_logging_gives_midpoints_within_half_an_interval() -> None:
    t, force = synthetic(2_000.0, zeta=0.2)
    events = detect_fracture(t, force)
    assert events.resolution_s == pytest.approx(0.5e-3)
    assert abs(events.break_s - BREAK_S) <= 0.25e-3 + 0.1e-3
    assert abs(events.hit_s - HIT_S) <= 0.25e-3 + 0.1e-3


def test_a_noise_spike_before_the_hit_is_not_the_hit() -> None:
    t, force = synthetic(10_000.0)
    force[100] = 5e3  # 10 ms: one sample of interference above the threshold
    assert detect_fracture(t, force).hit_s == pytest.approx(HIT_S, abs=0.1e-3)


def test_a_specimen_that_does_not_break() -> None:
    t, force = synthetic(10_000.0)
    force[t >= BREAK_S] = LEVEL_N
    events = detect_fracture(t, force)
    assert not events.broke and math.isnan(events.break_s) and events.confidence == 0.0
    assert fracture_index(force, 10_000.0) == force.size - 1


def test_no_load_names_the_problem() -> None:
    with pytest.raises(RecordContentError, match="no force above the threshold of 1000 N"):
        detect_fracture(np.arange(10) * 1e-4, np.zeros(10), source="r.csv")


def test_fracture_index_is_the_last_loaded_sample() -> None:
    t, force = synthetic(10_000.0)
    index = fracture_index(force, 10_000.0)
    assert t[index] <= BREAK_S + 0.1e-3 < t[index + 1] + 0.1e-3
    assert force[index] > 0.5 * LEVEL_N


def test_trial_errors_beside_eq35() -> None:
    t, force = synthetic(10_000.0)
    # 5 m/s target; 0.4 m/s short during the test, a 2 m/s surge from 1 ms after the break.
    velocity = np.full(t.size, 5.0)
    velocity[(t >= HIT_S) & (t <= BREAK_S)] = 4.6
    velocity[(t > BREAK_S + 1e-3) & (t < BREAK_S + 4e-3)] = 7.0
    result = trial_errors(t, velocity, 5.0, force)
    assert result.eq35 == velocity_errors(t, velocity, 5.0, force)  # eq. 35 unchanged
    # eq. 35 counts the post-break ringing above 1 kN, where the piston surges
    assert result.eq35.e_max_m_s == pytest.approx(2.0)
    assert result.hit_to_break.e_max_m_s == pytest.approx(0.4)
    assert result.hit_to_break.e_mean_m_s == pytest.approx(0.4, abs=0.01)
    assert result.hit_to_break.window_start_s == pytest.approx(HIT_S, abs=0.1e-3)
    assert result.hit_to_break.window_end_s == pytest.approx(BREAK_S, abs=0.1e-3)
    assert result.post_break_overshoot_m_s == pytest.approx(2.0)
    assert set(result.as_dict()) == {"eq35", "hit_to_break", "post_break_overshoot_m_s", "fracture"}


def test_trial_errors_without_a_break_have_no_overshoot() -> None:
    t, force = synthetic(10_000.0)
    force[t >= BREAK_S] = LEVEL_N
    result = trial_errors(t, np.full(t.size, 4.0), 5.0, force)
    assert math.isnan(result.post_break_overshoot_m_s)
    assert result.hit_to_break.window_end_s == pytest.approx(t[-1])
