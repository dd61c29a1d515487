"""Pole-mapped discretisation (eq. 22–25) against python-control."""

from __future__ import annotations

import control
import numpy as np
import pytest

from hrt_gui.model.discrete import delay_samples, pole_mapped, shift


@pytest.mark.parametrize(("omega", "zeta"), [(880.0, 0.7), (1400.0, 0.05), (500.0, 1.5)])
def test_poles_and_gain_match_python_control_matched_discretisation(omega, zeta) -> None:
    ts = 1e-4
    model = pole_mapped(omega, zeta, ts)
    # Reference: python-control's 'matched' c2d maps poles by z = exp(sT) (independent library).
    reference = control.sample_system(
        control.tf([omega**2], [1, 2 * zeta * omega, omega**2]), ts, method="matched"
    )
    np.testing.assert_allclose(
        np.sort_complex(np.roots(model.denominator)), np.sort_complex(reference.poles()), rtol=1e-10
    )
    assert model.filter(np.ones(20000))[-1] == pytest.approx(1.0, rel=1e-9)  # unity DC gain
    assert control.dcgain(reference) == pytest.approx(1.0, rel=1e-9)


def test_inverse_undoes_forward_from_steady_state() -> None:
    model = pole_mapped(880.0, 0.7, 1e-4)
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.normal(size=2000))
    y = model.filter(x, initial_value=x[0])
    np.testing.assert_allclose(model.inverse(y), x, atol=1e-9)


def test_delay_samples_rounds_to_nearest() -> None:
    assert delay_samples(1.5e-3, 1e-4) == 15
    assert delay_samples(1.54e-3, 1e-4) == 15
    assert delay_samples(1.56e-3, 1e-4) == 16
    np.testing.assert_array_equal(shift(np.arange(5.0), 2), [0, 0, 0, 1, 2])
    np.testing.assert_array_equal(shift(np.arange(5.0), -2), [2, 3, 4, 4, 4])
