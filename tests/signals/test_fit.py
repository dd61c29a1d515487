"""The one fit figure: MATLAB ``compare``'s normalised RMS fit and its edge cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrt_gui.gui import overlay_kernels as compiled
from hrt_gui.identification import combined_fit, nrmse_fit
from hrt_gui.signals.fit import fit_from_sums
from hrt_gui.signals.fit import nrmse_fit as shared_fit


def test_fit_figure_closed_form() -> None:
    y = np.array([1.0, 2.0, 3.0, 4.0])
    yhat = y + np.array([0.5, -0.5, 0.5, -0.5])
    # ‖y − ŷ‖ = 1, ‖y − mean(y)‖ = √5: fit = 100 (1 − 1/√5) (the formula by hand).
    assert shared_fit(y, yhat) == pytest.approx(100.0 * (1.0 - 1.0 / math.sqrt(5.0)))
    assert shared_fit(y, y) == 100.0
    assert shared_fit(y, np.full(4, y.mean())) == pytest.approx(0.0)


def test_constant_measurement_is_defined_once() -> None:
    # The limit of the formula: exact match 100 %, any miss -inf (module docstring).
    assert shared_fit(np.ones(5), np.ones(5)) == 100.0
    assert shared_fit(np.ones(5), np.zeros(5)) == -math.inf
    assert math.isnan(shared_fit(np.array([]), np.array([])))
    assert fit_from_sums(0.0, 0.0, 3) == 100.0
    assert fit_from_sums(0.0, 1.0, 3) == -math.inf


@pytest.mark.parametrize(
    ("measured", "model"),
    [
        (np.ones(10), np.zeros(10)),
        (np.ones(10), np.ones(10)),
        (np.linspace(0.0, 1.0, 10), np.linspace(0.1, 0.9, 10)),
    ],
)
def test_identification_gui_and_kernels_quote_the_same_figure(measured, model) -> None:
    from hrt_gui.gui import backend

    expected = shared_fit(measured, model)
    assert nrmse_fit(measured, model) == expected
    assert backend.fit_percent(measured, model) == pytest.approx(expected, rel=1e-12)
    assert combined_fit([measured], [model]) == pytest.approx(expected, rel=1e-12)
    assert compiled.fit_only(measured, model) == pytest.approx(expected, rel=1e-12)
    assert compiled.residual_and_fit(measured, model)[1] == pytest.approx(expected, rel=1e-12)
