"""The panels' single door to the core: Qt-free calls returning plain result objects.

Panels compute nothing themselves; they call these functions with the session's arrays
and draw what comes back. Each function is a thin adapter over the core packages
(:mod:`hrt_gui.model`, :mod:`hrt_gui.identification`, :mod:`hrt_gui.learning`,
:mod:`hrt_gui.machine`, :mod:`hrt_gui.io`) so that a change of a core signature is
absorbed in one place. The imports are local because the GUI must start (and show a clear
message) even if one of those packages fails to import.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray, Record

#: The paper's velocity-filter cut-off (Section 2), Hz.
DEFAULT_VELOCITY_CUTOFF_HZ = 500.0


@dataclass(frozen=True)
class Overlay:
    """Measured vs model signal of one record, with the fit figure and the residual.

    ``fit_percent`` is the normalised RMS fit of MATLAB's ``compare``:
    ``100 (1 − ‖y − ŷ‖ / ‖y − mean(y)‖)``.
    """

    name: str
    time_s: FloatArray
    measured: FloatArray
    model: FloatArray
    #: ``measured − model``; for long records an on-demand
    #: :class:`~hrt_gui.gui.overlay_kernels.Difference` (array-like, sliceable).
    residual: FloatArray
    fit_percent: float
    unit: str = "m/s"


#: Above this many samples an overlay's residual is computed where it is looked at
#: rather than stored (the plots' level-of-detail threshold).
LAZY_RESIDUAL_SAMPLES = 250_000


def fit_percent(measured: FloatArray, model: FloatArray) -> float:
    """Normalised RMS fit in percent (MATLAB ``compare``), :func:`hrt_gui.signals.fit.nrmse_fit`."""
    from hrt_gui.signals.fit import nrmse_fit

    return nrmse_fit(measured, model)


def make_overlay(name: str, time_s: FloatArray, measured: FloatArray, model: FloatArray) -> Overlay:
    """Bundle a measured and a model signal into an :class:`Overlay`."""
    from hrt_gui.gui import overlay_kernels

    measured = np.asarray(measured, dtype=np.float64)
    model = np.asarray(model, dtype=np.float64)
    if overlay_kernels.AVAILABLE and measured.shape == model.shape and measured.ndim == 1:
        if measured.size > LAZY_RESIDUAL_SAMPLES:
            residual = overlay_kernels.Difference(measured, model)
            return Overlay(
                name, time_s, measured, model, residual, overlay_kernels.fit_only(measured, model)
            )
        residual, fit = overlay_kernels.residual_and_fit(measured, model)
        return Overlay(name, time_s, measured, model, residual, fit)
    return Overlay(name, time_s, measured, model, measured - model, fit_percent(measured, model))


def measured_velocity(record: Record) -> FloatArray:
    """The record's velocity (:func:`~hrt_gui.signals.filters.record_velocity`, Section 2).

    The result is cached on the record's metadata-free attribute so long records are
    differentiated once per session.
    """
    from hrt_gui.signals.filters import record_velocity

    if record.velocity_m_s is not None:
        return record.velocity_m_s
    cached = getattr(record, "_gui_velocity", None)
    if cached is not None:
        return cached
    velocity = record_velocity(
        record, DEFAULT_VELOCITY_CUTOFF_HZ, derive=_velocity_derivation(record.n_samples)
    )
    object.__setattr__(record, "_gui_velocity", velocity)
    return velocity


def _velocity_derivation(n_samples: int) -> Any:
    """:func:`~hrt_gui.signals.filters.velocity_from_position`, compiled for long signals."""
    from hrt_gui.gui import overlay_kernels
    from hrt_gui.signals.filters import velocity_from_position

    if overlay_kernels.fits_fast_filter(n_samples):
        return overlay_kernels.velocity_from_position_fast
    return velocity_from_position


def derive_velocity(position_m: FloatArray, sample_rate_Hz: float) -> FloatArray:
    """Velocity from the LVDT as :func:`~hrt_gui.signals.filters.velocity_from_position`.

    Long signals take the compiled in-place version (the same numbers, one array made).
    """
    derive = _velocity_derivation(int(np.size(position_m)))
    return derive(position_m, sample_rate_Hz, cutoff_for_rate(sample_rate_Hz))


def operating_velocity(record: Record) -> float:
    """The operating velocity U for the linearisation (ζ₂ of eq. 15) of a record.

    Taken from the record's metadata (``target_velocity_m_s`` or ``mean_velocity_m_s``)
    when the test procedure wrote it, otherwise the mean measured speed.
    """
    for key in ("target_velocity_m_s", "mean_velocity_m_s", "velocity_m_s"):
        if key in record.metadata:
            try:
                return float(record.metadata[key])
            except ValueError:
                pass
    return mean_speed(measured_velocity(record))


def mean_speed(velocity_m_s: FloatArray, block: int = 1 << 16) -> float:
    """Mean of ``|velocity|``, block by block (no full-length temporary for long records)."""
    v = np.asarray(velocity_m_s, dtype=np.float64)
    if v.size <= block:
        return float(np.mean(np.abs(v)))
    total = sum(float(np.abs(v[i : i + block]).sum()) for i in range(0, v.size, block))
    return total / v.size


def velocity_cutoff_Hz(record: Record) -> float:
    """Cut-off of the zero-phase filter deriving velocity from the LVDT (Section 2)."""
    return cutoff_for_rate(record.sample_rate_Hz)


def cutoff_for_rate(sample_rate_Hz: float) -> float:
    """The LVDT velocity filter's cut-off at a sample rate (500 Hz, at most 0.45 × rate).

    :func:`hrt_gui.signals.filters.cutoff_for_rate` of the paper's 500 Hz.
    """
    from hrt_gui.signals import filters

    return filters.cutoff_for_rate(DEFAULT_VELOCITY_CUTOFF_HZ, sample_rate_Hz)


def simulate_model_velocity(
    model: PlantModel,
    record: Record,
    *,
    operating_velocity_m_s: float | None = None,
    c1: float | None = None,
    use_force: bool = True,
) -> FloatArray:
    """Velocity of the linear plant model (Figure 3) for the record's drive and force.

    The model starts in the steady state of the record's first measured velocity (a
    record that starts from rest starts the model at the drive giving zero velocity, not
    at the first drive sample). When the measured velocity is derived from the LVDT,
    the model's velocity passes through the same zero-phase filter, so that the overlay
    compares like with like (the filter costs no delay).
    """
    from hrt_gui.gui import overlay_kernels
    from hrt_gui.model.linear_plant import simulate_linear
    from hrt_gui.signals.filters import zero_phase_lowpass

    if operating_velocity_m_s is None:
        operating_velocity_m_s = operating_velocity(record)
    measured = measured_velocity(record)
    initial_drive = float(model.calibration.drive(float(measured[0])))
    filtered = record.velocity_m_s is None and record.n_samples > 30
    if overlay_kernels.fits_fast_filter(record.n_samples):
        # Compiled single passes with simulate_linear's and zero_phase_lowpass's numbers
        # (tested to the bit), the model written straight into the filter's buffer: a
        # tenth of the time and one full-length array, for live edits and long imports.
        sos, pad = overlay_kernels.lowpass_design(record.sample_rate_Hz, velocity_cutoff_Hz(record))
        pad = pad if filtered else 0
        buffer = overlay_kernels.padded_buffer(record.n_samples, pad)
        velocity = overlay_kernels.simulate_linear_fast(
            model,
            record.drive_V,
            record.force_N if use_force else None,
            record.dt_s,
            operating_velocity_m_s,
            c1=c1,
            initial_drive_V=initial_drive,
            out=buffer[pad : pad + record.n_samples],
        )
        return overlay_kernels.zero_phase_in_place(buffer, pad, sos) if filtered else velocity
    force = record.force_N if use_force else np.zeros_like(record.force_N)
    velocity = np.asarray(
        simulate_linear(
            model,
            record.drive_V,
            force,
            record.dt_s,
            operating_velocity_m_s,
            c1=c1,
            initial_drive_V=initial_drive,
        ),
        dtype=np.float64,
    )
    if filtered:
        velocity = zero_phase_lowpass(velocity, record.sample_rate_Hz, velocity_cutoff_Hz(record))
    return velocity


def record_overlay(
    name: str,
    model: PlantModel,
    record: Record,
    *,
    operating_velocity_m_s: float | None = None,
    c1: float | None = None,
    use_force: bool = True,
) -> Overlay:
    """Measured vs linear-model velocity of one record."""
    simulated = simulate_model_velocity(
        model,
        record,
        operating_velocity_m_s=operating_velocity_m_s,
        c1=c1,
        use_force=use_force,
    )
    return make_overlay(name, record.time_s, measured_velocity(record), simulated)


#: Steps recorded without specimen: their model overlays ignore the force channel.
NO_FORCE_ROLES = frozenset({"calibration", "shut_valve", "square_wave"})


def step_overlay(role: str, name: str, model: PlantModel, record: Record) -> Overlay:
    """The overlay a panel shows for a record of its step, cached per (record, model).

    A model is immutable, so the overlay of a record for one model object never
    changes: redrawing a panel (tab switch, re-selection) or preparing a long record's
    overlay in the import worker computes it once. An edit creates a new model and
    therefore a new overlay.
    """
    use_force = role not in NO_FORCE_ROLES
    c1 = model.c1 if role == "specimen" else None
    cached = getattr(record, "_gui_overlay", None)
    if cached is not None and cached[0] is model and cached[1] == (use_force, c1):
        overlay = cached[2]
    else:
        overlay = record_overlay(name, model, record, use_force=use_force, c1=c1)
        object.__setattr__(record, "_gui_overlay", (model, (use_force, c1), overlay))
    if overlay.name != name:
        overlay = Overlay(name, *(getattr(overlay, f) for f in _OVERLAY_FIELDS))
    return overlay


_OVERLAY_FIELDS = ("time_s", "measured", "model", "residual", "fit_percent", "unit")


def result_overlay(name: str, result: Any) -> Overlay | None:
    """The overlay carried by an identification result object, if it has one."""
    try:
        time_s = np.asarray(result.time_s, dtype=np.float64)
        measured = np.asarray(result.measured, dtype=np.float64)
        model = np.asarray(result.model_response, dtype=np.float64)
    except (AttributeError, TypeError, ValueError):
        return None
    if time_s.ndim != 1 or measured.shape != time_s.shape or model.shape != time_s.shape:
        return None
    fit = getattr(result, "fit_percent", None)
    overlay = make_overlay(name, time_s, measured, model)
    if fit is not None and np.isfinite(fit):
        overlay = Overlay(name, time_s, measured, model, measured - model, float(fit))
    return overlay


def physical_estimates(machine: Any) -> dict[str, float]:
    """Eq. 15 estimates (and the data-sheet valve values) from the machine description."""
    try:
        from hrt_gui.identification.physical import physical_estimates as estimates

        return {k: float(v) for k, v in estimates(machine).items()}
    except ImportError:
        from hrt_gui.model import linear

        return {
            "omega1": machine.omega1,
            "zeta1": machine.zeta1,
            "delay": machine.delay,
            "omega2": linear.actuator_omega2(machine),
            "zeta20": linear.actuator_zeta20(machine),
            "zeta21": linear.actuator_zeta21(machine),
            "calibration_gain": linear.calibration_gain(machine),
        }


def initial_model(machine: Any) -> PlantModel:
    """The starting model of Section 4.3 step 1 (physical estimates)."""
    from hrt_gui.identification.physical import initial_model as build

    return build(machine)


def require(condition: bool, reason: str) -> None:
    """Raise :class:`InputError` with ``reason`` unless ``condition``."""
    if not condition:
        raise InputError(reason)


def result_overlays(result: Any) -> list[Overlay]:
    """One overlay per record of a fit result (its ``segments``), or the result's own."""
    overlays = []
    for i, segment in enumerate(getattr(result, "segments", ()) or ()):
        name = Path(str(getattr(segment, "source", "") or f"record {i + 1}")).name
        overlay = result_overlay(name, segment)
        if overlay is not None:
            overlays.append(overlay)
    if overlays:
        return overlays
    single = result_overlay(getattr(result, "source", "") or "fit", result)
    return [] if single is None else [single]


# -- iteration ---------------------------------------------------------------------------
def iteration_settings(values: dict[str, Any]) -> Any:
    """:class:`hrt_gui.learning.settings.IterationSettings` from the panel's settings dict."""
    from hrt_gui.learning.settings import IterationSettings

    return IterationSettings.from_dict(values)


def initial_drive_checks(model: PlantModel, velocity_m_s: float, duration_s: float) -> list[str]:
    """Plausibility of the first run's request: warnings, or an ``InputError`` refusal.

    The model against its datasheet, the target against the calibration table and the
    drive's travel against the stroke (:mod:`hrt_gui.learning.plausibility`).
    """
    from hrt_gui.learning.plausibility import check_constant_target

    return check_constant_target(model, velocity_m_s, duration_s)


def learning_checks(model: PlantModel, velocity_m_s: float) -> list[str]:
    """Plausibility before the next drive: warnings, or an ``InputError`` refusal.

    The model against its datasheet and the target against the calibration table, as
    ``hrt iterate`` checks them (:mod:`hrt_gui.learning.plausibility`).
    """
    from hrt_gui.learning.plausibility import check_model_for_learning, check_target_in_table

    found = check_model_for_learning(model)
    check_target_in_table(model, velocity_m_s)
    return found


def initial_drive(model: PlantModel, velocity_m_s: float, duration_s: float, rate_Hz: float) -> Any:
    """The first run's constant drive from the calibration table (Section 5.2).

    Refused (``InputError``) when :func:`initial_drive_checks` refuses the request.
    """
    from hrt_gui.learning.paper.initial import constant_drive

    initial_drive_checks(model, velocity_m_s, duration_s)
    return constant_drive(model, velocity_m_s, duration_s, rate_Hz)


def run_virtual_test(
    drive: Any, breaking_force_N: float, seed: int = 0, slack_m: float | None = None
) -> tuple[Record, float | None]:
    """Play a drive on the virtual machine against a Table 1 specimen.

    The slack adaptor is set, as an operator sets it up once, so that the grips take the
    specimen 42 ms into the first drive; later runs reuse that ``slack_m`` so the run-up
    is the same from test to test (Section 2). Returns the record and the slack used.
    """
    from hrt_gui.machine import procedures
    from hrt_gui.machine.virtual_machine import VirtualMachine

    vm = VirtualMachine.default()
    if breaking_force_N <= 0:
        return vm.run(drive, None, seed=seed), None
    if slack_m is None:
        slack_m = procedures.slack_for_hit_time(vm, drive)
    specimen = procedures.table1_specimen(breaking_force_N, slack_m)
    record = procedures.specimen_test(vm, drive, specimen, seed=seed)
    record.metadata["breaking_force_N"] = f"{breaking_force_N:g}"
    return record, slack_m


def prepare_trial(
    method: str, model: PlantModel, drive: Any, record: Record, target: float, settings: Any
) -> Any:
    """The record prepared once as ``method`` reads it (``learning.methods.prepare_for``).

    The :class:`~hrt_gui.learning.trial.Trial` holds the aligned record, its window,
    hit and break and errors; hand it to :func:`iterate` and the check before the shot.
    """
    from hrt_gui.learning.methods import prepare_for

    return prepare_for(method, model, drive, record, target, settings)


def iterate(
    method: str,
    model: PlantModel,
    drive: Any,
    record: Record,
    target: float,
    settings: Any,
    trial: Any = None,
    trust_scale: float = 1.0,
) -> Any:
    """One learning iteration (:func:`hrt_gui.learning.methods.iterate`).

    ``result.trial`` is the prepared record it learnt from (``trial`` if given);
    ``trust_scale`` < 1 shrinks the change (:func:`hrt_gui.learning.trust.shrink_result`).
    """
    from hrt_gui.learning.methods import iterate as learn
    from hrt_gui.learning.settings import default_limits
    from hrt_gui.learning.trust import shrink_result

    result = learn(method, model, drive, record, target, settings, trial=trial)
    limits = default_limits(model.machine.drive_full_scale)
    return shrink_result(result, drive, trust_scale, limits)


def predicted_velocity(
    model: PlantModel, drive: Any, record: Record, target: float, c1: float | None
) -> FloatArray:
    """The model's velocity for a new drive under the last measured force (Figure 3).

    The force is taken on the drive's clock (record and drive share t = 0).
    """
    from hrt_gui.model.linear_plant import simulate_linear

    force = np.interp(drive.time_s, record.time_s, record.force_N, left=0.0, right=0.0)
    return np.asarray(
        simulate_linear(model, drive.drive_V, force, drive.dt_s, target, c1=c1), dtype=np.float64
    )


def errors(
    record: Record, target: float, threshold_N: float = 1e3
) -> tuple[float, float, float, float]:
    """e_max, e_mean of eq. 35 as written and e_max, e_mean over the test (hit to break).

    NaN without a test. Both pairs come from :func:`hrt_gui.signals.metrics.record_errors`,
    as in ``hrt metrics`` and the report.
    """
    from hrt_gui.errors import RecordContentError
    from hrt_gui.signals.metrics import record_errors

    velocity = measured_velocity(record)
    try:
        eq35, test = record_errors(record.time_s, velocity, target, record.force_N, threshold_N)
    except (RecordContentError, ValueError):
        nan = float("nan")
        return nan, nan, nan, nan
    return eq35.e_max_m_s, eq35.e_mean_m_s, test.e_max_m_s, test.e_mean_m_s


def loading_span(record: Record, threshold_N: float = 1e3) -> tuple[float, float] | None:
    """First and last instant with force above the threshold, or None."""
    from hrt_gui.signals.metrics import loading_window

    try:
        return loading_window(record.time_s, record.force_N, threshold_N, record.source)
    except (InputError, ValueError):
        return None


def check_drive(
    drive: Any, previous: Any, window: tuple[float, float] | None, full_scale_V: float
) -> Any:
    """The safety report of a drive against the previous one (default limits)."""
    from hrt_gui.learning.safety.checks import check_drive as check
    from hrt_gui.learning.settings import default_limits

    return check(drive, previous, window, default_limits(full_scale_V))


def export_drive(
    path: Any, drive: Any, previous: Any, window: tuple[float, float] | None, full_scale_V: float
) -> tuple[Any, Any]:
    """Check and write a drive; an unsafe one raises :class:`UnsafeDriveError`."""
    from hrt_gui.learning.safety.gate import write_checked_drive
    from hrt_gui.learning.settings import default_limits

    return write_checked_drive(
        path, drive, previous, window, default_limits(full_scale_V), overwrite=True
    )


# -- shut-valve oscillation --------------------------------------------------------------
def detect_shut_time(record: Record, model: PlantModel) -> float | None:
    """The instant the valve was commanded shut (identification's detector), or None."""
    from hrt_gui.identification.shut_valve import find_shut_instant

    period = 2.0 * np.pi / model.omega2
    try:
        index, _how = find_shut_instant(record, record.source or "shut-valve", 3.0 * period)
    except InputError:
        return None
    return float(record.time_s[index])


def shut_valve_overlay(
    name: str,
    record: Record,
    model: PlantModel,
    shut_time_s: float | None,
    fit_window_s: tuple[float, float] | None = None,
    periods: float = 15.0,
) -> Overlay | None:
    """The free oscillation of eq. 16 (x_v = 0) with the model's ω₂, ζ₂₀ over the record.

    Only ω₂ and ζ₂₀ come from the model; the amplitude terms and offset of
    :func:`hrt_gui.identification.shut_valve.damped_oscillation` are the linear
    least-squares fit for those two values, so the overlay shows how well a given
    (ω₂, ζ₂₀) can explain the measurement — the quantity the operator tunes by hand.
    """
    from hrt_gui.identification.shut_valve import damped_oscillation

    period = 2.0 * np.pi / model.omega2
    if fit_window_s is not None and all(np.isfinite(fit_window_s)):
        t0, t1 = fit_window_s
    elif shut_time_s is not None:
        t0 = shut_time_s + 0.25 * period + model.delay
        t1 = t0 + periods * period
    else:
        return None
    keep = (record.time_s >= t0) & (record.time_s <= t1)
    if keep.sum() < 8:
        return None
    t = record.time_s[keep]
    tau = t - t[0]
    y = measured_velocity(record)[keep]
    omega, zeta = model.omega2, min(model.zeta20, 0.99)
    basis = np.column_stack(
        [
            damped_oscillation(tau, omega, zeta, 1.0, 0.0, 0.0),
            damped_oscillation(tau, omega, zeta, 0.0, 1.0, 0.0),
            np.ones_like(tau),
        ]
    )
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return make_overlay(name, t, y, basis @ coef)


def with_fit(model: PlantModel, step: str, fit: Any, **changes: Any) -> PlantModel:
    """The model with a fit's parameters applied and its summary kept in ``model.fits``.

    The model file then records, for every step run in the GUI, what was fitted and how
    well (``FitResult.summary()``), as :func:`hrt_gui.identification.pipeline.identify`
    does for the command line.
    """
    summary = fit.summary() if hasattr(fit, "summary") else {}
    fits = {**model.fits, step: summary}
    provenance = dict(model.provenance)
    steps = [s for s in provenance.get("steps", []) if s != step]
    provenance["steps"] = [*steps, step]
    provenance["gui"] = "hrt-gui"
    return model.with_updates(fits=fits, provenance=provenance, **changes)


class _Summary:
    """A stored fit summary (dict) seen through the attributes of a result object."""

    def __init__(self, data: dict[str, Any]) -> None:
        self.parameters = {k: v for k, v in (data.get("parameters") or {}).items() if v is not None}
        self.uncertainties = {
            k: (float("inf") if v is None else v)
            for k, v in (data.get("uncertainties") or {}).items()
        }
        fit = data.get("fit_percent")
        self.fit_percent = float("nan") if fit is None else float(fit)


#: Step names of model.fits (identification) for the GUI's fit keys.
MODEL_FIT_KEYS = {"c1": "specimen"}


def known_fit(session: Any, step: str) -> Any:
    """The session's fit result of a step, else the summary stored in the model file."""
    if step in session.fits:
        return session.fits[step]
    model = session.model
    data = None if model is None else model.fits.get(MODEL_FIT_KEYS.get(step, step))
    return _Summary(data) if isinstance(data, dict) and "parameters" in data else None
