"""The ratio test that sets the model-based update's λ_Q from how its forecasts came true.

Reference values are closed forms of the rule in :mod:`hrt_gui.learning.model_based.agreement`
(ρ = (before − measured)/(before − forecast); ×4 below 1/4, ÷4 above 3/4).
"""

from __future__ import annotations

import math

import pytest

from hrt_gui.errors import InputError
from hrt_gui.learning.model_based.agreement import (
    PENALTY_STEP,
    SCALE_LIMIT,
    ForecastOutcome,
    penalty_scale,
)
from hrt_gui.learning.settings import IterationSettings


@pytest.mark.parametrize(
    ("before", "forecast", "measured", "ratio"),
    [
        (1.0, 0.5, 0.5, 1.0),  # the forecast came true
        (1.0, 0.5, 0.75, 0.5),  # half of the promised improvement
        (1.0, 0.5, 1.5, -1.0),  # worse than the run it was learnt from
        (1.0, 1.0, 0.9, 1.0),  # nothing promised, no worse
        (1.0, 1.2, 1.1, -1.0),  # nothing promised, worse
    ],
)
def test_ratio_is_the_share_of_the_promised_improvement_delivered(
    before, forecast, measured, ratio
) -> None:
    assert ForecastOutcome(before, forecast, measured).ratio() == pytest.approx(ratio)


def test_missing_figures_give_no_ratio_and_leave_the_scale() -> None:
    outcome = ForecastOutcome(1.0, math.nan, 0.5)
    assert outcome.ratio() is None
    assert penalty_scale([outcome]) == 1.0


def test_scale_grows_after_poor_forecasts_and_shrinks_after_good_ones() -> None:
    poor = ForecastOutcome(1.0, 0.2, 0.9)  # ρ = 0.125
    good = ForecastOutcome(1.0, 0.5, 0.45)  # ρ = 1.1
    middle = ForecastOutcome(1.0, 0.5, 0.75)  # ρ = 0.5
    assert penalty_scale([]) == 1.0
    assert penalty_scale([poor]) == PENALTY_STEP
    assert penalty_scale([good]) == 1.0 / PENALTY_STEP
    assert penalty_scale([middle]) == 1.0
    assert penalty_scale([poor, poor]) == PENALTY_STEP**2
    assert penalty_scale([poor, good]) == 1.0
    assert penalty_scale([poor] * 20) == SCALE_LIMIT
    assert penalty_scale([good] * 20) == 1.0 / SCALE_LIMIT


def test_settings_refuse_a_scale_that_is_not_positive() -> None:
    for value in (0.0, -1.0, math.inf):
        with pytest.raises(InputError) as info:
            IterationSettings(q_penalty_scale=value)
        assert "q_penalty_scale" in str(info.value)
    assert IterationSettings.from_dict({"method": "linear"}).q_penalty_scale == 1.0
