"""Where the forecast's model-error correction is read: by time or by the specimen's elongation.

The forecast of :mod:`.problem` is ``v̂(w) = v_measured + V[Y(w) − Y(w_k)]``, i.e. the
model's velocity under the new drive plus the model error of the last test,
``e = v_measured − V[Y(w_k)]``, read at the same *instant*. A drive that moves the
impact or the fracture then applies the error of one part of the last test to another
part of the next one: on the development machines the initial run of a strong specimen
breaks 10–17 ms later than a run at the target would, and its plateau error (a steady
deficit of ~1.5 m/s) landed after the forecast fracture.

:func:`error_source_index` gives, for every sample of the new forecast, the (fractional)
sample of the last test whose error applies there:

* ``"time"``: the same instant (the paper-style correction, eq. 35's samples unchanged);
* ``"elongation"``: before the forecast impact the same instant (run-up); from impact to
  fracture the sample of the last test at the same piston position, i.e. the same
  specimen elongation — the way the specimen itself is coupled to the model
  (:class:`~hrt_gui.learning.alignment.events.SpecimenMap`); after the fracture the
  same time since the fracture (the last test's break, not the end of the load cell's
  ringing above the threshold 2–3 ms later: ``problem.measured_test_span``);
* ``"impact"``: the same instant before the impact; from the impact on the error of the
  last test's impact instant, held (no correction inside the test beyond the impact).
"""

from __future__ import annotations

import numpy as np

from hrt_gui.learning.model_based.options import ERROR_INDEXES
from hrt_gui.record import FloatArray


def force_span(force_N: FloatArray, threshold_N: float) -> tuple[int, int] | None:
    """First and last sample above the force threshold (impact, fracture), or ``None``."""
    above = np.flatnonzero(np.asarray(force_N) > threshold_N)
    if above.size == 0:
        return None
    return int(above[0]), int(above[-1])


def error_source_index(
    mode: str,
    n: int,
    last_span: tuple[int, int] | None,
    last_position_m: FloatArray,
    new_span: tuple[int, int] | None,
    new_position_m: FloatArray,
) -> FloatArray:
    """Fractional sample of the last test whose model error applies at each new sample.

    Parameters
    ----------
    mode
        One of :data:`ERROR_INDEXES` (see the module docstring).
    n
        Number of samples of the forecast (the segment simulated).
    last_span, new_span
        ``(impact, fracture)`` sample indices of the last test (measured) and of the
        forecast (:func:`force_span`); ``None`` when there is no test.
    last_position_m, new_position_m
        Piston position (m) of the last test and of the forecast, at least ``n`` samples.

    Returns
    -------
    numpy.ndarray
        ``n`` indices in ``[0, n − 1]``; the identity where no remapping applies.
    """
    if mode not in ERROR_INDEXES:
        raise ValueError(f"error index must be one of {ERROR_INDEXES}, got {mode!r}")
    index = np.arange(n, dtype=np.float64)
    if mode == "time" or last_span is None or new_span is None:
        return index
    i_k, b_k = last_span
    i_n, b_n = new_span
    i_n, b_n = min(i_n, n - 1), min(b_n, n - 1)
    if mode == "impact":
        index[i_n:] = float(i_k)
        return np.clip(index, 0.0, n - 1.0)
    # A piston that stalls under load repeats positions: make them increasing for the
    # inverse (the first sample reaching a position is the one that elongated it).
    y_k = np.maximum.accumulate(np.asarray(last_position_m[i_k : b_k + 1], dtype=np.float64))
    keep = np.concatenate(([True], np.diff(y_k) > 0.0))
    inside = np.asarray(new_position_m[i_n : b_n + 1], dtype=np.float64)
    index[i_n : b_n + 1] = np.interp(inside, y_k[keep], np.arange(i_k, b_k + 1)[keep])
    index[b_n + 1 :] = b_k + (np.arange(b_n + 1, n) - b_n)
    return np.clip(index, 0.0, n - 1.0)


def reindexed(error: FloatArray, source: FloatArray) -> FloatArray:
    """``error`` read at the fractional samples ``source`` (linear interpolation)."""
    error = np.asarray(error, dtype=np.float64)
    return np.interp(source, np.arange(error.size), error)
