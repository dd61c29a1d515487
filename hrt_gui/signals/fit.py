"""The fit figure of a model against a measurement: one definition for every report.

The normalised RMS fit of MATLAB's ``compare`` (System Identification Toolbox),

    fit = 100 · (1 − ‖y − ŷ‖ / ‖y − mean(y)‖)  [%],

is 100 % for a perfect match, 0 % for a model no better than the measurement's mean and
negative for worse models. Identification results, the GUI's overlays (also their
compiled fast path, :mod:`hrt_gui.gui.overlay_kernels`) and reports all quote this figure.

Two cases have no ratio and are defined here once:

* **A constant measurement** (``‖y − mean(y)‖ = 0``): the figure is the limit of the
  formula, 100 % if the model equals the measurement exactly and ``-inf`` otherwise (any
  error is infinitely worse than a spread of zero). MATLAB's ``compare`` reports
  ``-Inf`` for a constant output that the model misses.
* **No samples**: NaN (there is nothing to compare).
"""

from __future__ import annotations

import math

import numpy as np

from hrt_gui.record import FloatArray


def fit_from_sums(spread_sq: float, error_sq: float, n_samples: int) -> float:
    """The fit figure (%) from ``‖y − mean(y)‖²`` and ``‖y − ŷ‖²`` over ``n_samples``.

    The constant-measurement and empty cases are those of the module docstring.
    """
    if n_samples == 0:
        return math.nan
    if spread_sq == 0.0:
        return 100.0 if error_sq == 0.0 else -math.inf
    return 100.0 * (1.0 - math.sqrt(error_sq) / math.sqrt(spread_sq))


def nrmse_fit(measured: FloatArray, model: FloatArray) -> float:
    """Normalised RMS fit in percent, as MATLAB's ``compare`` reports it (module docstring).

    Sums of squares instead of :func:`numpy.linalg.norm`: the latter goes through BLAS,
    whose threads cost milliseconds per call on a busy two-core machine.
    """
    y = np.asarray(measured, dtype=np.float64)
    if y.size == 0:
        return math.nan
    centred = y - y.mean()
    error = y - np.asarray(model, dtype=np.float64)
    return fit_from_sums(float(np.sum(centred * centred)), float(np.sum(error * error)), y.size)
