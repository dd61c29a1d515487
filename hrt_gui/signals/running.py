"""Running median, maximum and minimum over an odd window, edges held ("nearest").

Why a hand-written path exists: the start-up time of ``hrt iterate``. These are
``scipy.ndimage.median_filter``, ``maximum_filter1d`` and ``minimum_filter1d`` with
``mode="nearest"``, the only ndimage functions a learning iteration calls (the specimen's
peak force without its ringing, the fracture detector, the drive envelope of the
drive/record check); importing :mod:`scipy.ndimage` costs about 0.25–0.4 s
(``python -X importtime``, load average about 1). A median, maximum or minimum of an odd
number of samples is one of those samples, so numpy gives exactly ndimage's numbers
(``tests/signals/test_running.py`` holds them equal).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hrt_gui.record import FloatArray

#: Output samples computed at once: bounds the window copy to a few MB on long records.
CHUNK = 1 << 15


def _running(values: FloatArray, width: int, reduce: Callable[..., np.ndarray]) -> FloatArray:
    values = np.asarray(values, dtype=np.float64)
    width = int(width)
    if width < 1 or width % 2 == 0:
        raise ValueError(f"running window must be an odd number of samples, got {width}")
    if values.ndim != 1:
        raise ValueError("running filters take one signal (1-D)")
    if values.size == 0 or width == 1:
        return values.copy()
    half = width // 2
    padded = np.pad(values, half, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, width)
    out = np.empty(values.size)
    for start in range(0, values.size, CHUNK):
        out[start : start + CHUNK] = reduce(windows[start : start + CHUNK], axis=-1)
    return out


def running_median(values: FloatArray, width: int) -> FloatArray:
    """``scipy.ndimage.median_filter(values, size=width, mode="nearest")`` for odd widths."""
    return _running(values, width, np.median)


def running_max(values: FloatArray, width: int) -> FloatArray:
    """``scipy.ndimage.maximum_filter1d(values, size=width, mode="nearest")``, odd widths."""
    return _running(values, width, np.max)


def running_min(values: FloatArray, width: int) -> FloatArray:
    """``scipy.ndimage.minimum_filter1d(values, size=width, mode="nearest")``, odd widths."""
    return _running(values, width, np.min)
