"""Running median, maximum and minimum against scipy.ndimage, their reference.

Reference values: ``scipy.ndimage.median_filter``, ``maximum_filter1d`` and
``minimum_filter1d`` with ``mode="nearest"`` on the same inputs; each output is one of the
input samples, so the two agree exactly.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from hrt_gui.signals import running


@pytest.mark.parametrize("n", (1, 2, 5, 6, 101, 70_000))
@pytest.mark.parametrize("width", (1, 3, 5, 21))
def test_running_filters_are_ndimages(n: int, width: int) -> None:
    x = np.random.default_rng(n * width).normal(size=n).cumsum()
    x[n // 3 :: 7] = 0.0  # ties
    median = ndimage.median_filter(x, size=width, mode="nearest")
    np.testing.assert_array_equal(running.running_median(x, width), median)
    np.testing.assert_array_equal(
        running.running_max(x, width), ndimage.maximum_filter1d(x, width, mode="nearest")
    )
    np.testing.assert_array_equal(
        running.running_min(x, width), ndimage.minimum_filter1d(x, width, mode="nearest")
    )


def test_an_empty_signal_stays_empty() -> None:
    assert running.running_median(np.array([]), 3).size == 0


@pytest.mark.parametrize("width", (0, 2, 4, -3))
def test_even_or_non_positive_windows_are_refused(width: int) -> None:
    with pytest.raises(ValueError, match="odd number"):
        running.running_max(np.ones(10), width)
