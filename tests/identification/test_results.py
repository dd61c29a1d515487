"""Fit figures and Jacobian uncertainties against closed forms and scipy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize, signal

from hrt_gui.identification.results import (
    FitResult,
    RecordFit,
    combined_fit,
    jacobian_uncertainties,
    nrmse_fit,
    residual_correlation_length,
)


def test_nrmse_fit_closed_forms() -> None:
    y = np.array([1.0, 2.0, 3.0, 4.0])
    assert nrmse_fit(y, y) == 100.0
    # The mean as a "model" scores exactly 0 %.
    assert nrmse_fit(y, np.full(4, y.mean())) == pytest.approx(0.0)
    # ‖y − ŷ‖ = 1 and ‖y − ȳ‖ = sqrt(5): fit = 100 (1 − 1/sqrt 5).
    yhat = y + np.array([1.0, 0.0, 0.0, 0.0])
    assert nrmse_fit(y, yhat) == pytest.approx(100.0 * (1.0 - 1.0 / np.sqrt(5.0)))
    assert nrmse_fit(np.ones(3), np.zeros(3)) == float("-inf")


def test_combined_fit_removes_each_records_mean() -> None:
    a = np.array([0.0, 1.0, 0.0, 1.0])
    b = a + 10.0
    # Offsetting records would flatter a global fit; per-record means keep it honest.
    assert combined_fit([a, b], [a + 0.5, b - 0.5]) == pytest.approx(0.0)
    assert nrmse_fit(np.concatenate([a, b]), np.concatenate([a + 0.5, b - 0.5])) > 80


def test_fit_result_concatenates_segments_on_one_time_axis() -> None:
    t = np.arange(5) * 0.1
    seg = RecordFit("r", t + 3.0, np.ones(5), np.zeros(5))
    result = FitResult("x", {}, {}, 0.0, (seg, seg))
    assert np.allclose(np.diff(result.time_s), 0.1)
    assert result.residual.shape == (10,)
    assert result.summary()["records"][0]["source"] == "r"


def test_jacobian_uncertainties_match_curve_fit() -> None:
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 1.0, 200)
    y = 2.0 + 3.0 * x + rng.normal(0.0, 0.1, x.size)
    popt, pcov = optimize.curve_fit(lambda x, a, b: a + b * x, x, y)
    jac = np.column_stack((np.ones_like(x), x))
    sigma = jacobian_uncertainties(jac, y - (popt[0] + popt[1] * x))
    assert np.allclose(sigma, np.sqrt(np.diag(pcov)), rtol=1e-6)


def test_undetermined_parameter_has_infinite_uncertainty() -> None:
    jac = np.column_stack((np.ones(10), np.zeros(10)))
    sigma = jacobian_uncertainties(jac, np.full(10, 0.1))
    assert np.isfinite(sigma[0]) and np.isinf(sigma[1])


def test_correlation_length_of_white_and_filtered_noise() -> None:
    rng = np.random.default_rng(0)
    white = rng.normal(size=20000)
    assert residual_correlation_length(white) < 1.5
    # A first-order low-pass with pole p: 1 + 2 Σ p^k = (1 + p)/(1 − p) = 19 for p = 0.9.
    coloured = signal.lfilter([1.0], [1.0, -0.9], white)
    assert 14 < residual_correlation_length(coloured) < 24
