"""The numpy Butterworth design and IIR filters against scipy.signal, their reference.

Reference values: ``scipy.signal.butter(..., output="sos")``, ``sosfilt``, ``sosfilt_zi``,
``sosfiltfilt``, ``lfilter`` and ``lfilter_zi`` on the same inputs (scipy is the library
:mod:`hrt_gui.signals.iir` reproduces), to 1e-12 relative.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from hrt_gui.signals import iir

RTOL = 1e-12
ORDERS = (2, 4, 6, 8)
CUTOFFS = (0.005, 0.05, 0.1, 0.45, 0.9)


def _close(actual, expected, rtol: float = RTOL) -> None:
    scale = max(float(np.max(np.abs(expected))), 1e-300)
    np.testing.assert_allclose(actual, expected, rtol=0.0, atol=rtol * scale)


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("cutoff", CUTOFFS)
def test_butterworth_sections_are_scipys(order: int, cutoff: float) -> None:
    expected = signal.butter(order, cutoff, btype="low", output="sos")
    actual = iir.butter_lowpass_sos(order, cutoff)
    assert actual.shape == expected.shape
    _close(actual, expected)


@pytest.mark.parametrize("order", [0, 3, 5, -2])
def test_butterworth_refuses_odd_or_non_positive_orders(order: int) -> None:
    with pytest.raises(ValueError, match="even and positive"):
        iir.butter_lowpass_sos(order, 0.1)


@pytest.mark.parametrize("cutoff", [0.0, 1.0, -0.1, 1.5])
def test_butterworth_refuses_a_cutoff_outside_nyquist(cutoff: float) -> None:
    with pytest.raises(ValueError, match="0 < Wn < 1"):
        iir.butter_lowpass_sos(4, cutoff)


@pytest.mark.parametrize("order", ORDERS)
def test_sosfilt_zi_is_scipys(order: int) -> None:
    sos = signal.butter(order, 0.07, output="sos")
    _close(iir.sosfilt_zi(sos), signal.sosfilt_zi(sos))


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("cutoff", (0.01, 0.1, 0.45))
@pytest.mark.parametrize("n", (2, 31, 751))
@pytest.mark.parametrize("padlen", (None, 0, 6, "max"))
def test_sosfiltfilt_is_scipys(order: int, cutoff: float, n: int, padlen) -> None:
    sos = signal.butter(order, cutoff, output="sos")
    x = np.random.default_rng(n + order).normal(size=n).cumsum()
    pad = n - 1 if padlen == "max" else padlen
    try:
        expected = signal.sosfiltfilt(sos, x, padlen=pad, padtype="odd")
    except ValueError as error:
        with pytest.raises(ValueError) as ours:
            iir.sosfiltfilt(sos, x, padlen=pad, padtype="odd")
        assert str(ours.value) == str(error)
        return
    _close(iir.sosfiltfilt(sos, x, padlen=pad, padtype="odd"), expected)


def test_sosfiltfilt_of_a_signal_not_longer_than_padlen_is_scipys_error() -> None:
    sos = signal.butter(4, 0.1, output="sos")
    x = np.arange(15.0)  # default pad: 3 x (2 x 2 sections + 1) = 15 samples (scipy)
    with pytest.raises(ValueError, match="greater than padlen, which is 15") as error:
        iir.sosfiltfilt(sos, x)
    with pytest.raises(ValueError) as reference:
        signal.sosfiltfilt(sos, x)
    assert str(error.value) == str(reference.value)


def test_sosfiltfilt_without_padding_is_scipys() -> None:
    sos = signal.butter(2, 0.2, output="sos")
    x = np.random.default_rng(3).normal(size=50)
    _close(iir.sosfiltfilt(sos, x, padtype=None), signal.sosfiltfilt(sos, x, padtype=None))


def test_sosfiltfilt_refuses_other_padtypes() -> None:
    sos = signal.butter(2, 0.2, output="sos")
    with pytest.raises(ValueError, match="padtype"):
        iir.sosfiltfilt(sos, np.ones(40), padtype="even")


@pytest.mark.parametrize("axis", [0, 1, -1])
def test_sosfiltfilt_along_an_axis_of_a_matrix_is_scipys(axis: int) -> None:
    """Both axes as the model-based forecast filters a matrix (``padlen=0``) and by rows."""
    sos = signal.butter(2, 0.15, output="sos")
    x = np.random.default_rng(5).normal(size=(40, 33))
    for padlen in (0, None):
        expected = signal.sosfiltfilt(sos, x, axis=axis, padlen=padlen)
        _close(iir.sosfiltfilt(sos, x, axis=axis, padlen=padlen), expected)


@pytest.mark.parametrize("n", (1, 2, 100))
def test_sosfilt_with_and_without_initial_state_is_scipys(n: int) -> None:
    sos = signal.butter(4, 0.3, output="sos")
    x = np.random.default_rng(n).normal(size=n)
    _close(iir.sosfilt(sos, x), signal.sosfilt(sos, x))
    zi = signal.sosfilt_zi(sos) * 0.7
    y, final = iir.sosfilt(sos, x, zi=zi)
    y_ref, final_ref = signal.sosfilt(sos, x, zi=zi)
    _close(y, y_ref)
    _close(final, final_ref)


def test_sosfilt_refuses_sections_of_the_wrong_shape() -> None:
    with pytest.raises(ValueError, match="shape"):
        iir.sosfilt(np.ones((2, 5)), np.ones(10))


@pytest.mark.parametrize(
    ("b", "a"),
    [
        ([0.3], [1.0, -0.9, 0.2]),  # the pole-mapped models of eq. 22–23
        ([0.05, 0.1], [1.0, -0.85]),
        ([1.0, 2.0, 1.0], [2.0, -1.0, 0.3]),  # a[0] != 1 is normalised as scipy does
        ([0.5, 0.25], [1.0]),  # FIR: a padded with zeros as scipy does
    ],
)
def test_lfilter_and_lfilter_zi_are_scipys(b, a) -> None:
    x = np.random.default_rng(11).normal(size=300)
    _close(iir.lfilter(b, a, x), signal.lfilter(b, a, x))
    zi_ref = signal.lfilter_zi(b, a)
    zi = iir.lfilter_zi(b, a)
    assert zi.shape == zi_ref.shape
    _close(zi, zi_ref)
    y, final = iir.lfilter(b, a, x, zi=zi_ref * -1.3)
    y_ref, final_ref = signal.lfilter(b, a, x, zi=zi_ref * -1.3)
    _close(y, y_ref)
    _close(final, final_ref)


def test_lfilter_refuses_more_than_one_section() -> None:
    with pytest.raises(ValueError, match="at most 3"):
        iir.lfilter([1.0], [1.0, 0.1, 0.1, 0.1], np.ones(5))


def test_the_velocity_filter_design_is_scipys_for_odd_orders_too() -> None:
    """filters.velocity_filter_sos: even orders by iir, odd ones by scipy (same numbers)."""
    from hrt_gui.signals.filters import velocity_filter_sos

    for order in (1, 2, 3, 4, 5):
        expected = signal.butter(order, 500.0 / 5000.0, output="sos")
        _close(velocity_filter_sos(500.0, 10_000.0, order), expected)


def test_butter_with_scipys_signature_designs_low_pass_sections_only() -> None:
    _close(iir.butter(2, 0.3, output="sos"), signal.butter(2, 0.3, output="sos"))
    with pytest.raises(ValueError, match="only low-pass sections"):
        iir.butter(2, 0.3, btype="high", output="sos")
    with pytest.raises(ValueError, match="only low-pass sections"):
        iir.butter(2, 0.3, output="ba")
