"""Re-fitting the forecast model to the last test, and load-dependent regularisation.

Used by :func:`hrt_gui.learning.model_based.problem.build_problem` before each update (see
:func:`adapt_to_trial`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrt_gui.learning.model_based.full_grid import FullInputs
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.settings import IterationSettings
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray
from hrt_gui.signals import iir
from hrt_gui.signals.filters import velocity_filter_sos


def load_regularisation(
    model: PlantModel, force_N: FloatArray, options: ModelBasedOptions
) -> float:
    """Multiplier of λ_c and λ_Q from the measured load (see ``stall_scaling``)."""
    if options.stall_scaling == 0.0:
        return 1.0
    ratio = float(np.max(force_N)) / (model.machine.area * model.machine.pressure_drop)
    return float(np.clip((max(ratio, 1e-6) / 0.5) ** options.stall_scaling, 0.05, 10.0))


#: Candidate spool rate limits (full strokes per second) tried by :func:`adapt_to_trial`.
SPOOL_RATE_CANDIDATES = (np.inf, 300.0, 200.0, 150.0, 120.0, 100.0, 80.0, 60.0, 45.0, 30.0)
#: Candidate load influence factors c₁ (eq. 19).
C1_CANDIDATES = tuple(np.round(np.linspace(0.0, 1.2, 13), 3))
#: Candidate factors on the nonlinear plant's pressure drop ``Ps − Pr`` (its stall force).
PRESSURE_CANDIDATES = (0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2)
#: Candidate factors on the nonlinear plant's moving mass M (ω₂ and ζ₂₀ kept,
#: :meth:`~.coupled_nonlinear.CoupledNonlinear.with_mass_scale`).
MASS_CANDIDATES = (0.4, 0.5, 0.6, 0.7, 0.85, 1.0, 1.2, 1.4, 1.7, 2.0)
#: A re-fitted model must explain the last test this much better (relative) to be used.
ADAPT_MIN_GAIN = 0.05


def adapt_to_trial(
    coupled: Any,
    drive_V: FloatArray,
    inputs: FullInputs,
    settings: IterationSettings,
    full_scale_V: float,
    segment: slice,
    *,
    fit_c1: bool = True,
    adapt: bool = True,
    fit_rate: bool = True,
    fit_pressure: bool = False,
    fit_mass: bool = False,
    model_rate_per_s: float = np.inf,
) -> tuple[Any, dict[str, Any]]:
    """Re-fit c₁ (eq. 19), a spool rate limit and the nonlinear plant's mass to the last test.

    The identified model is fitted to identification runs; along an iterated test the
    valve is asked for much faster and larger moves, and the load is compensated instead
    of slowing the piston. Two numbers matter most there and are cheap to re-fit from the
    measured test alone: the load influence factor c₁ (the paper: "adjust c₁ depending
    on velocity", Section 4.3) and the spool's largest rate (pilot-flow limit; the paper's
    simulator has "limited valve slew rate", Section 6). The model is run along the
    measured drive with the measured force for each candidate pair; the pair whose
    measured-velocity image (derivative + the velocity filter) best matches the measured
    velocity over the window (mean offset removed, test samples weighted fully, the rest
    by 0.3) is used if it explains the test at least :data:`ADAPT_MIN_GAIN` better than
    the identified model. A rate is only tried when ``fit_rate`` is set and the drive
    asked for a faster spool inside the window (a constant drive cannot show a limit).
    ``model_rate_per_s`` is the identified model's own limit
    (:attr:`~hrt_gui.model.plant_model.PlantModel.spool_rate_per_s`, built into
    ``coupled``): it is kept unless a slower candidate explains the test better.

    With ``fit_mass`` (the nonlinear plant) a factor on its moving mass M is fitted with
    the rest (:data:`MASS_CANDIDATES`). The identified M is the *effective* mass of the
    linear model's force path (:mod:`hrt_gui.identification.specimen`): fitted with c₁
    it absorbs what the linear model lacks, and came out at 28 kg on compact25 (moving
    mass 15 kg in its machine file), 56 kg on heavy45 (45 kg). The nonlinear plant of
    eq. 1–4 carries the force on the oil itself, and there M is the inertia the
    specimen's force decelerates: too large, and the forecast dip at the hit is too
    shallow. The last test's loading shows it (the re-fit found 0.5 × 28 kg on compact25,
    0.7–1.0 × 56 kg on heavy45).
    """
    aligned = inputs.aligned
    rows = np.flatnonzero(inputs.mask)
    force = np.where(aligned.covered, aligned.force_N, 0.0)
    weights = np.where(force[rows] > settings.force_threshold_N, 1.0, 0.3)
    measured = aligned.velocity_m_s[rows]
    fs = 1.0 / aligned.dt_s
    sos = velocity_filter_sos(settings.velocity_filter_Hz, fs)
    zero = np.zeros(drive_V.size)

    def misfit(candidate: Any) -> float:
        y, _, _ = candidate.run(drive_V, zero, prescribed_N=force, stop=segment.stop)
        part = y[: segment.stop]
        v = iir.sosfiltfilt(sos, np.gradient(part, aligned.dt_s), padtype="odd")[rows]
        residual = measured - v
        residual -= np.average(residual, weights=weights)
        return float(np.dot(weights, residual * residual))

    # A rate limit can only show in a test whose drive asked for a faster spool inside
    # the window; the run-up's start step lies before it and the identified model's
    # run-up is not what this adaptation is for. Slower candidates are not tried.
    commanded = (
        np.abs(np.diff(drive_V[rows])) / (aligned.dt_s * full_scale_V)
        if rows.size > 1
        else np.zeros(1)
    )
    fastest_commanded = float(np.max(commanded)) if commanded.size else 0.0
    rate_candidates = [model_rate_per_s] + [
        r
        for r in SPOOL_RATE_CANDIDATES
        if fit_rate and r < min(fastest_commanded, model_rate_per_s)
    ]
    base_c1 = coupled.c1
    best = (misfit(coupled), base_c1, model_rate_per_s, 1.0, 1.0)
    nominal_cost = best[0]
    c1_candidates = C1_CANDIDATES if fit_c1 else (base_c1,)
    scales = PRESSURE_CANDIDATES if fit_pressure else (1.0,)
    masses = MASS_CANDIDATES if fit_mass else (1.0,)
    for c1 in c1_candidates if adapt else ():
        for rate in rate_candidates:
            fitted = coupled.with_parameters(c1=c1, spool_rate_V_s=rate * full_scale_V)
            for scale in scales:
                scaled = fitted if scale == 1.0 else fitted.with_pressure_scale(scale)
                for mass in masses:
                    if (c1, rate, scale, mass) == (base_c1, model_rate_per_s, 1.0, 1.0):
                        continue  # the identified model itself: its misfit is nominal_cost
                    candidate = scaled if mass == 1.0 else scaled.with_mass_scale(mass)
                    cost = misfit(candidate)
                    if cost < best[0]:
                        best = (cost, c1, rate, scale, mass)
    cost, c1, rate, scale, mass = best
    info = {
        "adapted": False,
        "adapted_c1": base_c1,
        "adapted_spool_rate_per_s": float(model_rate_per_s),
        "adapted_pressure_scale": 1.0,
        "adapted_mass_scale": 1.0,
        "adapt_misfit_identified": nominal_cost,
        "adapt_misfit_best": cost,
        "adapt_misfit_used": nominal_cost,
    }
    if cost < (1.0 - ADAPT_MIN_GAIN) * nominal_cost:
        coupled = coupled.with_parameters(c1=float(c1), spool_rate_V_s=rate * full_scale_V)
        if scale != 1.0:
            coupled = coupled.with_pressure_scale(scale)
        if mass != 1.0:
            coupled = coupled.with_mass_scale(mass)
        info.update(
            {
                "adapted": True,
                "adapted_c1": float(c1),
                "adapted_spool_rate_per_s": float(rate),
                "adapted_pressure_scale": float(scale),
                "adapted_mass_scale": float(mass),
                "adapt_misfit_used": cost,
            }
        )
    return coupled, info
