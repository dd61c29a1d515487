"""Result objects of the identification fitters and the fit figures they report.

Every fitter of :mod:`hrt_gui.identification` returns a :class:`FitResult` (or a
subclass with step-specific extras). A result carries

* ``parameters`` and their one-sigma ``uncertainties`` (SI units, by model-file key),
* ``fit_percent``: the normalised RMS fit of MATLAB's ``compare``,
  ``100 · (1 − ‖y − ŷ‖ / ‖y − mean(y)‖)`` (:func:`~hrt_gui.signals.fit.nrmse_fit`),
* ``time_s``, ``measured``, ``model_response`` and ``residual`` for overlays,
* ``segments``: the same per record (:class:`RecordFit`), for fits over several records.

For a fit over several records the top-level arrays are the records' fit windows placed
end to end on one time axis (each window starts one sample after the previous one
ends), so a single overlay plot shows them all; ``segments`` keeps each record's own
time axis. The combined ``fit_percent`` removes each record's own mean
(:func:`combined_fit`): otherwise the differences *between* records (say, square waves
around 2 and 8 m/s) would count as explained variance and flatter the figure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrt_gui.record import FloatArray
from hrt_gui.signals.fit import fit_from_sums, nrmse_fit

__all__ = ["FitResult", "RecordFit", "combined_fit", "nrmse_fit"]


def combined_fit(measured: Sequence[FloatArray], model: Sequence[FloatArray]) -> float:
    """NRMSE fit over several records, each relative to its own mean (see module notes)."""
    error = sum(
        float(np.sum((np.asarray(y) - np.asarray(m)) ** 2))
        for y, m in zip(measured, model, strict=True)
    )
    spread = sum(float(np.sum((np.asarray(y) - np.mean(y)) ** 2)) for y in measured)
    return fit_from_sums(spread, error, sum(np.size(y) for y in measured))


@dataclass(frozen=True)
class RecordFit:
    """Measured and modelled signal of one record over its fit window."""

    source: str
    time_s: FloatArray
    measured: FloatArray
    model_response: FloatArray

    @property
    def residual(self) -> FloatArray:
        """``measured − model_response``."""
        return self.measured - self.model_response

    @property
    def fit_percent(self) -> float:
        """NRMSE fit of this record (:func:`nrmse_fit`)."""
        return nrmse_fit(self.measured, self.model_response)


@dataclass(frozen=True)
class FitResult:
    """What every identification fitter returns.

    Attributes
    ----------
    step
        Short name of the identification step ("calibration", "shut_valve", ...).
    parameters, uncertainties
        Fitted values and their one-sigma uncertainties, by key (SI units); an
        uncertainty is ``inf`` where the data do not determine the parameter.
    fit_percent
        NRMSE fit in percent (:func:`nrmse_fit`, :func:`combined_fit` over records).
    segments
        Per-record measured / modelled signals over the fit windows.
    source
        The records' sources, comma separated.
    details
        Step-specific figures for reports (iterations, cost, windows, ...), JSON-ready.
    """

    step: str
    parameters: dict[str, float]
    uncertainties: dict[str, float]
    fit_percent: float
    segments: tuple[RecordFit, ...]
    source: str = ""
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def time_s(self) -> FloatArray:
        """Time axis of the concatenated fit windows (see module notes), s."""
        pieces = []
        offset = None
        for seg in self.segments:
            if seg.time_s.size == 0:
                continue
            dt = float(seg.time_s[1] - seg.time_s[0]) if seg.time_s.size > 1 else 0.0
            start = seg.time_s[0] if offset is None else offset
            pieces.append(seg.time_s - seg.time_s[0] + start)
            offset = pieces[-1][-1] + dt
        return np.concatenate(pieces) if pieces else np.zeros(0)

    @property
    def measured(self) -> FloatArray:
        """Measured signal over the concatenated fit windows."""
        return _concat([s.measured for s in self.segments])

    @property
    def model_response(self) -> FloatArray:
        """Model response over the concatenated fit windows."""
        return _concat([s.model_response for s in self.segments])

    @property
    def residual(self) -> FloatArray:
        """``measured − model_response`` over the concatenated fit windows."""
        return self.measured - self.model_response

    def summary(self) -> dict[str, Any]:
        """JSON-ready quality summary, as stored under ``fits`` in the model file."""
        return {
            "parameters": {k: _json_float(v) for k, v in self.parameters.items()},
            "uncertainties": {k: _json_float(v) for k, v in self.uncertainties.items()},
            "fit_percent": _json_float(self.fit_percent),
            "records": [
                {"source": s.source, "fit_percent": _json_float(s.fit_percent)}
                for s in self.segments
            ],
            **({"details": self.details} if self.details else {}),
        }


def _concat(arrays: list[FloatArray]) -> FloatArray:
    return np.concatenate(arrays) if arrays else np.zeros(0)


def _json_float(value: float) -> float | None:
    # JSON has no inf/NaN; an undetermined uncertainty is stored as null.
    value = float(value)
    return value if np.isfinite(value) else None


def jacobian_uncertainties(
    jacobian: FloatArray, residual: FloatArray, correlation_length: float = 1.0
) -> FloatArray:
    """One-sigma parameter uncertainties from a least-squares Jacobian.

    ``cov = s² (JᵀJ)⁻¹`` with ``s² = ‖r‖² / (n − p)``, multiplied by
    ``correlation_length`` (the number of samples over which residuals are correlated,
    see :func:`residual_correlation_length`): velocity from a low-passed LVDT signal
    has far fewer independent samples than samples, and ignoring that would make the
    uncertainties too small by the square root of that factor.

    Returns ``inf`` for parameters the Jacobian does not determine.
    """
    jac = np.asarray(jacobian, dtype=np.float64)
    res = np.asarray(residual, dtype=np.float64)
    n, p = jac.shape
    dof = max(n - p, 1)
    s2 = float(res @ res) / dof * max(1.0, correlation_length)
    # SVD pseudo-inverse: a rank-deficient Jacobian gives inf, not a spurious number.
    _, sing, vt = np.linalg.svd(jac, full_matrices=False)
    if sing.size == 0 or sing[0] == 0.0:
        return np.full(p, np.inf)
    tol = sing[0] * max(n, p) * np.finfo(float).eps
    keep = sing > tol
    inv = np.zeros_like(sing)
    inv[keep] = 1.0 / sing[keep] ** 2
    cov = (vt.T * inv) @ vt
    sigma = np.sqrt(np.clip(np.diag(cov) * s2, 0.0, None))
    # A direction of parameter space with no singular value is undetermined.
    undetermined = np.abs(vt[~keep]).max(axis=0) > 1e-6 if np.any(~keep) else np.zeros(p, bool)
    sigma[undetermined] = np.inf
    return sigma


def residual_correlation_length(residual: FloatArray, max_lag: int = 2000) -> float:
    """Effective number of samples per independent residual (≥ 1).

    ``1 + 2 Σ ρ_k`` summed over lags up to the first non-positive autocorrelation
    (the initial-positive-sequence estimate used for Markov-chain samples); 1 for
    white residuals.
    """
    r = np.asarray(residual, dtype=np.float64)
    r = r - r.mean()
    n = r.size
    if n < 4:
        return 1.0
    lags = min(max_lag, n // 2)
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    spectrum = np.fft.rfft(r, nfft)
    acf = np.fft.irfft(spectrum * np.conj(spectrum), nfft)[: lags + 1]
    if acf[0] <= 0:
        return 1.0
    rho = acf / acf[0]
    total = 1.0
    for k in range(1, lags + 1):
        if rho[k] <= 0:
            break
        total += 2.0 * rho[k]
    return float(total)
