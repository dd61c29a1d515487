"""The valve's spool rate limit from the run-ups of the calibration runs (Section 4.3).

The valve model of eq. 4 is linear: a drive step of any size opens the spool in the same
time. A real servo valve's main stage is moved by its pilot stage, whose flow limits the
spool's speed; the paper's simulator has it ("limited valve slew rate", Section 6), the
paper's model does not. A large step then opens the spool along a ramp of that largest
rate, and the piston's run-up is slower than eq. 4 predicts. The square-wave tests of
step 4 move the spool by a fifth of their mean drive and rarely reach the limit; the
calibration runs of step 2 start from rest with drive steps up to the largest drive, and
their run-ups show it.

The fit: the first :data:`RUN_UP_S` of each calibration run's run-up (from 1 ms before
its drive leaves 0 V, so a pre-trigger is skipped) is simulated from rest (drive 0
before) with the linear plant of Figure 3
(:func:`~hrt_gui.model.linear_plant.simulate_linear`, ζ₂ at the run's steady velocity)
and the valve of step 4, the valve's output moving at most at a candidate rate; the
filtered velocity is compared with the measured one. Candidates are
:data:`RATE_CANDIDATES_PER_S` and, around the best, a bounded scalar search in the
logarithm of the rate. A limit is kept only where it explains the run-ups at least
:data:`MIN_GAIN` better than no limit: on a valve that is not rate-limited the best
candidate barely differs from none (the reference machine with its valve's limit raised to
10⁵ /s: cost ratio above 0.9, ``tests/identification/test_spool_rate.py``), and a limit
fitted to noise would slow every forecast.

Measured on the shipped development machines (identification set of seed 0; true limit
in the machine files, never read here): figure2 80 /s → 92 /s, heavy45 110 → 114,
longhose 60 → 63, table1 150 → 174, compact25 250 → 175; the run-ups' error without a
limit is 19, 2.7, 11.6, 1.35 and 2.2 times that with it (``cost_ratio`` 0.05 … 0.74).
The largest drives (±6 V) decide: their run-ups alone give about the same rates.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from hrt_gui.errors import InputError
from hrt_gui.identification._records import (
    filter_like_measurement,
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

#: Length of each run-up compared (s): drive onset to steady velocity on the shipped
#: machines takes 5–15 ms.
RUN_UP_S = 0.02
#: Candidate limits (1/s of the normalised spool position) of the coarse search.
RATE_CANDIDATES_PER_S = (
    20.0,
    30.0,
    40.0,
    50.0,
    60.0,
    70.0,
    80.0,
    100.0,
    120.0,
    150.0,
    200.0,
    250.0,
    300.0,
    400.0,
    600.0,
)
#: The run-up starts where the drive first exceeds this share of its largest magnitude
#: (less :data:`PRE_ONSET_S`), so a pre-trigger at 0 V before the step is skipped.
ONSET_FRACTION = 0.05
PRE_ONSET_S = 1e-3
#: Least relative drop of the run-ups' squared velocity error for a limit to be kept.
MIN_GAIN = 0.1
#: A record whose mean velocity over its first millisecond is above this (m/s) is not a
#: run-up from rest.
AT_REST_M_S = 0.05


@dataclass(frozen=True)
class SpoolRateFit(FitResult):
    """Result of :func:`fit_spool_rate`.

    Attributes
    ----------
    spool_rate_per_s
        The limit kept (1/s), ``inf`` when none explains the run-ups better.
    best_rate_per_s
        The best limit of the search, kept or not.
    cost_ratio
        Squared velocity error of the run-ups with the best limit over that with none.
    """

    spool_rate_per_s: float = math.inf
    best_rate_per_s: float = math.inf
    cost_ratio: float = 1.0


@dataclass(frozen=True)
class _RunUp:
    name: str
    time: FloatArray
    drive: FloatArray
    measured: FloatArray
    dt: float


def _onset(drive_V: FloatArray, dt_s: float) -> int:
    """First sample of the run-up: :data:`PRE_ONSET_S` before the drive first leaves zero.

    A controller's export often starts with a pre-trigger at 0 V; the run-up compared is
    the one after the step, wherever in the record it lies.
    """
    magnitude = np.abs(np.asarray(drive_V, dtype=np.float64))
    top = float(np.max(magnitude)) if magnitude.size else 0.0
    if top == 0.0:
        return 0
    first = int(np.argmax(magnitude > ONSET_FRACTION * top))
    return max(0, first - round(PRE_ONSET_S / dt_s))


def _run_ups(records: Sequence[Record], cutoff_Hz: float) -> list[_RunUp]:
    runs = []
    for index, record in enumerate(records):
        velocity = measured_velocity(record, cutoff_Hz)
        start = _onset(record.drive_V, record.dt_s)
        # The mean over the first millisecond: a single sample carries the LVDT's noise.
        first = velocity[start : start + max(3, round(1e-3 / record.dt_s))]
        if abs(float(np.mean(first))) > AT_REST_M_S:
            continue
        stop = min(record.n_samples, start + max(2, round(RUN_UP_S / record.dt_s)))
        runs.append(
            _RunUp(
                name=record_name(record, index, "calibration"),
                time=record.time_s[start:stop],
                drive=np.ascontiguousarray(record.drive_V[start:stop], dtype=np.float64),
                measured=velocity[start:stop],
                dt=record.dt_s,
            )
        )
    return runs


def _uncertainty(rate: float, residual: Callable[[float], FloatArray]) -> float:
    """One sigma of a kept limit from the residuals' derivative in it (``inf``: none kept)."""
    if not math.isfinite(rate):
        return math.inf
    up, down = rate * 1.01, rate / 1.01
    jacobian = ((residual(up) - residual(down)) / (up - down))[:, None]
    at = residual(rate)
    return float(jacobian_uncertainties(jacobian, at, residual_correlation_length(at))[0])


def fit_spool_rate(
    records: Sequence[Record],
    model: PlantModel,
    *,
    velocity_cutoff_Hz: float = 500.0,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> SpoolRateFit:
    """Fit the spool rate limit to the run-ups of calibration runs from rest.

    Parameters
    ----------
    records
        Calibration runs (constant drives from rest, no specimen); runs that do not
        start at rest are left out.
    model
        Model after step 4: its calibration table, actuator (ω₂, ζ₂₀, ζ₂₁) and valve
        (ω₁, ζ₁, δ) are used as they are.
    velocity_cutoff_Hz
        Cut-off of the zero-phase filter of measured velocity (applied to the model's too).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    SpoolRateFit
        With ``spool_rate_per_s = inf`` when no record starts at rest or no limit
        explains the run-ups :data:`MIN_GAIN` better than none.

    Raises
    ------
    InputError
        If ``records`` is empty.
    """
    records = list(records)
    if not records:
        raise InputError("no calibration records given")
    runs = _run_ups(records, velocity_cutoff_Hz)
    if not runs:
        # Nothing shows the limit: the model keeps eq. 4 as it is.
        return SpoolRateFit(
            step="spool_rate",
            parameters={"spool_rate_per_s": math.inf},
            uncertainties={"spool_rate_per_s": math.inf},
            fit_percent=math.nan,
            segments=(),
            details={"records_used": 0, "note": "no calibration run starts at rest"},
        )
    full_scale = model.machine.drive_full_scale
    steady = [float(model.calibration.velocity(r.drive[-1])) for r in runs]

    def responses(rate: float) -> list[FloatArray]:
        out = []
        for run, velocity in zip(runs, steady, strict=True):
            zero = np.zeros(run.drive.size)
            response = simulate_linear(
                model,
                run.drive,
                zero,
                run.dt,
                velocity,
                initial_drive_V=0.0,
                spool_rate_V_s=rate * full_scale,
            )
            out.append(filter_like_measurement(response, 1.0 / run.dt, velocity_cutoff_Hz))
        return out

    def residual(rate: float) -> FloatArray:
        pairs = zip(responses(rate), runs, strict=True)
        return np.concatenate([v - run.measured for v, run in pairs])

    def cost(rate: float) -> float:
        check(cancel)
        return float(np.sum(residual(rate) ** 2))

    report(progress, 0.0, "spool rate: run-ups without a limit")
    unlimited = cost(math.inf)
    coarse = []
    for k, rate in enumerate(RATE_CANDIDATES_PER_S):
        coarse.append(cost(rate))
        report(progress, 0.1 + 0.7 * (k + 1) / len(RATE_CANDIDATES_PER_S), "spool rate: search")
    k = int(np.argmin(coarse))
    lo = math.log(RATE_CANDIDATES_PER_S[max(0, k - 1)])
    hi = math.log(RATE_CANDIDATES_PER_S[min(len(coarse) - 1, k + 1)])
    refined = optimize.minimize_scalar(
        lambda log_rate: cost(math.exp(log_rate)),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 0.01},
    )
    best_rate, best_cost = RATE_CANDIDATES_PER_S[k], coarse[k]
    if refined.fun < best_cost:
        best_rate, best_cost = float(math.exp(refined.x)), float(refined.fun)
    ratio = best_cost / unlimited if unlimited > 0 else 1.0
    kept = best_rate if ratio <= 1.0 - MIN_GAIN else math.inf
    sigma = _uncertainty(kept, residual)
    segments = tuple(
        RecordFit(r.name, r.time, r.measured, v) for r, v in zip(runs, responses(kept), strict=True)
    )
    report(progress, 1.0, "spool rate done")
    return SpoolRateFit(
        step="spool_rate",
        parameters={"spool_rate_per_s": kept},
        uncertainties={"spool_rate_per_s": sigma},
        fit_percent=combined_fit(
            [s.measured for s in segments], [s.model_response for s in segments]
        ),
        segments=segments,
        source=", ".join(r.name for r in runs),
        details={
            "best_rate_per_s": best_rate,
            "cost_ratio": ratio,
            "run_up_s": RUN_UP_S,
            "records_used": len(runs),
        },
        spool_rate_per_s=kept,
        best_rate_per_s=best_rate,
        cost_ratio=ratio,
    )
