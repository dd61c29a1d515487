"""The check before the shot: will the next drive converge, and what will the test look like?

Before a specimen is spent on a new drive, the identified model answers two questions:

1. **Where does the update converge?** An iteration ``w_{k+1} = w_k + L e_k`` on a plant
   ``G`` leaves the error ``e_{k+1} = (1 − L·G) e_k`` (the standard ILC error recursion;
   Bristow, Tharayil & Alleyne 2006, "A survey of iterative learning control", eq. 7).
   Per frequency, ``|1 − L·G| < 1`` means the error shrinks there. ``G`` is the linear
   model of Figure 3 at the operating point: ``D(z)·V(z)`` (eq. 23–25), the calibration
   slope, ``r(c₁F)`` (eq. 18–19) and ``A(z)`` (eq. 22), the transfer function of
   :func:`hrt_gui.model.lti.drive_to_velocity_tf` evaluated on the unit circle with numpy
   (:func:`hrt_gui.model.frequency.drive_to_velocity_response_Hz`, equal to python-control's
   response; :func:`hrt_gui.model.lti.convergence_factor` is ``|1 − L·G|``). ``L`` is the
   update's own frequency response: for the paper's linear method (Figure 4) the inverse
   model ``z^{T_d}·V⁻¹·(1/(slope·r))·A⁻¹`` times the low-pass of eq. 28; for the
   model-based method the frequency-domain image of its norm-optimal update,
   ``conj(G)/(|G|² + λ_c + λ_Q|1 − Q|²)``, times the step's learning gain. Because the
   true plant is not the model, ``|1 − L·G_p|`` is also evaluated for plants ``G_p`` at
   the corners of the identified parameters' uncertainty (three standard deviations from
   the identification fits, at least :data:`UNCERTAINTY_FLOOR`); the update is *trusted*
   up to the first frequency where the worst of them reaches 1.
2. **What will the next test do?** The model-corrected forecast of the model-based method
   (:class:`hrt_gui.learning.model_based.problem.ForecastProblem`): the last record plus the
   coupled model's change under the new drive, with the specimen force following the
   forecast position.

:func:`check_before_shot` warns when the next drive's change relies on frequencies the
model cannot be trusted for (beyond the trusted frequency, or beyond the identified valve
bandwidth ω₁), when it saturates (drive near full scale, force near stall, spool rate
beyond the limit fitted to the last test), when the forecast is worse than the
last test or the drive is the last one, and when the forecast of the last drive does not
reproduce the last test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from itertools import product
from typing import Any

import numpy as np

from hrt_gui.learning.drive_record_check import ensure_drive_record
from hrt_gui.learning.model_based.full_grid import on_drive_clock, prepare_full
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.model_based.problem import (
    build_problem,
    forecast_metrics,
    replay_mismatch,
    step_gain,
)
from hrt_gui.learning.settings import METRIC_VELOCITY_CUTOFF_HZ, IterationSettings
from hrt_gui.learning.trial import Trial
from hrt_gui.model.frequency import drive_to_velocity_response_Hz
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record
from hrt_gui.signals.metrics import (
    POST_BREAK_WINDOW_S,
    metric_label,
    post_break_overshoot,
    specimen_peak_force,
)

#: Smallest relative uncertainty assumed per parameter (fits understate model-structure error).
UNCERTAINTY_FLOOR = {"omega1": 0.1, "zeta1": 0.2, "omega2": 0.1, "zeta20": 0.3, "zeta21": 0.3}
#: Smallest dead-time uncertainty, s (a fraction of a sample at 10 kHz).
DELAY_FLOOR_S = 1e-4
#: Warn when more than this share of the change's energy lies above the trusted frequency.
UNTRUSTED_ENERGY_WARNING = 0.05
#: Warn when more than this share lies beyond the valve bandwidth: above
#: :data:`VALVE_OCTAVE` × ω₁, where the identified valve (ζ₁ ≈ 0.7) passes less than a
#: quarter of the amplitude.
VALVE_ENERGY_WARNING = 0.25
VALVE_OCTAVE = 2.0
#: Warn when the drive comes this close to full scale.
FULL_SCALE_WARNING = 0.95
#: Warn when c₁F/(A(Ps − Pr)) exceeds this (r of eq. 18 near zero: the actuator stalls).
STALL_WARNING = 0.9
#: A next drive within this fraction of full scale of the last one (a third of a 16-bit DAC's
#: step) is the last drive again.
UNCHANGED_DRIVE_FRACTION = 1e-5
#: Warn when the forecast post-break overshoot exceeds the last run's by this much, m/s:
#: the released piston surges into the bump stops. On the development machines the
#: forecast overshoot follows the measured one (correlation 0.78 over the nominal
#: updates; docs/beyond-the-paper.md §3); with scatter this warning fired on 23 of 300
#: updates, about 15 of them followed by a rise of more than 2 m/s (compact25 "90%-long":
#: 0.9 m/s before, 8.8 forecast, 10.25 measured).
OVERSHOOT_WARNING_M_S = 2.0


def plant_response(
    model: PlantModel,
    frequencies_Hz: FloatArray,
    sample_time_s: float,
    operating_velocity_m_s: float,
    force_N: float = 0.0,
    c1: float | None = None,
    **overrides: float,
) -> FloatArray:
    """Frequency response drive → velocity, (m/s)/V, of the linear model (Figure 3).

    The model :func:`hrt_gui.model.lti.drive_to_velocity_tf` on the unit circle, evaluated
    with numpy (:func:`hrt_gui.model.frequency.drive_to_velocity_response_Hz`: python-control's
    import would double the start-up time of ``hrt iterate``). ``overrides`` replace model
    parameters (omega1, zeta1, delay, omega2, zeta20, zeta21) for the perturbed plants of
    the robustness check.
    """
    return drive_to_velocity_response_Hz(
        model, frequencies_Hz, sample_time_s, operating_velocity_m_s, force_N, c1, **overrides
    )


def linear_update_response(
    model: PlantModel,
    frequencies_Hz: FloatArray,
    sample_time_s: float,
    operating_velocity_m_s: float,
    force_N: float = 0.0,
    c1: float | None = None,
    p: float = 0.7,
) -> FloatArray:
    """Frequency response of the paper's linear update (Figure 4, eq. 26–28).

    The zero-phase ``L`` of eq. 28 run forward and backward has the real response
    ``|(1 − p)/(1 − p e^{−jωT})|²``.
    """
    z = np.exp(1j * 2.0 * np.pi * np.asarray(frequencies_Hz, float) * sample_time_s)
    g = plant_response(model, frequencies_Hz, sample_time_s, operating_velocity_m_s, force_N, c1)
    low = np.abs((1.0 - p) / (1.0 - p / z)) ** 2
    return low / g


def model_based_update_response(
    model: PlantModel,
    frequencies_Hz: FloatArray,
    sample_time_s: float,
    operating_velocity_m_s: float,
    options: ModelBasedOptions | None = None,
    force_N: float = 0.0,
) -> FloatArray:
    """Frequency-domain image of the norm-optimal update of the model-based method.

    ``L = conj(G)/(|G|² + g²(λ_c + λ_Q |1 − Q|²)/w)`` with the penalties of
    :class:`~hrt_gui.learning.model_based.options.ModelBasedOptions`, ``Q`` the robustness filter's
    zero-phase response (2nd-order Butterworth at κ·ω₁, run forward and backward),
    ``g`` the calibration slope and ``w`` the share of window samples with full weight
    (taken as 1/3: the test is about a third of the profiling window).
    """
    options = options or ModelBasedOptions()
    f = np.asarray(frequencies_Hz, float)
    g = plant_response(model, f, sample_time_s, operating_velocity_m_s, force_N, options.c1)
    slope = float(model.calibration.slope(model.calibration.drive(operating_velocity_m_s)))
    cutoff = options.q_cutoff_factor * model.omega1 / (2.0 * math.pi)
    q = 1.0 / (1.0 + (f / cutoff) ** 4)  # |Butterworth 2|² (forward-backward)
    share = 1.0 / 3.0
    penalty = slope**2 * (options.change_penalty + options.q_penalty * (1.0 - q) ** 2) / share
    return np.conj(g) / (np.abs(g) ** 2 + penalty)


def parameter_corners(model: PlantModel) -> list[dict[str, float]]:
    """Perturbed parameter sets at the corners of the identified uncertainty box."""
    sigma: dict[str, float] = {}
    for step in model.fits.values():
        if isinstance(step, dict):
            for key, value in (step.get("uncertainties") or {}).items():
                if value is not None and math.isfinite(value):
                    sigma[key] = max(sigma.get(key, 0.0), float(value))
    values = model.parameters()
    spread = {}
    for key, floor in UNCERTAINTY_FLOOR.items():
        spread[key] = max(3.0 * sigma.get(key, 0.0), floor * abs(values[key]))
    spread["delay"] = max(3.0 * sigma.get("delay", 0.0), DELAY_FLOOR_S)
    keys = ("omega1", "delay", "omega2", "zeta20")
    corners = []
    for signs in product((-1.0, 1.0), repeat=len(keys)):
        corner = {k: max(values[k] + s * spread[k], 1e-9) for k, s in zip(keys, signs, strict=True)}
        corner["zeta1"] = values["zeta1"]
        corner["zeta21"] = values["zeta21"]
        corners.append(corner)
    return corners


@dataclass
class ShotCheck:
    """Outcome of :func:`check_before_shot`.

    Attributes
    ----------
    frequencies_Hz
        Frequency grid of the convergence curves.
    convergence
        ``|1 − L·G|`` with the identified model.
    convergence_worst
        The largest ``|1 − L·G_p|`` over the perturbed plants.
    trusted_up_to_Hz
        First frequency where ``convergence_worst`` reaches 1 (Nyquist if never).
    valve_bandwidth_Hz
        ω₁/2π of the identified valve.
    energy_above_trust, energy_above_valve
        Share of the drive change's energy above the trusted frequency and above
        :data:`VALVE_OCTAVE` × the valve bandwidth.
    forecast_velocity_m_s
        Forecast velocity of the next test on the drive's grid.
    forecast_e_max_m_s, forecast_e_mean_m_s, last_e_max_m_s
        Forecast errors of the next test (eq. 35 on the forecast test samples) and the
        measured e_max of the last one: eq. 35 on the 500 Hz velocity, the figure
        ``hrt metrics`` and the iteration table report, whatever filter the update uses.
    forecast_e_max_test_m_s, last_e_max_test_m_s
        The same over the test itself, hit → break (the headline figure): the forecast's
        own test and the last record's (:func:`~hrt_gui.signals.metrics.trial_errors`).
        The warning about a worse forecast compares these.
    forecast_overshoot_m_s, last_overshoot_m_s
        Post-break overshoot (peak velocity within
        :data:`~hrt_gui.signals.metrics.POST_BREAK_WINDOW_S` after the break, minus the
        target there) of the forecast and of the last record on the drive's grid, m/s;
        NaN without a break. A forecast :data:`OVERSHOOT_WARNING_M_S` above the last run's
        is warned about.
    warnings
        One sentence per problem found; empty when the shot looks sound.
    """

    frequencies_Hz: FloatArray
    convergence: FloatArray
    convergence_worst: FloatArray
    trusted_up_to_Hz: float
    valve_bandwidth_Hz: float
    energy_above_trust: float
    energy_above_valve: float
    forecast_velocity_m_s: FloatArray
    forecast_e_max_m_s: float
    forecast_e_mean_m_s: float
    last_e_max_m_s: float
    forecast_e_max_test_m_s: float
    last_e_max_test_m_s: float
    warnings: list[str] = field(default_factory=list)
    details: dict[str, Any] = field(default_factory=dict)
    forecast_overshoot_m_s: float = math.nan
    last_overshoot_m_s: float = math.nan

    @property
    def ok(self) -> bool:
        """True when there is no warning."""
        return not self.warnings

    def summary_lines(self) -> list[str]:
        """What the CLI prints (one fact per line, warnings last)."""
        lines = [
            f"update converges (|1 - L G| < 1 for all model corners) up to"
            f" {self.trusted_up_to_Hz:.0f} Hz; valve bandwidth {self.valve_bandwidth_Hz:.0f} Hz",
            f"drive change energy above {self.trusted_up_to_Hz:.0f} Hz:"
            f" {100 * self.energy_above_trust:.1f} %, above {VALVE_OCTAVE:g} x the valve"
            " bandwidth:"
            f" {100 * self.energy_above_valve:.1f} %",
            f"forecast next run (model): e_max over the test (hit to break)"
            f" {self.forecast_e_max_test_m_s:.3f} m/s; e_max (eq. 35)"
            f" {self.forecast_e_max_m_s:.3f} m/s, e_mean {self.forecast_e_mean_m_s:.3f} m/s",
            f"last run: e_max over the test (hit to break) {self.last_e_max_test_m_s:.3f} m/s;"
            f" e_max {metric_label(METRIC_VELOCITY_CUTOFF_HZ)}"
            f" {self.last_e_max_m_s:.3f} m/s (the figures hrt metrics reports)",
        ]
        if math.isfinite(self.forecast_overshoot_m_s):
            last = (
                f"{self.last_overshoot_m_s:.2f} m/s"
                if math.isfinite(self.last_overshoot_m_s)
                else "no break"
            )
            lines.append(
                f"post-break overshoot (peak within {1e3 * POST_BREAK_WINDOW_S:.0f} ms after"
                f" the break, minus target): forecast {self.forecast_overshoot_m_s:.2f} m/s,"
                f" last run {last}"
            )
        lines += [f"WARNING: {w}" for w in self.warnings]
        return lines

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (curves as lists)."""
        return {
            "frequencies_Hz": self.frequencies_Hz.tolist(),
            "convergence": self.convergence.tolist(),
            "convergence_worst": self.convergence_worst.tolist(),
            "trusted_up_to_Hz": self.trusted_up_to_Hz,
            "valve_bandwidth_Hz": self.valve_bandwidth_Hz,
            "energy_above_trust": self.energy_above_trust,
            "energy_above_valve": self.energy_above_valve,
            "forecast_e_max_m_s": self.forecast_e_max_m_s,
            "forecast_e_mean_m_s": self.forecast_e_mean_m_s,
            "last_e_max_m_s": self.last_e_max_m_s,
            "last_e_max_metric": f"e_max {metric_label(METRIC_VELOCITY_CUTOFF_HZ)}",
            "forecast_e_max_test_m_s": self.forecast_e_max_test_m_s,
            "last_e_max_test_m_s": self.last_e_max_test_m_s,
            "forecast_overshoot_m_s": _json_number(self.forecast_overshoot_m_s),
            "last_overshoot_m_s": _json_number(self.last_overshoot_m_s),
            "warnings": list(self.warnings),
        }


def convergence_curves(
    model: PlantModel,
    sample_time_s: float,
    operating_velocity_m_s: float,
    *,
    method: str = "model-based",
    options: ModelBasedOptions | None = None,
    c1: float | None = None,
    p: float = 0.7,
    force_N: float = 0.0,
    n_frequencies: int = 400,
    gain: float = 1.0,
) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """``(f, |1 − L·G|, worst |1 − L·G_p|, trusted-up-to frequency)`` for an update.

    ``gain`` multiplies the model-based update's ``L`` (the learning gain of its step,
    :func:`~hrt_gui.learning.model_based.problem.step_gain`).
    """
    nyquist = 0.5 / sample_time_s
    f = np.linspace(nyquist / n_frequencies, nyquist * (1 - 1e-6), n_frequencies)
    if method == "linear":
        update = linear_update_response(
            model, f, sample_time_s, operating_velocity_m_s, force_N, c1, p
        )
    else:
        update = gain * model_based_update_response(
            model, f, sample_time_s, operating_velocity_m_s, options, force_N
        )
    c1_g = c1 if method == "linear" else (options or ModelBasedOptions()).c1
    plant = plant_response(model, f, sample_time_s, operating_velocity_m_s, force_N, c1_g)
    nominal = np.abs(1.0 - update * plant)  # convergence_factor of hrt_gui.model.lti
    worst = nominal.copy()
    for corner in parameter_corners(model):
        perturbed = plant_response(
            model, f, sample_time_s, operating_velocity_m_s, force_N, c1_g, **corner
        )
        worst = np.maximum(worst, np.abs(1.0 - update * perturbed))
    bad = np.flatnonzero(worst >= 1.0)
    trusted = float(f[bad[0]]) if bad.size else float(nyquist)
    return f, nominal, worst, trusted


def _energy_above(change: FloatArray, sample_rate_Hz: float, frequency_Hz: float) -> float:
    spectrum = np.abs(np.fft.rfft(change)) ** 2
    freqs = np.fft.rfftfreq(change.size, 1.0 / sample_rate_Hz)
    total = float(spectrum.sum())
    return float(spectrum[freqs > frequency_Hz].sum() / total) if total > 0 else 0.0


def check_before_shot(
    model: PlantModel,
    previous_drive: DriveSignal,
    record: Record,
    next_drive: DriveSignal,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings | None = None,
    *,
    method: str = "model-based",
    options: ModelBasedOptions | None = None,
    target_time_s: FloatArray | None = None,
    specimen_scale: float = 1.0,
    trial: Trial | None = None,
    break_split: bool = False,
) -> ShotCheck:
    """Check the next drive against the model before it is played (module docstring).

    Parameters
    ----------
    previous_drive, record
        The last drive and the test measured with it.
    next_drive
        The drive about to be played (same grid as ``previous_drive``).
    method
        "model-based" or "linear": which update's ``L`` the convergence curves describe.
    specimen_scale
        Strength of the next specimen relative to the measured one (the warm start of
        :mod:`hrt_gui.learning.model_based.warm_start`): the forecast and the stall check are made
        for the measured specimen map scaled by this factor.
    trial
        The last test already prepared on the whole grid
        (:func:`~hrt_gui.learning.model_based.full_grid.prepare_full` with ``method``'s
        settings and the options' event alignment; the model-based iteration's
        ``result.trial``); prepared here if None or prepared around the test only
        (the paper's methods), since the forecast runs the model from rest.
    break_split
        Forecast with the specimen's break split between samples, as the update did for
        this drive (``result.details["break_split"]``: a stalled short test solved again,
        :func:`~hrt_gui.learning.model_based.solver.solve_update`).

    Raises
    ------
    DriveRecordMismatch
        The record was not made with ``previous_drive``: a forecast from it would be
        confidently wrong (:mod:`hrt_gui.learning.drive_record_check`).
    """
    settings = (settings or IterationSettings()).for_method(method)
    ensure_drive_record(
        previous_drive, record, settings, full_scale_V=model.machine.drive_full_scale
    )
    options = options or ModelBasedOptions()
    if trial is not None and trial.extent == "full":
        inputs = trial
    else:
        inputs = prepare_full(
            model,
            previous_drive,
            record,
            target_velocity_m_s,
            settings,
            target_time_s,
            event_alignment=options.event_alignment,
        )
    problem = build_problem(
        model, previous_drive, inputs, settings, options, specimen_scale=specimen_scale
    )
    if break_split:
        split = replace(problem.specimen, break_split=1.0)
        problem.coupled = [plant.with_specimen(split) for plant in problem.coupled]
    new = np.asarray(next_drive.drive_V, dtype=np.float64)
    forecast = problem.forecast(new)
    metrics = forecast_metrics(forecast, inputs.target_m_s)
    dt = inputs.aligned.dt_s
    op = inputs.operating_velocity_m_s
    # The force the specimen carried, not the load cell's ringing at the impact (which
    # reads above the stall force on a test the piston ran through).
    force_level = specimen_scale * specimen_peak_force(
        np.where(inputs.aligned.covered, inputs.aligned.force_N, 0.0), 1.0 / inputs.aligned.dt_s
    )
    c1_value = problem.coupled[0].c1
    f, nominal, worst, trusted = convergence_curves(
        model,
        dt,
        op,
        method=method,
        options=options,
        c1=settings.c1 if method == "linear" else None,
        p=settings.p,
        gain=step_gain(problem, options) if method == "model-based" else 1.0,
    )
    change = new - problem.drive_V
    unchanged = float(np.max(np.abs(change))) <= UNCHANGED_DRIVE_FRACTION * float(
        model.machine.drive_full_scale
    )
    valve_hz = model.omega1 / (2.0 * math.pi)
    above_trust = _energy_above(change, 1.0 / dt, trusted)
    above_valve = _energy_above(change, 1.0 / dt, VALVE_OCTAVE * valve_hz)
    warnings = []
    if unchanged:
        # The model-based update returns the last drive when none of its steps lowers the
        # forecast objective (the solver's line search): a shot would only repeat the
        # last test, which the operator should decide knowingly.
        warnings.append(
            "the next drive equals the last one, so this shot repeats the last test (from"
            " an update: it found no change its forecast rates better; learn from another"
            " run or change the method's settings)"
        )
    if above_trust > UNTRUSTED_ENERGY_WARNING:
        warnings.append(
            f"{100 * above_trust:.0f} % of the drive change lies above {trusted:.0f} Hz, where"
            " the update may diverge (|1 - L G| >= 1 within the model's uncertainty)"
        )
    if above_valve > VALVE_ENERGY_WARNING:
        warnings.append(
            f"{100 * above_valve:.0f} % of the drive change lies beyond the identified valve"
            f" bandwidth (above {VALVE_OCTAVE * valve_hz:.0f} Hz = {VALVE_OCTAVE:g} x"
            f" {valve_hz:.0f} Hz): the valve will not follow it"
        )
    full_scale = float(model.machine.drive_full_scale)
    peak = float(np.max(np.abs(new)))
    if peak >= FULL_SCALE_WARNING * full_scale:
        warnings.append(
            f"drive reaches {peak:.2f} V, {100 * peak / full_scale:.0f} % of full scale:"
            " the valve saturates"
        )
    stall = c1_value * force_level / (model.machine.area * model.machine.pressure_drop)
    if stall > STALL_WARNING:
        warnings.append(
            f"the {'expected' if specimen_scale != 1.0 else 'measured'} force uses"
            f" {100 * stall:.0f} % of the actuator's stall force"
            " (c1 F / A (Ps - Pr)): the linear model is near the end of its validity"
        )
    rate = problem.details.get("adapted_spool_rate_per_s", math.inf)
    if math.isfinite(rate):
        spool_rate = float(np.max(np.abs(np.diff(new)))) / dt / full_scale
        if spool_rate > rate and rate == model.spool_rate_per_s:
            warnings.append(
                f"the drive asks for a spool rate of {spool_rate:.0f} /s; the identified"
                f" valve moves its spool at most {rate:.0f} /s (the forecast includes it)"
            )
        elif spool_rate > rate:
            warnings.append(
                f"the drive asks for a spool rate of {spool_rate:.0f} /s; fitted to the last"
                f" test, the model limits the spool to about {rate:.0f} /s (a slew limit, or"
                " another model error the limit stands for; the forecast includes it)"
            )
    last = float(inputs.metrics["e_max_m_s"])
    last_test = float(inputs.metrics["e_max_test_m_s"])
    forecast_test = metrics["forecast_e_max_test_m_s"]
    replay_test = math.nan
    if specimen_scale == 1.0:
        # The forecast of the last drive should be the last test: what it gets wrong
        # there, it gets wrong about the next drive too.
        replay = forecast if unchanged else problem.forecast(problem.drive_V)
        replay_test, _, mismatch = replay_mismatch(problem, replay)
        fallback = problem.details.get("error_index_fallback")
        if fallback is not None:
            warnings.append(
                f"the model does not reproduce the last test with its error read by"
                f" {fallback['error_index']}: for the last drive it forecasts e_max over the"
                f" test {fallback['replay_forecast_e_max_test_m_s']:.3f} m/s against"
                f" {last_test:.3f} m/s measured, so this update reads the model error at the"
                " same instant; its forecast of this shot is less reliable"
            )
        elif mismatch:
            warnings.append(
                "the model does not reproduce the last test: for the last drive it forecasts"
                f" e_max over the test {replay_test:.3f} m/s against {last_test:.3f} m/s"
                " measured, so its forecast of this shot is not reliable either"
            )
    if math.isfinite(forecast_test) and forecast_test > last_test:
        warnings.append(
            f"the forecast e_max over the test ({forecast_test:.3f} m/s) is larger than the"
            f" last run's ({last_test:.3f} m/s, hit to break)"
        )
    forecast_overshoot = post_break_overshoot(
        inputs.aligned.time_s, forecast.velocity_m_s, inputs.target_m_s, forecast.break_time_s
    )
    last_overshoot = _last_overshoot(inputs)
    last_known = math.isfinite(last_overshoot)
    if forecast_overshoot > (last_overshoot if last_known else 0.0) + OVERSHOOT_WARNING_M_S:
        last_text = (
            f"last run: {last_overshoot:.1f} m/s" if last_known else "the last run did not break"
        )
        warnings.append(
            f"the forecast has the piston surge {forecast_overshoot:.1f} m/s above the target"
            f" after the break ({last_text}): check the travel to the bump stops"
        )
    return ShotCheck(
        frequencies_Hz=f,
        convergence=nominal,
        convergence_worst=worst,
        trusted_up_to_Hz=trusted,
        valve_bandwidth_Hz=valve_hz,
        energy_above_trust=above_trust,
        energy_above_valve=above_valve,
        forecast_velocity_m_s=on_drive_clock(inputs, forecast.velocity_m_s),
        forecast_e_max_m_s=metrics["forecast_e_max_m_s"],
        forecast_e_mean_m_s=metrics["forecast_e_mean_m_s"],
        last_e_max_m_s=last,
        forecast_e_max_test_m_s=forecast_test,
        last_e_max_test_m_s=last_test,
        warnings=warnings,
        forecast_overshoot_m_s=forecast_overshoot,
        last_overshoot_m_s=last_overshoot,
        details={
            "forecast_impact_s": forecast.impact_time_s,
            "forecast_break_s": forecast.break_time_s,
            "c1_forecast": c1_value,
            "spool_rate_per_s": rate,
            "runup_shift_s": inputs.runup_shift_s,
            "method": method,
            "operating_velocity_m_s": op,
            "sample_time_s": dt,
            "specimen_scale": float(specimen_scale),
            "replay_forecast_e_max_test_m_s": replay_test,
            "error_index_fallback": problem.details.get("error_index_fallback"),
        },
    )


def _last_overshoot(inputs: Trial) -> float:
    """The last record's post-break overshoot on the drive's grid (as the forecast's)."""
    fracture = inputs.fracture
    return post_break_overshoot(
        inputs.aligned.time_s,
        inputs.aligned.velocity_m_s,
        inputs.target_m_s,
        fracture.break_s if fracture.broke else None,
    )


def _json_number(value: float) -> float | None:
    return value if math.isfinite(value) else None
