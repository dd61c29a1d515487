"""Step 4 of Section 4.3: valve dynamics and ζ₂₁ from square-wave drive tests.

"Use square-wave drive signals around different mean velocities to adjust ζ₂₁ and the
valve model parameters. Valve dynamics dominate in these tests as the valve has lower
bandwidth than the actuator." The linear plant of Figure 3 (dead time, valve, the
calibration table, actuator at the test's mean velocity) is simulated with
:func:`~hrt_gui.model.linear_plant.simulate_linear` for every record and its velocity
compared with the measured one over the square-wave part; ω₁, ζ₁, the dead time δ and
ζ₂₁ minimise the sum of squares over all records at once.

The dead time is fitted as a continuous number of samples (the drive is shifted by
linear interpolation) so the cost is smooth in it, after a coarse search over whole
samples; it is then rounded to the sample grid as the discrete model uses it (eq. 25),
and the other three parameters are refitted with that delay.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from hrt_gui.errors import InputError, RecordContentError
from hrt_gui.identification._lsq import drive_edges, fractional_delay, monitored
from hrt_gui.identification._records import (
    filter_like_measurement,
    initial_drive,
    measured_velocity,
    record_name,
)
from hrt_gui.identification.results import (
    FitResult,
    RecordFit,
    combined_fit,
    jacobian_uncertainties,
    residual_correlation_length,
)
from hrt_gui.model.linear_plant import simulate_linear
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray, Record
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report

PARAMETERS = ("zeta21", "omega1", "zeta1", "delay")


@dataclass(frozen=True)
class SquareWaveFit(FitResult):
    """Result of :func:`fit_square_wave`.

    Attributes
    ----------
    zeta21, omega1, zeta1, delay
        Fitted values (s/m, rad/s, 1, s; the delay on the sample grid).
    operating_velocities_m_s
        Mean velocity of each record's square-wave part (ζ₂ is evaluated there).
    windows
        Fit window (t0, t1) of each record, s.
    """

    zeta21: float = math.nan
    omega1: float = math.nan
    zeta1: float = math.nan
    delay: float = math.nan
    operating_velocities_m_s: tuple[float, ...] = ()
    windows: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class _Prepared:
    name: str
    dt: float
    time: FloatArray
    drive: FloatArray
    zeros: FloatArray
    measured: FloatArray
    window: slice
    velocity: float
    initial_drive: float


@dataclass(frozen=True)
class SquareWaveSection:
    """The square-wave part of a drive: samples ``[start, stop)``, edges and levels (V)."""

    start: int
    stop: int
    n_edges: int
    low_V: float
    high_V: float


def square_wave_window(drive_V: FloatArray, source: str) -> SquareWaveSection:
    """The square-wave part of a drive (sample range, number of edges, the two levels).

    Square-wave edges are the drive's steps whose size is within ±50 % of the median
    step, with alternating signs; the longest such sequence is the square wave. The
    window runs from its first edge to one period after its last (cut at the record's
    end and at the next other step, e.g. the drive switched off).

    Raises
    ------
    RecordContentError
        If the drive has fewer than two alternating steps of similar size.
    """
    edges = drive_edges(drive_V)
    if len(edges) < 2:
        raise RecordContentError(
            f"the square wave never switches (drive has {len(edges)} step(s))", source
        )
    size = np.median([abs(e[2]) for e in edges])
    square = [abs(abs(e[2]) - size) <= 0.5 * size for e in edges]
    best: tuple[int, int] = (0, 0)
    k = 0
    while k < len(edges):
        if not square[k]:
            k += 1
            continue
        j = k
        while (
            j + 1 < len(edges)
            and square[j + 1]
            and np.sign(edges[j + 1][2]) != np.sign(edges[j][2])
        ):
            j += 1
        if j - k > best[1] - best[0]:
            best = (k, j)
        k = j + 1
    first, last = best
    if last - first < 1:
        raise RecordContentError(
            "the square wave never switches: no two alternating drive steps of similar size",
            source,
        )
    starts = [edges[i][0] for i in range(first, last + 1)]
    period = 2.0 * float(np.median(np.diff(starts)))
    n = len(drive_V)
    # The window starts at the first square edge: what precedes it is usually the
    # run-up from rest, where the valve is slew-limited and the actuator far from the
    # operating point that the linear model is evaluated at.
    start = int(starts[0])
    stop = min(n, int(edges[last][1] + period))
    if last + 1 < len(edges):
        stop = min(stop, edges[last + 1][0] + 1)
    drive = np.asarray(drive_V, dtype=np.float64)
    levels = [float(drive[min(edges[i][1], n - 1)]) for i in range(first, last + 1)]
    levels.append(float(drive[edges[first][0]]))  # the level before the first edge
    return SquareWaveSection(start, stop, last - first + 1, min(levels), max(levels))


def _prepare(records: Sequence[Record], model: PlantModel, cutoff_Hz: float) -> list[_Prepared]:
    prepared = []
    for index, record in enumerate(records):
        name = record_name(record, index, "square-wave")
        section = square_wave_window(record.drive_V, name)
        a, b = section.start, section.stop
        velocity = measured_velocity(record, cutoff_Hz)
        # Operating point of ζ₂ (eq. 15): the mean of the two levels' steady velocities
        # by the calibration table, i.e. the cycle average of the velocity.
        operating = 0.5 * float(
            model.calibration.velocity(section.low_V) + model.calibration.velocity(section.high_V)
        )
        prepared.append(
            _Prepared(
                name=name,
                dt=record.dt_s,
                time=record.time_s,
                drive=record.drive_V,
                zeros=np.zeros(record.n_samples),
                measured=velocity,
                window=slice(a, b),
                velocity=operating,
                initial_drive=initial_drive(record, model.calibration, velocity),
            )
        )
    return prepared


def _simulate(
    model: PlantModel, rec: _Prepared, delay_s: float, cutoff_Hz: float, *, integer: bool
) -> FloatArray:
    if integer:
        response = simulate_linear(
            model.with_updates(delay=delay_s),
            rec.drive,
            rec.zeros,
            rec.dt,
            rec.velocity,
            initial_drive_V=rec.initial_drive,
        )
    else:
        shifted = fractional_delay(rec.drive, delay_s / rec.dt, rec.initial_drive)
        response = simulate_linear(
            model.with_updates(delay=0.0),
            shifted,
            rec.zeros,
            rec.dt,
            rec.velocity,
            initial_drive_V=rec.initial_drive,
        )
    return filter_like_measurement(response, 1.0 / rec.dt, cutoff_Hz)


def fit_square_wave(
    records: Sequence[Record],
    model: PlantModel,
    *,
    velocity_cutoff_Hz: float = 500.0,
    max_delay_s: float | None = None,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> SquareWaveFit:
    """Fit ζ₂₁ and the valve (ω₁, ζ₁, δ) to square-wave tests without specimen.

    Parameters
    ----------
    records
        Square-wave drive tests around one or more mean velocities, no specimen.
    model
        Current model: its calibration table, ω₂ and ζ₂₀ are used as they are; its
        ζ₂₁, ω₁, ζ₁ and delay start the fit.
    velocity_cutoff_Hz
        Cut-off of the zero-phase filter for measured velocity (applied to the model
        response too).
    max_delay_s
        Largest dead time searched; default three times the model's (at least 20
        samples).
    progress, cancel
        Progress callback and cancel token.

    Raises
    ------
    RecordContentError
        A record whose drive never switches (message names the record).
    """
    records = list(records)
    if not records:
        raise InputError("no square-wave records given")
    prepared = _prepare(records, model, velocity_cutoff_Hz)
    dt = prepared[0].dt
    max_delay = max_delay_s if max_delay_s is not None else max(3.0 * model.delay, 20 * dt)

    def residuals(x: FloatArray, delay_s: float | None = None) -> FloatArray:
        zeta21, omega1, zeta1 = x[:3]
        delay = float(x[3]) if delay_s is None else delay_s
        trial = model.with_updates(zeta21=float(zeta21), omega1=float(omega1), zeta1=float(zeta1))
        pieces = [
            (
                _simulate(trial, rec, delay, velocity_cutoff_Hz, integer=delay_s is not None)
                - rec.measured
            )[rec.window]
            for rec in prepared
        ]
        return np.concatenate(pieces)

    # Coarse search of the dead time over whole samples with the starting valve model.
    x_start = np.array([model.zeta21, model.omega1, model.zeta1, model.delay])
    report(progress, 0.0, "square-wave fit: searching the dead time")
    # Coarse grid first, then every sample around its best point: the cost is smooth
    # over a few samples (the valve's rise time), so this finds the global minimum with
    # a third of the evaluations of a full search.
    n_max = round(max_delay / dt)
    stride = max(1, int(np.ceil(n_max / 12)))
    costs: dict[int, float] = {}

    def cost(n: int) -> float:
        if n not in costs:
            check(cancel)
            costs[n] = float(np.sum(residuals(x_start, delay_s=n * dt) ** 2))
        return costs[n]

    best = min(range(0, n_max + 1, stride), key=cost)
    best = min(range(max(0, best - stride + 1), min(n_max, best + stride - 1) + 1), key=cost)
    x_start[3] = best * dt

    lower = np.array([0.0, 0.1 * model.omega1, 0.05, 0.0])
    upper = np.array([max(20.0 * model.zeta21, 2.0), 10.0 * model.omega1, 3.0, max_delay])
    x_start = np.clip(x_start, lower, upper)
    scale = np.array([max(model.zeta21, 0.01), model.omega1, 0.1, dt])
    fit = optimize.least_squares(
        monitored(residuals, progress, cancel, 150, 0.1, 0.7, "square-wave fit: valve and ζ₂₁"),
        x_start,
        bounds=(lower, upper),
        x_scale=scale,
        diff_step=1e-4,
        ftol=1e-6,
        xtol=1e-6,
        method="trf",
    )
    delay_sigma = jacobian_uncertainties(fit.jac, fit.fun, residual_correlation_length(fit.fun))[3]
    # The discrete model uses a whole number of samples (eq. 25): round and refit.
    delay = round(float(fit.x[3]) / dt) * dt
    refit = optimize.least_squares(
        monitored(
            lambda x: residuals(np.append(x, 0.0), delay_s=delay),
            progress,
            cancel,
            60,
            0.7,
            0.95,
            "square-wave fit: refit on the sample grid",
        ),
        fit.x[:3],
        bounds=(lower[:3], upper[:3]),
        x_scale=scale[:3],
        diff_step=1e-4,
        ftol=1e-6,
        xtol=1e-6,
        method="trf",
    )
    sigma = jacobian_uncertainties(refit.jac, refit.fun, residual_correlation_length(refit.fun))
    zeta21, omega1, zeta1 = (float(v) for v in refit.x)
    final = model.with_updates(zeta21=zeta21, omega1=omega1, zeta1=zeta1, delay=delay)
    segments = []
    for rec in prepared:
        response = _simulate(final, rec, delay, velocity_cutoff_Hz, integer=True)
        t = rec.time[rec.window]
        segments.append(RecordFit(rec.name, t, rec.measured[rec.window], response[rec.window]))
    report(progress, 1.0, "square-wave fit done")
    values = {"zeta21": zeta21, "omega1": omega1, "zeta1": zeta1, "delay": delay}
    return SquareWaveFit(
        step="square_wave",
        parameters=values,
        uncertainties={
            "zeta21": float(sigma[0]),
            "omega1": float(sigma[1]),
            "zeta1": float(sigma[2]),
            "delay": float(delay_sigma),
        },
        fit_percent=combined_fit(
            [s.measured for s in segments], [s.model_response for s in segments]
        ),
        segments=tuple(segments),
        source=", ".join(rec.name for rec in prepared),
        details={
            "delay_continuous_s": float(fit.x[3]),
            "delay_samples": round(delay / dt),
            "operating_velocities_m_s": [rec.velocity for rec in prepared],
            "evaluations": int(fit.nfev + refit.nfev + len(costs)),
        },
        zeta21=zeta21,
        omega1=omega1,
        zeta1=zeta1,
        delay=delay,
        operating_velocities_m_s=tuple(rec.velocity for rec in prepared),
        windows=tuple((float(s.time_s[0]), float(s.time_s[-1])) for s in segments),
    )
