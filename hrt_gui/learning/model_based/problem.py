"""Model-based iteration: a regularised Gauss–Newton (norm-optimal) update along the measured test.

The paper's linear method (Section 4.2) inverts a model linearised at the target velocity
and applies it to the velocity error; the load enters only as the factor ``1/r(c₁F)``
of the *measured* force. This method uses more of what the tool knows:

1. **Event alignment** (:mod:`hrt_gui.learning.alignment.events`): the record is read on
   the drive's clock shifted by the measured run-up delay, so the update is learnt for
   the instant the plant really responded.
2. **A forecast of the next test.** The identified model of Figure 3 (eq. 16, 18–25) is
   coupled to the specimen *as a function of position*
   (:class:`~hrt_gui.learning.alignment.events.SpecimenMap`, measured in the last test):
   a drive that changes the run-up moves the impact, changes how fast the force rises
   and when the specimen breaks — the forecast knows. The model is corrected by the
   measurement: ``v̂(w) = v_measured + V[Y(w) − Y(w_k)]`` where ``Y`` is the coupled
   model's position and ``V`` the same derivative + 500 Hz zero-phase Butterworth that
   turned the LVDT into the measured velocity (Section 2), so what the model gets wrong
   about the last test does not enter, only what it predicts about the change.
   That error, ``v_measured − V[Y(w_k)]``, is read inside the test at the same specimen
   elongation by default (``error_index = "elongation"``, :mod:`.error_index`): a drive
   that moves the fracture takes the last test's error along with it; ``"time"`` reads
   it at the same instant (measured in :class:`~.options.ModelBasedOptions`).
3. **A norm-optimal update** (Amann, Owens & Rogers 1996, "Iterative learning control
   for discrete-time systems with exponential rate of convergence") on the lifted
   system of the profiling window. With ``Δw = T p`` (``T`` the window's edge taper):

   ``min_p  Σ q_i (r_i − v̂_i(p))² / Σq + g²/n (λ_c‖Tp‖² + λ_Q‖(I − Q)Tp‖² + λ_e‖w_k + Tp − w_0‖²)``

   ``q_i`` is ``test_weight`` between the forecast impact and fracture (the samples of
   the headline e_max, hit → break; more for a short test at light load,
   ``short_test_s``), 1 on the run-up before the impact, ``post_break_weight``
   on the ringing after the fracture that eq. 35 as written also counts (the forecast's
   counted region, widened by a timing margin) and small elsewhere in the window;
   ``λ_c`` penalises the change from the last drive (noise robustness), ``λ_e`` the
   effort (drive away from the steady drive ``w_0``), and ``λ_Q`` the part of the change
   above the robustness filter ``Q``: a zero-phase Butterworth at ``κ·ω₁`` (the identified
   valve bandwidth, eq. 4), where the model cannot be trusted. ``g`` is the calibration
   slope, which makes the penalties dimensionless. The problem is solved by Gauss–Newton
   steps with the Jacobian of the coupled model recomputed along the forecast (dense:
   the window has a few hundred samples), each with a backtracking line search.
4. **Robustness to specimen scatter** (optional): the data term is averaged over
   specimens ``1 ± robust_strength`` as strong and grips ``± robust_grip_m`` off, an
   expected-cost (stochastic) ILC.

This module sets the problem up; :mod:`.solver` solves it, :mod:`.robust` chooses its
regularisation and :func:`hrt_gui.learning.model_based.iteration.model_based_iteration`
runs one iteration with the signature and result of
:func:`hrt_gui.learning.paper.linear.linear_iteration`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from hrt_gui.errors import RecordContentError
from hrt_gui.learning.alignment.events import SpecimenMap, detect_impact, specimen_map
from hrt_gui.learning.alignment.grid import AlignedRecord
from hrt_gui.learning.model_based.adaptation import adapt_to_trial, load_regularisation
from hrt_gui.learning.model_based.coupled_linear import CoupledModel
from hrt_gui.learning.model_based.coupled_nonlinear import CoupledNonlinear
from hrt_gui.learning.model_based.error_index import (
    error_source_index,
    force_span,
    reindexed,
)
from hrt_gui.learning.model_based.full_grid import FullInputs
from hrt_gui.learning.model_based.options import SHORT_TEST_BOOST_MAX, ModelBasedOptions
from hrt_gui.learning.model_based.plant import CoupledPlant
from hrt_gui.learning.settings import IterationSettings, edge_taper
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray
from hrt_gui.signals import iir as signal  # scipy.signal's calls here, without its ~1 s import
from hrt_gui.signals.filters import odd_padlen, velocity_filter_sos
from hrt_gui.signals.metrics import specimen_peak_force

#: Samples simulated beyond the window so the velocity filter has no edge there.
TAIL_SAMPLES_S = 0.005
#: Drive perturbation for the finite-difference Jacobian, V.
JACOBIAN_STEP_V = 1e-3
#: The model reproduces the last test when its forecast of the last drive reads e_max over
#: the test within this share of the measured one. Measured on the family bench's cases
#: (the eight machines, 3 iterations, nominal, seed 0): within −20 … +16 % in 93 of 96
#: updates; beyond a third only figure2 "90%-long" (+141 %, +318 %: the near-stall
#: elongation index) and table1 "45%-long" iteration 3 (−47 %: the forecast promised 7 %,
#: the shot read 17 %). The check before the shot warns beyond it
#: (:func:`~hrt_gui.learning.model_based.forecast.check_before_shot`) and the solver's
#: emphasised re-solve is not tried (:func:`~hrt_gui.learning.model_based.solver.solve_update`).
REPLAY_MISMATCH = 1.0 / 3.0


def velocity_of_position(position_m: FloatArray, fs: float, cutoff_Hz: float) -> FloatArray:
    """``V``: derivative + zero-phase filter of a position, as the measured velocity (Section 2).

    Works on the last axis (rows of a matrix are separate signals).
    """
    derivative = np.gradient(position_m, 1.0 / fs, axis=-1)
    sos = velocity_filter_sos(cutoff_Hz, fs)
    padlen = odd_padlen(sos, derivative.shape[-1])
    return signal.sosfiltfilt(sos, derivative, padlen=padlen, padtype="odd", axis=-1)


@dataclass
class Forecast:
    """The coupled model's forecast of a test under a drive (on the drive's grid)."""

    velocity_m_s: FloatArray
    position_m: FloatArray
    force_N: FloatArray
    weights: FloatArray
    impact_time_s: float | None
    break_time_s: float | None
    #: Boolean mask of the samples eq. 35 as written counts in the forecast (force above
    #: the threshold, the ringing after the fracture and a timing margin included).
    counted: np.ndarray
    #: Samples of the forecast impact and fracture (the test, hit → break); None without.
    test_span: tuple[int, int] | None = None


@dataclass
class ForecastProblem:
    """Everything the update needs about the last test, on the drive's grid.

    Build with :func:`build_problem`; :meth:`forecast` gives the model-corrected forecast
    of the next test for any drive (the drive's grid, changed only in the window).
    """

    inputs: FullInputs
    options: ModelBasedOptions
    coupled: list[CoupledPlant]
    scenario_weights: list[float]
    specimen: SpecimenMap
    drive_V: FloatArray
    y_base: FloatArray
    reference_position_m: FloatArray
    segment: slice
    rows: FloatArray
    taper: FloatArray
    sample_rate_Hz: float
    velocity_cutoff_Hz: float
    threshold_N: float
    calibration_slope: float
    details: dict[str, Any] = field(default_factory=dict)
    #: Extra weight per window row on the full-weight samples (the minimax emphasis of
    #: :func:`solve_update`); ``None`` for none.
    emphasis: FloatArray | None = None
    #: Projection of a whole drive onto the safe set of the drive limits
    #: (:func:`~hrt_gui.learning.safety.projection.project_drive`); ``None`` for none. With it
    #: the limits are constraints of the update: every drive the solver judges is safe.
    project: Callable[[FloatArray], FloatArray] | None = None
    #: Model error of the last test on the segment, ``v_measured − V[Y(w_k)]``, and its
    #: ``(impact, fracture)`` samples, for an ``error_index`` other than ``"time"``
    #: (:mod:`.error_index`); ``None`` keeps the error at the same instant.
    model_error_m_s: FloatArray | None = None
    last_span: tuple[int, int] | None = None

    def drive_for(self, p: FloatArray) -> FloatArray:
        """The drive of window parameters ``p`` (``Δw = T p``), projected if set."""
        drive = self.drive_V.copy()
        drive[self.rows] += self.taper[self.rows] * p
        return drive if self.project is None else self.project(drive)

    def velocity_change(self, delta_position_m: FloatArray) -> FloatArray:
        """Measured-velocity change of a position change: derivative + zero-phase filter.

        Works on the last axis (rows of a matrix are separate signals).
        """
        return velocity_of_position(delta_position_m, self.sample_rate_Hz, self.velocity_cutoff_Hz)

    def forecast(self, drive_V: FloatArray, scenario: int = 0) -> Forecast:
        """Forecast of the next test under ``drive_V`` for one specimen scenario."""
        seg = self.segment
        position, force, _ = self.coupled[scenario].run(drive_V, self.y_base, stop=seg.stop)
        delta = position[seg] - self.reference_position_m[seg]
        velocity = np.asarray(self.inputs.aligned.velocity_m_s, dtype=np.float64).copy()
        velocity[seg] += self.velocity_change(delta)
        if self.model_error_m_s is not None:
            velocity[seg] += self._error_shift(position[seg], force[seg])
        return self.forecast_from(velocity, self.y_base + position, force)

    def forecast_from(
        self, velocity_m_s: FloatArray, position_m: FloatArray, force_N: FloatArray
    ) -> Forecast:
        """The forecast of a test with this velocity, position and specimen force on the
        drive's grid: its weights, impact and fracture read from the force."""
        t = self.inputs.aligned.time_s
        weights, impact, fracture, counted = self._weights(force_N)
        return Forecast(
            velocity_m_s=velocity_m_s,
            position_m=position_m,
            force_N=force_N,
            weights=weights,
            impact_time_s=None if impact is None else float(t[impact]),
            break_time_s=None if fracture is None else float(t[fracture]),
            test_span=None if impact is None or fracture is None else (impact, fracture),
            counted=counted,
        )

    def _error_shift(self, position_m: FloatArray, force_N: FloatArray) -> FloatArray:
        """The model error read where it belongs minus the error at the same instant."""
        assert self.model_error_m_s is not None
        error = self.model_error_m_s
        shift = reindexed(error, self._error_source(position_m, force_N)) - error
        scale = self.options.error_test_scale
        span = force_span(force_N, self.threshold_N)
        if scale != 1.0 and span is not None:
            inside = slice(span[0], span[1] + 1)
            shift[inside] -= (1.0 - scale) * (error[inside] + shift[inside])
        return shift

    def _error_source(self, position_m: FloatArray, force_N: FloatArray) -> FloatArray:
        """The last test's sample whose model error applies at each forecast sample."""
        assert self.model_error_m_s is not None
        return error_source_index(
            self.options.error_index,
            self.model_error_m_s.size,
            self.last_span,
            np.asarray(self.inputs.aligned.position_m, dtype=np.float64),
            force_span(force_N, self.threshold_N),
            self.y_base[: self.model_error_m_s.size] + position_m,
        )

    def _weights(self, force: FloatArray) -> tuple[FloatArray, int | None, int | None, np.ndarray]:
        """Weights per sample, the forecast impact and fracture, and the counted samples.

        ``test_weight`` from the impact to the fracture, 1 on the rest of the counted
        region before the impact (with ``before_weight`` on the run-up in the window),
        ``post_break_weight`` on the counted region after the fracture and
        ``outside_weight`` elsewhere in the window. The counted region (what eq. 35 as
        written counts) is returned as a boolean mask. For a short test at light load the
        test's and the post-break samples' weights are raised together
        (:meth:`_short_test_boost`).
        """
        n = force.size
        weights = np.zeros(n)
        weights[self.rows] = self.options.outside_weight
        counted = np.zeros(n, dtype=bool)
        above = np.flatnonzero(force > self.threshold_N)
        if above.size == 0:
            return weights, None, None, counted
        fs = self.sample_rate_Hz
        first, fracture = int(above[0]), int(above[-1])
        post = max(self.specimen.post_break_s, self.options.post_break_min_s)
        last = fracture + round(post * fs)
        margin = round(self.options.timing_margin_s * fs)
        lo, hi = max(0, first - margin), min(n, last + margin + 1)
        before = self.rows[self.rows < lo]
        weights[before] = self.options.before_weight
        counted[lo:hi] = True
        # Only the window's samples count; not "weights > 0", which would empty the test
        # when the rest of the window weighs nothing (outside_weight = 0).
        in_window = np.zeros(n, dtype=bool)
        in_window[self.rows] = True
        counted &= in_window
        weights[counted] = 1.0
        # A short test's samples weigh more against the run-up, and so does what follows
        # its break: the balance of the two stays that of test_weight : post_break_weight.
        boost = self._short_test_boost(fracture - first + 1)
        weights[first : fracture + 1] *= self.options.test_weight * boost
        after = counted.copy()
        after[: fracture + 1] = False
        weights[after] = self.options.post_break_weight * boost
        return weights, first, fracture, counted

    def _short_test_boost(self, n_test: int) -> float:
        """Factor on the weights of a forecast test of ``n_test`` samples (``short_test_s``)."""
        o = self.options
        if o.short_test_s <= 0 or self.details.get("load_ratio", np.inf) > o.short_test_load_ratio:
            return 1.0
        ratio = o.short_test_s * self.sample_rate_Hz / max(n_test, 1)
        return min(SHORT_TEST_BOOST_MAX, max(1.0, ratio))

    def cost(
        self, p: FloatArray, row_weights: list[FloatArray] | None = None
    ) -> tuple[float, list[Forecast]]:
        """Objective of the update at window parameters ``p`` and the forecasts.

        ``row_weights`` (one array per scenario, as :meth:`row_weights` returns) holds the
        data weights fixed instead of taking them from the forecasts at ``p`` (the
        fallback of :func:`~hrt_gui.learning.model_based.solver.solve_update`).
        """
        drive = self.drive_for(p)
        target = self.inputs.target_m_s
        forecasts = [self.forecast(drive, s) for s in range(len(self.coupled))]
        data = 0.0
        for s, (weight, fc) in enumerate(zip(self.scenario_weights, forecasts, strict=True)):
            q = self.row_weights(fc) if row_weights is None else row_weights[s]
            e = target[self.rows] - fc.velocity_m_s[self.rows]
            data += weight * float(np.dot(q, e * e)) / max(float(q.sum()), 1e-12)
        return data + self._penalty(p), forecasts

    def row_weights(self, forecast: Forecast) -> FloatArray:
        """Data weights on the window rows: the forecast's, with the minimax emphasis."""
        q = forecast.weights[self.rows].copy()
        if self.emphasis is not None:
            full = q >= 1.0
            q[full] *= self.emphasis[full]
        return q

    def _penalty_matrix(self) -> tuple[FloatArray, FloatArray]:
        """``(R, r)``: penalty ``pᵀRp + 2rᵀp + const`` (see the module docstring)."""
        cached = self.details.get("_penalty")
        if cached is not None:
            return cached
        o = self.options
        n = self.rows.size
        taper = self.taper[self.rows]
        scale = self.calibration_slope**2 / n
        cutoff = o.q_cutoff_factor * self.details["omega1_rad_s"] / (2.0 * math.pi)
        nyquist = 0.5 * self.sample_rate_Hz
        identity = np.eye(n)
        if cutoff < 0.95 * nyquist and n > 15:
            sos = signal.butter(2, cutoff / nyquist, output="sos")
            low = signal.sosfiltfilt(sos, identity, axis=0, padlen=0)
            high = (identity - low) * taper[None, :]
        else:
            high = np.zeros((n, n))
        # The change penalty acts on p itself (not on T p) so that p stays bounded where
        # the taper is small: the change then fades in and out without a step.
        tt = np.diag(taper * taper)
        load = float(self.details.get("load_regularisation", 1.0))
        matrix = scale * (
            load * o.change_penalty * identity
            + o.effort_penalty * tt
            + load * o.q_penalty * high.T @ high
        )
        offset = self.drive_V[self.rows] - self.details["steady_drive_V"]
        vector = scale * o.effort_penalty * taper * offset
        self.details["_penalty"] = (matrix, vector)
        return matrix, vector

    def _penalty(self, p: FloatArray) -> float:
        matrix, vector = self._penalty_matrix()
        return float(p @ matrix @ p + 2.0 * vector @ p)

    def jacobian(self, p: FloatArray, scenario: int) -> FloatArray:
        """∂v̂/∂p on the window rows (finite differences of the coupled model)."""
        drive = self.drive_V.copy()
        drive[self.rows] += self.taper[self.rows] * p
        cm = self.coupled[scenario]
        seg = self.segment
        base_y, _, states = cm.run(drive, self.y_base, stop=seg.stop, keep_states=True)
        n_seg = seg.stop - seg.start
        columns = np.zeros((self.rows.size, n_seg))
        for k, j in enumerate(self.rows):
            step = JACOBIAN_STEP_V * self.taper[j]
            first = j + cm.td
            if step == 0.0 or first >= seg.stop:
                continue
            bumped = drive.copy()
            bumped[j] += step
            y, _, _ = cm.run(
                bumped, self.y_base, start=first, stop=seg.stop, state0=states[first].copy()
            )
            columns[k, first - seg.start :] = (y[first : seg.stop] - base_y[first : seg.stop]) / (
                JACOBIAN_STEP_V
            )
        dv = self.velocity_change(columns)
        return dv[:, self.rows - seg.start].T


def measured_test_span(
    aligned: AlignedRecord, force_N: FloatArray, segment: slice, threshold_N: float
) -> tuple[int, int] | None:
    """Impact and fracture samples of the last test on the segment, or ``None``.

    The first sample above the threshold and the last loaded sample before the break
    (:func:`~hrt_gui.learning.alignment.events.detect_impact`, the specimen map's break).
    Not the last sample above the threshold: the load cell rings above it for 2–3 ms
    after the break, and the model error after the forecast fracture is read at the same
    time since the last test's *fracture* (:mod:`.error_index`).
    """
    span = force_span(force_N[segment], threshold_N)
    if span is None:
        return None
    try:
        impact = detect_impact(
            aligned.time_s[segment], force_N[segment], aligned.position_m[segment], threshold_N
        )
    except RecordContentError:
        return span
    if not impact.broke:
        return span
    return span[0], max(span[0], int(impact.break_index))


def build_problem(
    model: PlantModel,
    drive: DriveSignal,
    inputs: FullInputs,
    settings: IterationSettings,
    options: ModelBasedOptions,
    *,
    specimen_scale: float = 1.0,
) -> ForecastProblem:
    """Set up the forecast of the next test from the last one (see the module docstring).

    ``specimen_scale`` forecasts a specimen that many times as strong as the measured
    one (the warm start, :mod:`hrt_gui.learning.model_based.warm_start`); the model-error correction
    is still taken from the measured test with its own specimen.
    """
    aligned = inputs.aligned
    dt = aligned.dt_s
    drive_V = np.asarray(drive.drive_V, dtype=np.float64)
    specimen = specimen_map(aligned, settings.force_threshold_N)
    op = inputs.operating_velocity_m_s
    rows = np.flatnonzero(inputs.mask)
    tail = round(TAIL_SAMPLES_S / dt)
    segment = slice(0, min(drive_V.size, int(rows[-1]) + tail + 1))
    measured_force = np.where(aligned.covered, aligned.force_N, 0.0)
    candidates: list[tuple[str, CoupledPlant]] = []
    plant = options.plant
    load_ratio = specimen_peak_force(measured_force, 1.0 / dt) / (
        model.machine.area * model.machine.pressure_drop
    )
    if plant == "auto" and load_ratio > options.nonlinear_load_ratio:
        plant = "nonlinear"
    if plant in ("auto", "linear"):
        candidates.append(("linear", CoupledModel.build(model, dt, op, specimen, options.c1)))
    if plant in ("auto", "nonlinear"):
        start_y = float(aligned.position_m[int(np.flatnonzero(aligned.covered)[0])])
        candidates.append(("nonlinear", CoupledNonlinear.build(model, dt, specimen, start_y)))
    adaptation: dict[str, Any] = {}
    best_misfit = np.inf
    nominal: CoupledPlant = candidates[0][1]
    for name, candidate in candidates:
        fitted, info = adapt_to_trial(
            candidate,
            drive_V,
            inputs,
            settings,
            model.machine.drive_full_scale,
            segment,
            fit_c1=name == "linear" and options.c1 is None,
            adapt=options.adapt,
            fit_rate=options.adapt_spool_rate,
            model_rate_per_s=model.spool_rate_per_s,
            fit_pressure=name == "nonlinear" and options.adapt_pressure,
            fit_mass=name == "nonlinear" and options.adapt_mass,
        )
        if info["adapt_misfit_used"] < best_misfit:
            best_misfit = info["adapt_misfit_used"]
            nominal = fitted
            adaptation = {**info, "plant": name, "load_ratio": float(load_ratio)}
    open_y, _, _ = nominal.run(drive_V, np.zeros(drive_V.size), prescribed_N=measured_force)
    y_base = np.asarray(aligned.position_m, dtype=np.float64) - open_y
    reference, _, _ = nominal.run(drive_V, y_base, stop=segment.stop)
    if specimen_scale != 1.0:
        specimen = specimen.scaled(specimen_scale)
        nominal = nominal.with_specimen(specimen)
    scenarios = [(1.0, 0.0, 1.0, 1.0)]
    spreads = (
        (options.robust_strength, 0.0, 0.0),
        (0.0, options.robust_grip_m, 0.0),
        (0.0, 0.0, options.robust_elongation),
    )
    for ds, dg, de in spreads:
        if ds or dg or de:
            scenarios += [(1.0 + a * ds, a * dg, 1.0 + a * de, 1.0) for a in (1.0, -1.0)]
    total = 1.0 + 0.5 * (len(scenarios) - 1)
    scenarios = [
        (f, g, e, (1.0 if i == 0 else 0.5) / total) for i, (f, g, e, _) in enumerate(scenarios)
    ]
    coupled = [nominal] + [
        nominal.with_specimen(specimen.scaled(f, g, e)) for f, g, e, _ in scenarios[1:]
    ]
    first_row = int(rows[0])
    last_span = measured_test_span(aligned, measured_force, segment, settings.force_threshold_N)
    error_m_s = None
    if options.error_index != "time" or options.error_test_scale != 1.0:
        measured_m_s = np.asarray(aligned.velocity_m_s, dtype=np.float64)[segment]
        error_m_s = measured_m_s - velocity_of_position(
            reference[segment], 1.0 / dt, settings.velocity_filter_Hz
        )
    problem = ForecastProblem(
        inputs=inputs,
        options=options,
        coupled=coupled,
        scenario_weights=[w for _, _, _, w in scenarios],
        specimen=specimen,
        drive_V=drive_V,
        y_base=y_base,
        reference_position_m=reference,
        segment=segment,
        rows=rows,
        taper=edge_taper(aligned.time_s, inputs.window, settings.taper_s),
        sample_rate_Hz=1.0 / dt,
        velocity_cutoff_Hz=settings.velocity_filter_Hz,
        threshold_N=settings.force_threshold_N,
        calibration_slope=float(model.calibration.slope(drive_V[first_row])),
        model_error_m_s=error_m_s,
        last_span=last_span,
        details={
            "load_regularisation": load_regularisation(model, measured_force, options),
            "omega1_rad_s": model.omega1,
            "steady_drive_V": float(drive_V[first_row]),
            **adaptation,
        },
    )
    if options.error_index != "time" and specimen_scale == 1.0:
        _read_error_by_time_unless_reproduced(problem)
    return problem


def replay_mismatch(problem: ForecastProblem, replay: Forecast) -> tuple[float, float, bool]:
    """Whether the forecast of the last drive (``replay``) misses the last test.

    Returns ``(forecast, measured, mismatch)``: e_max over the test (m/s) of the forecast
    and of the last test, and whether a finite forecast is off by more than
    ``REPLAY_MISMATCH`` of the measured figure.
    """
    replay_m_s = forecast_metrics(replay, problem.inputs.target_m_s)["forecast_e_max_test_m_s"]
    measured_m_s = float(problem.inputs.metrics["e_max_test_m_s"])
    mismatch = math.isfinite(replay_m_s) and abs(replay_m_s - measured_m_s) > (
        REPLAY_MISMATCH * measured_m_s
    )
    return replay_m_s, measured_m_s, mismatch


def _read_error_by_time_unless_reproduced(problem: ForecastProblem) -> None:
    """Read the model error at the same instant when the index chosen loses the last test.

    Read by time, the forecast of the last drive is the last test itself
    (``v̂(w_k) = v_measured``). Read by elongation, a model that does not reproduce the
    last test's positions moves its error elsewhere, and near stall (a piston that
    repeats positions) that forecast can miss the test by several times
    (``REPLAY_MISMATCH``). Then the update learns from a forecast that is not the test
    it learns from, so this update reads the error by time; ``details`` says so.
    """
    replay_m_s, measured_m_s, mismatch = replay_mismatch(problem, problem.forecast(problem.drive_V))
    if not mismatch:
        return
    problem.details["error_index_fallback"] = {
        "error_index": problem.options.error_index,
        "replay_forecast_e_max_test_m_s": replay_m_s,
        "last_e_max_test_m_s": measured_m_s,
    }
    problem.options = replace(problem.options, error_index="time")
    if problem.options.error_test_scale == 1.0:
        problem.model_error_m_s = None


def step_gain(problem: ForecastProblem, options: ModelBasedOptions) -> float:
    """The learning gain applied to the solver's change (``first_step_gain`` on a first step).

    A first step is one from a drive that is constant over the profiling window; it gets
    ``first_step_gain`` when the last test's peak force is at most ``nonlinear_load_ratio``
    of the stall force (see :class:`~.options.ModelBasedOptions`).
    """
    gain = options.learning_gain
    window_drive = problem.drive_V[problem.rows]
    first = window_drive.size > 0 and float(np.ptp(window_drive)) == 0.0
    if first and problem.details.get("load_ratio", np.inf) <= options.nonlinear_load_ratio:
        gain *= options.first_step_gain
    return gain


def forecast_metrics(forecast: Forecast, target: FloatArray) -> dict[str, float]:
    """Forecast e_max/e_mean over the samples the forecast counts as test (eq. 35), and
    e_max over the forecast test itself, hit → break (``forecast_e_max_test_m_s``: the
    headline metric of the next shot, as the forecast sees it)."""
    nan = float("nan")
    metrics = {
        "forecast_e_max_m_s": nan,
        "forecast_e_mean_m_s": nan,
        "forecast_e_max_test_m_s": nan,
    }
    mask = forecast.counted
    if np.any(mask):
        err = np.abs(forecast.velocity_m_s[mask] - target[mask])
        metrics["forecast_e_max_m_s"] = float(err.max())
        metrics["forecast_e_mean_m_s"] = float(err.mean())
    if forecast.test_span is not None:
        first, last = forecast.test_span
        test = slice(first, last + 1)
        metrics["forecast_e_max_test_m_s"] = float(
            np.max(np.abs(forecast.velocity_m_s[test] - target[test]))
        )
    return metrics
