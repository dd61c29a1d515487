"""Step 5 of Section 4.3: the load influence factor c₁ from specimen tests.

"Perform some tests with different strength specimen for fine-tuning and adjusting load
influence factor c₁." Only a fraction of the measured force is "seen" by the actuator
as a steady load, 𝓕 = c₁F (eq. 19), which lowers the steady-state velocity by
r(c₁F) (eq. 18). With the measured force as input, the linear plant of Figure 3
(:func:`~hrt_gui.model.linear_plant.simulate_linear`) predicts the velocity drop of
the test; c₁ is chosen so that the prediction matches the measured drop in least
squares over the loading window. Since "c₁ is larger at low velocities, and small at the
higher end of the speed range", records at several test velocities give one c₁ per
velocity (``c1_by_velocity``) besides the overall value.

The "fine-tuning" may also cover the force path of eq. 16, ``(s + 2ζ₂ω₂)/M · f``: with
ω₂ measured in step 3, the moving mass M appears nowhere else in the linear model, and a
datasheet M is uncertain. Fitted together with c₁ it is an *effective* mass (see
:func:`fit_c1`); by default it is tuned only where that clearly improves the fit. On an
earlier version of the virtual machine, whose datasheet mass was 7 % below the true one,
c₁ alone predicted held-out specimen tests with a fit of 71 %, c₁ with M with 86 %; on
the current one the datasheet mass is 10 % above the true one, c₁ alone reaches 89.5 %
and the mass (+0.2 points) is left at its datasheet value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from hrt_gui.errors import InputError
from hrt_gui.identification._lsq import monitored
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
from hrt_gui.signals.metrics import (
    DEFAULT_FORCE_THRESHOLD_N,
    loading_window,
    specimen_peak_force,
)
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report

#: Records whose test velocities differ by less than this fraction share one c₁.
VELOCITY_GROUP_TOLERANCE = 0.05
#: With ``fit_mass=None`` the force-path mass is tuned only if that raises the fit of
#: the specimen records by more than this many percentage points.
MASS_FIT_GAIN_PERCENT = 2.0


@dataclass(frozen=True)
class C1Fit(FitResult):
    """Result of :func:`fit_c1`.

    Attributes
    ----------
    c1
        Overall load influence factor (all records together).
    c1_by_velocity
        ``{velocity_m_s: c1}`` when the records span several velocities, else empty.
    fit_percent_c1_zero
        The same fit figure with c₁ = 0 (the force then acts only through eq. 16's
        force path), everything else unchanged, for comparison.
    operating_velocities_m_s
        Velocity of each record at which ζ₂ and the groups were taken.
    model
        The input model with c₁, ``c1_by_velocity`` (and the effective mass) applied.
    """

    c1: float = math.nan
    c1_by_velocity: dict[float, float] = field(default_factory=dict)
    fit_percent_c1_zero: float = math.nan
    operating_velocities_m_s: tuple[float, ...] = ()
    model: PlantModel | None = None


@dataclass(frozen=True)
class _Prepared:
    name: str
    dt: float
    time: FloatArray
    drive: FloatArray
    force: FloatArray
    measured: FloatArray
    window: slice
    velocity: float
    initial_drive: float


def _prepare(
    records: Sequence[Record],
    targets: Sequence[float | None],
    threshold_N: float,
    margins_s: tuple[float, float],
    cutoff_Hz: float,
    model: PlantModel,
) -> list[_Prepared]:
    prepared = []
    for index, (record, target) in enumerate(zip(records, targets, strict=True)):
        name = record_name(record, index, "specimen")
        t0, t1 = loading_window(record.time_s, record.force_N, threshold_N, name)
        a = int(np.searchsorted(record.time_s, t0 - margins_s[0]))
        b = int(np.searchsorted(record.time_s, t1 + margins_s[1], side="right"))
        velocity = measured_velocity(record, cutoff_Hz)
        if target is None:
            # The test velocity as run: the mean over the 5 ms before the specimen loads.
            pre = slice(max(0, a - round(5e-3 / record.dt_s)), max(a, 1))
            target = float(np.mean(velocity[pre]))
        prepared.append(
            _Prepared(
                name,
                record.dt_s,
                record.time_s,
                record.drive_V,
                record.force_N,
                velocity,
                slice(a, b),
                float(target),
                initial_drive(record, model.calibration, velocity),
            )
        )
    return prepared


def _simulate(model: PlantModel, rec: _Prepared, c1: float, cutoff_Hz: float) -> FloatArray:
    response = simulate_linear(
        model, rec.drive, rec.force, rec.dt, rec.velocity, c1=c1, initial_drive_V=rec.initial_drive
    )
    return filter_like_measurement(response, 1.0 / rec.dt, cutoff_Hz)


def _with_mass(model: PlantModel, mass_kg: float) -> PlantModel:
    return model.with_updates(machine=dataclasses.replace(model.machine, M=float(mass_kg)))


def _fit_group(
    model: PlantModel,
    group: list[_Prepared],
    cutoff_Hz: float,
    start: tuple[float, float | None],
    c1_max: float,
    progress: ProgressCallback | None,
    cancel: CancelToken | None,
    span: tuple[float, float],
) -> tuple[FloatArray, FloatArray]:
    """Least-squares c₁ — and the force-path mass, if ``start[1]`` is given — for a group."""
    fit_mass = start[1] is not None

    def residuals(x: FloatArray) -> FloatArray:
        trial = _with_mass(model, x[1]) if fit_mass else model
        return np.concatenate(
            [
                (_simulate(trial, rec, float(x[0]), cutoff_Hz) - rec.measured)[rec.window]
                for rec in group
            ]
        )

    m0 = model.machine.M
    x0 = [float(np.clip(start[0], 0.0, c1_max))]
    lower, upper, scale = [0.0], [c1_max], [0.1]
    if fit_mass:
        x0.append(float(np.clip(start[1], 0.5 * m0, 3.0 * m0)))
        lower.append(0.5 * m0)
        upper.append(3.0 * m0)
        scale.append(0.1 * m0)
    fit = optimize.least_squares(
        monitored(residuals, progress, cancel, 40, span[0], span[1], "fitting c1"),
        np.array(x0),
        bounds=(lower, upper),
        x_scale=scale,
        diff_step=1e-3,
        method="trf",
    )
    sigma = jacobian_uncertainties(fit.jac, fit.fun, residual_correlation_length(fit.fun))
    return fit.x, sigma


def fit_c1(
    records: Sequence[Record],
    model: PlantModel,
    target_velocities_m_s: Sequence[float | None] | float | None = None,
    *,
    fit_mass: bool | None = None,
    force_threshold_N: float = DEFAULT_FORCE_THRESHOLD_N,
    window_margins_s: tuple[float, float] = (2e-3, 5e-3),
    by_velocity: bool = True,
    velocity_cutoff_Hz: float = 500.0,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> C1Fit:
    """Fit the load influence factor c₁ (eq. 19) to specimen tests.

    Parameters
    ----------
    records
        Tests with specimen (force above the threshold during loading).
    model
        The model from the previous steps (calibration, valve, actuator).
    target_velocities_m_s
        Test velocity of each record (one value for all, or ``None`` entries): the
        operating point of ζ₂ (eq. 15) and the key of ``c1_by_velocity``. ``None``
        takes the measured velocity just before loading.
    fit_mass
        Also fine-tune the moving mass M of the force path of eq. 16 (the only place
        the linear model uses M once ω₂ is measured). The fitted value is an
        *effective* mass: besides the true moving mass it absorbs what the linear
        model leaves out under load, above all the damping that grows with the force
        (eq. 20, "not considered in the current implementation"). It is fitted over
        all records together; the per-velocity c₁ are fitted with it held. ``None``
        (default) decides from the data: the mass is tuned only if that raises the
        fit by more than :data:`MASS_FIT_GAIN_PERCENT` points, else the datasheet
        mass is kept (the nonlinear model of the learning methods uses it too).
    force_threshold_N
        Force above which a sample belongs to the test (eq. 35).
    window_margins_s
        The fit window reaches this far before the first and after the last loaded
        sample, s.
    by_velocity
        Also fit one c₁ per group of records at the same velocity (within 5 %).
    velocity_cutoff_Hz
        Cut-off of the velocity filter (applied to the model response too).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    C1Fit
        ``model`` holds the tuned model (c₁, ``c1_by_velocity`` and, with
        ``fit_mass``, the machine description with the effective M).

    Raises
    ------
    RecordContentError
        A record with no force above the threshold (message names the record).
    """
    records = list(records)
    if not records:
        raise InputError("no specimen records given")
    if target_velocities_m_s is None or isinstance(target_velocities_m_s, int | float):
        targets: list[float | None] = [target_velocities_m_s] * len(records)  # type: ignore[list-item]
    else:
        targets = list(target_velocities_m_s)
        if len(targets) != len(records):
            raise InputError(
                f"{len(targets)} target velocities given for {len(records)} specimen records"
            )
    check(cancel)
    prepared = _prepare(
        records, targets, force_threshold_N, window_margins_s, velocity_cutoff_Hz, model
    )
    machine = model.machine
    # r(c₁F) is only meaningful while c₁F stays below the stall force A(Ps − Pr) (eq. 18),
    # for the force the specimen carried: the load cell's ringing at the impact reads
    # above it, and bounding c₁ by that peak held c₁ at the bound on strong specimens.
    peak = max(specimen_peak_force(rec.force, 1.0 / rec.dt) for rec in prepared)
    c1_max = min(5.0, 0.95 * machine.area * machine.pressure_drop / max(peak, 1.0))
    groups = _velocity_groups(prepared) if by_velocity else []
    n_steps = 1 + (len(groups) if len(groups) > 1 else 0)
    first = (0.0, 1.0 / n_steps)
    half = (0.0, 0.5 / n_steps)
    gains: dict[str, float] = {}
    if fit_mass is None:
        # Both variants, and the mass only where the data ask for it.
        x0, s0 = _fit_group(
            model, prepared, velocity_cutoff_Hz, (model.c1, None), c1_max, progress, cancel, half
        )
        x1, s1 = _fit_group(
            model,
            prepared,
            velocity_cutoff_Hz,
            (float(x0[0]), machine.M),
            c1_max,
            progress,
            cancel,
            (half[1], first[1]),
        )
        gains = {
            "fit_percent_datasheet_mass": _fit_figure(
                model, prepared, float(x0[0]), velocity_cutoff_Hz
            ),
            "fit_percent_fitted_mass": _fit_figure(
                _with_mass(model, x1[1]), prepared, float(x1[0]), velocity_cutoff_Hz
            ),
        }
        fit_mass = (
            gains["fit_percent_fitted_mass"] - gains["fit_percent_datasheet_mass"]
            > MASS_FIT_GAIN_PERCENT
        )
        x, sigma = (x1, s1) if fit_mass else (x0, s0)
    else:
        x, sigma = _fit_group(
            model,
            prepared,
            velocity_cutoff_Hz,
            (model.c1, machine.M if fit_mass else None),
            c1_max,
            progress,
            cancel,
            first,
        )
    c1, c1_sigma = float(x[0]), float(sigma[0])
    tuned = _with_mass(model, x[1]) if fit_mass else model
    by_v: dict[float, float] = {}
    by_v_sigma: dict[str, float] = {}
    if len(groups) > 1:
        for k, (speed, group) in enumerate(groups):
            span = ((k + 1) / n_steps, (k + 2) / n_steps)
            xg, sg = _fit_group(
                tuned, group, velocity_cutoff_Hz, (c1, None), c1_max, progress, cancel, span
            )
            by_v[speed] = float(xg[0])
            by_v_sigma[f"c1@{speed:.4g}m/s"] = float(sg[0])
    final = tuned.with_updates(c1=c1, c1_by_velocity=by_v)
    segments, zero_segments = [], []
    for rec in prepared:
        response = _simulate(final, rec, final.c1_at(rec.velocity), velocity_cutoff_Hz)
        without = _simulate(final, rec, 0.0, velocity_cutoff_Hz)
        t = rec.time[rec.window]
        segments.append(RecordFit(rec.name, t, rec.measured[rec.window], response[rec.window]))
        zero_segments.append(without[rec.window])
    measured = [s.measured for s in segments]
    parameters = {"c1": c1} | {f"c1@{v:.4g}m/s": c for v, c in by_v.items()}
    uncertainties = {"c1": c1_sigma} | by_v_sigma
    if fit_mass:
        parameters["M"] = float(x[1])
        uncertainties["M"] = float(sigma[1])
    fit_zero = combined_fit(measured, zero_segments)
    report(progress, 1.0, "c1 fitted")
    return C1Fit(
        step="specimen",
        parameters=parameters,
        uncertainties=uncertainties,
        fit_percent=combined_fit(measured, [s.model_response for s in segments]),
        segments=tuple(segments),
        source=", ".join(rec.name for rec in prepared),
        details={
            "fit_percent_c1_zero": fit_zero,
            "operating_velocities_m_s": [rec.velocity for rec in prepared],
            "force_threshold_N": force_threshold_N,
            "c1_max": c1_max,
            "mass_datasheet_kg": float(machine.M),
            "mass_fitted": bool(fit_mass),
            **gains,
        },
        c1=c1,
        c1_by_velocity=by_v,
        fit_percent_c1_zero=fit_zero,
        operating_velocities_m_s=tuple(rec.velocity for rec in prepared),
        model=final,
    )


def _fit_figure(model: PlantModel, group: list[_Prepared], c1: float, cutoff_Hz: float) -> float:
    """Combined NRMSE fit of ``model`` with one c₁ over the group's windows."""
    measured = [rec.measured[rec.window] for rec in group]
    modelled = [_simulate(model, rec, c1, cutoff_Hz)[rec.window] for rec in group]
    return combined_fit(measured, modelled)


def _velocity_groups(prepared: list[_Prepared]) -> list[tuple[float, list[_Prepared]]]:
    """Records grouped by |velocity| within :data:`VELOCITY_GROUP_TOLERANCE`, slowest first."""
    groups: list[tuple[float, list[_Prepared]]] = []
    for rec in sorted(prepared, key=lambda r: abs(r.velocity)):
        speed = abs(rec.velocity)
        if groups and abs(speed - groups[-1][0]) <= VELOCITY_GROUP_TOLERANCE * max(speed, 1e-9):
            members = [*groups[-1][1], rec]
            groups[-1] = (float(np.mean([abs(r.velocity) for r in members])), members)
        else:
            groups.append((speed, [rec]))
    return groups
