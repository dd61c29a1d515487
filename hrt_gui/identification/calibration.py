"""Step 2 of Section 4.3: the velocity calibration table from constant-drive runs.

"Perform velocity calibration, i.e. tests without specimen and constant valve drive
signals to determine nonlinear gain relating x_v to x at zero load." Each run gives one
point (drive, steady-state velocity); the points are made monotone (isotonic
regression), which keeps a measured deadband as a flat stretch and allows both
directions, and become the :class:`~hrt_gui.model.calibration.CalibrationTable` of
Figure 3, whose inverse gives the drive for a wanted velocity.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrt_gui.errors import InputError, RecordContentError
from hrt_gui.identification._records import measured_velocity, record_name
from hrt_gui.identification.results import (
    FitResult,
    RecordFit,
    nrmse_fit,
    residual_correlation_length,
)
from hrt_gui.identification.steady_state import SteadyStateSettings, steady_window
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.parameters import MachineParameters
from hrt_gui.record import FloatArray, Record
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report


@dataclass(frozen=True)
class CalibrationPoint:
    """One run's steady-state operating point."""

    drive_V: float
    velocity_m_s: float
    uncertainty_m_s: float
    window_s: tuple[float, float]
    source: str


@dataclass(frozen=True)
class CalibrationFit(FitResult):
    """Result of :func:`fit_calibration`.

    Attributes
    ----------
    table
        The monotone drive → velocity table (zero load).
    windows
        The steady-state window (t0, t1) in s used for each record, in input order.
    points
        The measured operating points, in input order.
    """

    table: CalibrationTable | None = None
    windows: tuple[tuple[float, float], ...] = ()
    points: tuple[CalibrationPoint, ...] = field(default=())

    def summary(self) -> dict[str, Any]:
        """As :meth:`FitResult.summary`, with the operating points instead of per-record fits.

        (A record's own NRMSE figure means nothing here: its model is a constant.)
        """
        out = super().summary()
        out["records"] = [
            {
                "source": p.source,
                "drive_V": p.drive_V,
                "velocity_m_s": p.velocity_m_s,
                "uncertainty_m_s": p.uncertainty_m_s,
                "window_s": list(p.window_s),
            }
            for p in self.points
        ]
        return out


def supply_correction(
    position_m: FloatArray, machine: MachineParameters, reference_position_m: float
) -> FloatArray:
    """Factor referring a zero-load velocity measured at ``Y`` to ``reference_position_m``.

    At zero load ``A U = Kv X sqrt((Ps − Pr)/2)`` (eq. 7) and the supply falls along the
    stroke, ``Ps = Ps0 − d_acc Y`` (eq. 31), so the same drive gives a velocity
    proportional to ``sqrt(Ps(Y) − Pr)``.
    """
    y = np.asarray(position_m, dtype=np.float64)
    drop_here = machine.Ps0 - machine.d_acc * y - machine.Pr
    drop_ref = machine.Ps0 - machine.d_acc * reference_position_m - machine.Pr
    return np.sqrt(drop_ref / np.clip(drop_here, 1e-3 * drop_ref, None))


def isotonic(values: FloatArray, weights: FloatArray) -> FloatArray:
    """Weighted least-squares non-decreasing fit (pool-adjacent-violators)."""
    blocks: list[list[float]] = []  # [weighted mean, weight, count]
    for value, weight in zip(np.asarray(values, float), np.asarray(weights, float), strict=True):
        blocks.append([value, weight, 1])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            v2, w2, n2 = blocks.pop()
            v1, w1, n1 = blocks.pop()
            w = w1 + w2
            blocks.append([(v1 * w1 + v2 * w2) / w, w, n1 + n2])
    return np.concatenate([np.full(int(n), v) for v, _, n in blocks])


def build_table(
    points: Sequence[CalibrationPoint], *, include_origin: bool = True
) -> CalibrationTable:
    """Monotone calibration table from operating points.

    Velocities indistinguishable from zero (within 3σ or 1 mm/s) are set to zero (the
    valve's deadband), points at equal drive are averaged (weighted by inverse
    variance), the velocities
    are made non-decreasing by isotonic regression, the origin (zero drive, zero
    velocity at zero load) is added unless a zero-drive run was measured, and flat end
    segments (a deadband reaching an end of the measured range) are cut back, since the
    table extrapolates with its end slopes.

    Raises
    ------
    RecordContentError
        If fewer than two distinct operating points move the piston.
    """
    drive = np.array([p.drive_V for p in points], dtype=np.float64)
    velocity = np.array([p.velocity_m_s for p in points], dtype=np.float64)
    sigma = np.array([max(p.uncertainty_m_s, 1e-9) for p in points], dtype=np.float64)
    weight = 1.0 / sigma**2
    # A run whose velocity cannot be told from zero is in the valve's deadband: make it
    # exactly zero so the deadband is a flat stretch and its inverse its midpoint.
    velocity = np.where(np.abs(velocity) <= np.maximum(3.0 * sigma, 1e-3), 0.0, velocity)
    if include_origin and not np.any(np.isclose(drive, 0.0, atol=1e-9)):
        drive = np.append(drive, 0.0)
        velocity = np.append(velocity, 0.0)
        # The origin is a physical fact (closed valve, no motion), held firmly.
        weight = np.append(weight, 1e6 * weight.max())
    order = np.argsort(drive, kind="stable")
    drive, velocity, weight = drive[order], velocity[order], weight[order]
    unique, inverse = np.unique(drive, return_inverse=True)
    w_sum = np.bincount(inverse, weights=weight)
    v_mean = np.bincount(inverse, weights=weight * velocity) / w_sum
    fitted = isotonic(v_mean, w_sum)
    # Cut flat ends: keep the innermost point of a flat run at each end.
    lo, hi = 0, fitted.size - 1
    while hi - lo >= 1 and fitted[lo + 1] == fitted[lo]:
        lo += 1
    while hi - lo >= 1 and fitted[hi - 1] == fitted[hi]:
        hi -= 1
    if hi - lo < 1:
        raise RecordContentError(
            "calibration runs give fewer than two distinct steady velocities;"
            " runs at several drive levels that move the piston are needed",
            ", ".join(p.source for p in points),
        )
    return CalibrationTable(unique[lo : hi + 1], fitted[lo : hi + 1])


def fit_calibration(
    records: Sequence[Record],
    windows: Sequence[tuple[float, float] | None] | None = None,
    *,
    machine: MachineParameters | None = None,
    reference_position_m: float | None = None,
    include_origin: bool = True,
    settings: SteadyStateSettings | None = None,
    velocity_cutoff_Hz: float = 500.0,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> CalibrationFit:
    """Fit the velocity calibration table from constant-drive runs without specimen.

    Parameters
    ----------
    records
        Constant-drive runs, one drive level each, no specimen.
    windows
        Optional steady-state window (t0, t1) in s per record; ``None`` (or a ``None``
        entry) finds it automatically (:func:`~.steady_state.steady_window`).
    machine, reference_position_m
        If both are given, each velocity sample is referred to the supply pressure at
        ``reference_position_m`` by :func:`supply_correction` (eq. 7, 31), so runs that
        reach steady state at different stroke positions give one consistent table.
    include_origin
        Add the point (0 V, 0 m/s) unless a zero-drive run is given.
    settings
        Tuning of the automatic window.
    velocity_cutoff_Hz
        Cut-off of the zero-phase filter deriving velocity from the LVDT.
    progress, cancel
        Progress callback and cancel token (:mod:`hrt_gui.tasks`).

    Raises
    ------
    RecordContentError
        A record without a steady state (message names the record), or too few
        distinct operating points.
    InputError
        A window outside its record or shorter than two samples.
    """
    records = list(records)
    if not records:
        raise InputError("no calibration records given")
    if windows is not None and len(windows) != len(records):
        raise InputError(f"{len(windows)} windows given for {len(records)} calibration records")
    points: list[CalibrationPoint] = []
    segments_raw: list[tuple[str, FloatArray, FloatArray, FloatArray]] = []
    used_windows: list[tuple[float, float]] = []
    for index, record in enumerate(records):
        check(cancel)
        report(progress, index / len(records), f"calibration run {index + 1} of {len(records)}")
        name = record_name(record, index, "calibration")
        velocity = measured_velocity(record, velocity_cutoff_Hz)
        if machine is not None and reference_position_m is not None:
            velocity = velocity * supply_correction(
                record.position_m, machine, reference_position_m
            )
        given = windows[index] if windows is not None else None
        if given is None:
            a, b = steady_window(record.drive_V, velocity, record.sample_rate_Hz, name, settings)
        else:
            a, b = _window_indices(record, given, name)
        drive_level = float(np.median(record.drive_V[a:b]))
        v = velocity[a:b]
        mean = float(v.mean())
        n_eff = v.size / residual_correlation_length(v - mean)
        sigma = float(v.std(ddof=1) / math.sqrt(max(n_eff, 1.0))) if v.size > 1 else math.inf
        window = (float(record.time_s[a]), float(record.time_s[b - 1]))
        used_windows.append(window)
        points.append(CalibrationPoint(drive_level, mean, sigma, window, name))
        segments_raw.append((name, record.time_s[a:b], v, record.drive_V[a:b]))
    table = build_table(points, include_origin=include_origin)
    segments = tuple(
        RecordFit(name, t, v, np.asarray(table.velocity(d), dtype=np.float64))
        for name, t, v, d in segments_raw
    )
    measured = np.concatenate([s.measured for s in segments])
    modelled = np.concatenate([s.model_response for s in segments])
    parameters, uncertainties = _point_parameters(points)
    report(progress, 1.0, "calibration table fitted")
    return CalibrationFit(
        step="calibration",
        parameters=parameters,
        uncertainties=uncertainties,
        # Between-run differences are what the table explains, so here the fit is
        # taken over all windows against their common mean (cf. results.combined_fit).
        fit_percent=nrmse_fit(measured, modelled),
        segments=segments,
        source=", ".join(p.source for p in points),
        details={
            "windows_s": [list(w) for w in used_windows],
            "table": table.to_dict(),
            "reference_position_m": reference_position_m,
        },
        table=table,
        windows=tuple(used_windows),
        points=tuple(points),
    )


def _window_indices(record: Record, window: tuple[float, float], name: str) -> tuple[int, int]:
    t0, t1 = float(window[0]), float(window[1])
    a = int(np.searchsorted(record.time_s, t0, side="left"))
    b = int(np.searchsorted(record.time_s, t1, side="right"))
    if not (t0 < t1) or b - a < 2:
        raise InputError(
            f"steady-state window {t0:g}–{t1:g} s holds fewer than two samples of the record"
            f" ({record.time_s[0]:g}–{record.time_s[-1]:g} s)",
            name,
        )
    return a, b


def _point_parameters(
    points: Sequence[CalibrationPoint],
) -> tuple[dict[str, float], dict[str, float]]:
    """Per-point velocities and the zero-load gain (least squares through the origin)."""
    parameters: dict[str, float] = {}
    uncertainties: dict[str, float] = {}
    drive = np.array([p.drive_V for p in points])
    velocity = np.array([p.velocity_m_s for p in points])
    sigma = np.array([max(p.uncertainty_m_s, 1e-12) for p in points])
    moving = np.abs(drive) > 0
    if np.any(moving):
        w = 1.0 / sigma[moving] ** 2
        sxx = float(np.sum(w * drive[moving] ** 2))
        gain = float(np.sum(w * drive[moving] * velocity[moving]) / sxx)
        # Scatter about the line (not just measurement noise) sets the gain's spread;
        # a curved table (valve nonlinearity) then shows as a larger uncertainty.
        dof = max(int(moving.sum()) - 1, 1)
        chi2 = float(np.sum(w * (velocity[moving] - gain * drive[moving]) ** 2)) / dof
        parameters["gain_m_s_per_V"] = gain
        uncertainties["gain_m_s_per_V"] = math.sqrt(max(chi2, 1.0) / sxx)
    for p in points:
        key = f"velocity_m_s@{p.drive_V:+.4g}V"
        if key in parameters:  # repeated runs at one level keep their own entries
            key = f"{key}#{sum(k.startswith(key) for k in parameters) + 1}"
        parameters[key] = p.velocity_m_s
        uncertainties[key] = p.uncertainty_m_s
    return parameters, uncertainties
