"""How an update's forecast change met the measured one (model_based/change_agreement.py).

Records made here with a velocity channel (so the figures are exact, no filter): a force
plateau from 10 ms to 20 ms is the test; the changes are set per sample, so every
residual below is the closed form ``‖a − b‖ / ‖a‖`` of the arrays given.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrt_gui.learning.model_based.change_agreement import (
    BEFORE_BREAK_S,
    PENALTY_FACTOR,
    caution_summary,
    change_agreement,
    change_penalty_factor,
)
from hrt_gui.record import Record

RATE_HZ = 10_000.0
N = 400
T = np.arange(N) / RATE_HZ
HIT_S, BREAK_S = 10e-3, 20e-3


def _record(velocity: np.ndarray, *, loaded: bool = True, break_s: float = BREAK_S) -> Record:
    force = np.where((T >= HIT_S) & (T < break_s), 50e3, 0.0) if loaded else np.zeros(N)
    return Record(
        T.copy(),
        np.zeros(N),
        np.cumsum(velocity) / RATE_HZ,
        force,
        velocity_m_s=velocity.copy(),
    )


def _test_samples() -> np.ndarray:
    """The samples the comparison reads: hit to break without the last 0.3 ms."""
    # The shared detector puts the break half way into the force's collapse.
    return (T >= HIT_S) & (T <= BREAK_S - 0.5 / RATE_HZ - BEFORE_BREAK_S)


def test_a_forecast_that_got_the_change_right_scores_zero() -> None:
    before = np.full(N, 5.0)
    shot = before + 0.3 * np.sin(2 * np.pi * 200 * T)
    agreement = change_agreement(_record(before), _record(shot), T, shot)
    assert agreement.relative_residual == pytest.approx(0.0, abs=1e-12)
    assert agreement.ratio == pytest.approx(1.0)
    assert not agreement.poor


def test_residual_and_ratio_are_the_closed_form_over_the_test() -> None:
    before = np.full(N, 5.0)
    measured_change = 0.2 * np.sin(2 * np.pi * 150 * T)
    shot = before + measured_change
    forecast = before + 2.0 * measured_change  # the model overrates the change twice
    # Outside the test the forecast is wrong by a lot: the comparison does not read it.
    forecast[~((T >= HIT_S) & (T < BREAK_S))] += 3.0
    agreement = change_agreement(_record(before), _record(shot), T, forecast)
    inside = _test_samples()
    a, b = measured_change[inside], 2.0 * measured_change[inside]
    assert agreement.samples == int(inside.sum())
    assert agreement.relative_residual == pytest.approx(np.linalg.norm(a - b) / np.linalg.norm(a))
    assert agreement.ratio == pytest.approx(0.5)  # half of the forecast change was delivered


def test_a_forecast_of_the_wrong_sign_is_worse_than_none_and_raises_the_penalty() -> None:
    before = np.full(N, 5.0)
    change = 0.1 * np.cos(2 * np.pi * 300 * T)
    agreement = change_agreement(_record(before), _record(before + change), T, before - change)
    assert agreement.relative_residual == pytest.approx(2.0)
    assert agreement.poor
    assert change_penalty_factor(agreement) == PENALTY_FACTOR
    assert change_penalty_factor(None) == 1.0


def test_the_test_is_the_overlap_of_both_tests() -> None:
    """The later hit to the earlier break: a shot breaking at 15 ms bounds the span."""
    before = np.full(N, 5.0)
    shot = before + 0.1
    agreement = change_agreement(_record(before), _record(shot, break_s=15e-3), T, shot)
    expected = (T >= HIT_S) & (T <= 15e-3 - 0.5 / RATE_HZ - BEFORE_BREAK_S)
    assert agreement.samples == int(expected.sum())


@pytest.mark.parametrize(
    "case",
    ["short test", "no change measured", "no hit"],
)
def test_no_figure_where_the_change_cannot_be_rated(case) -> None:
    before = np.full(N, 5.0)
    shot = before + 0.1
    if case == "short test":
        # 0.8 ms from hit to break: fewer than ten samples once the last 0.3 ms is left out.
        agreement = change_agreement(
            _record(before, break_s=10.8e-3), _record(shot, break_s=10.8e-3), T, shot
        )
    elif case == "no change measured":
        agreement = change_agreement(_record(before), _record(before), T, shot)
    else:
        agreement = change_agreement(_record(before, loaded=False), _record(shot), T, shot)
    assert math.isnan(agreement.relative_residual) and math.isnan(agreement.ratio)
    assert not agreement.poor and change_penalty_factor(agreement) == 1.0


def test_a_forecast_on_a_coarser_drive_grid_is_read_at_the_records_samples() -> None:
    """A drive at 5 kHz, records at 10 kHz: the forecast is interpolated, not indexed."""
    before = np.full(N, 5.0)
    change = 0.1 * T / T[-1]  # a ramp: linear interpolation is exact
    coarse_t = T[::2]
    agreement = change_agreement(
        _record(before), _record(before + change), coarse_t, 5.0 + change[::2]
    )
    assert agreement.relative_residual == pytest.approx(0.0, abs=1e-9)


def test_the_penalty_factor_reads_a_stored_residual_too() -> None:
    assert change_penalty_factor(1.5) == PENALTY_FACTOR
    assert change_penalty_factor(0.9) == 1.0
    assert change_penalty_factor(math.nan) == 1.0 and change_penalty_factor(None) == 1.0


def test_a_change_within_sensor_noise_is_not_rated() -> None:
    """An update that kept the last drive: its shot differs by noise only (closed form:
    RMS 0.005 m/s, half the floor), whatever the forecast says."""
    from hrt_gui.learning.model_based.change_agreement import NOISE_FLOOR_M_S

    before = np.full(N, 5.0)
    noise = 0.5 * NOISE_FLOOR_M_S * np.sign(np.sin(2 * np.pi * 1000 * T + 0.1))
    agreement = change_agreement(_record(before), _record(before + noise), T, before + 0.3)
    assert math.isnan(agreement.relative_residual) and change_penalty_factor(agreement) == 1.0


@pytest.mark.parametrize(
    ("scale", "change", "expected"),
    [
        (
            4.0,
            "",
            "more cautious above the valve bandwidth (λ_Q × 4: 1 earlier forecast(s) × 4)",
        ),
        (
            0.5,
            "",
            "sharper above the valve bandwidth (λ_Q × 0.5: 1 earlier forecast(s) × 0.5)",
        ),
        (
            1.0,
            "run 2's change foreseen worse than none × 4",
            "as cautious above the valve bandwidth as the first update (λ_Q × 1:"
            " 1 earlier forecast(s) × 0.25; run 2's change foreseen worse than none × 4)",
        ),
    ],
)
def test_the_caution_is_worded_with_both_reasons_and_when_they_cancel(
    scale: float, change: str, expected: str
) -> None:
    earlier = f"1 earlier forecast(s) × {0.25 if change else scale:g}"
    assert caution_summary(scale, earlier, change) == expected
