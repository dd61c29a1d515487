"""Can any *fixed* drive meet the goal with variation? A scatter-robust bound.

The goal is e_max (eq. 35) at most 15 % of the initial run after three iterations
when every test draws specimen strength, run-up timing and grip scatter. A feed-forward
drive is written before the next specimen is mounted, so its scatter is unknown then:
whatever learning method writes the drive, the run it gets is one fixed drive played on a
random test. :mod:`benchmarks.bench_limits` plays the *nominally* best drive on scattered
tests; this benchmark searches for the drive that is best *on average over scatter*.

What is measured, per Table 1 case:

* **start** — the same as :mod:`benchmarks.bench_limits`: the best of the four shots of
  linear c₁ = 1 (the paper's method, default settings) with the model identified from the
  virtual machine's simulated records (:func:`hrt_gui.experiments.identified.identified_model`),
  never the machine's truth. e_max is given in % of the nominal initial run (constant
  drive, no scatter), as in :mod:`benchmarks.bench_limits`.
* **search** — a Levenberg–Marquardt search on a cubic B-spline correction of that drive
  (as :mod:`benchmarks.bench_limits`, but 1 ms knots from 12 ms before to 16 ms after
  the nominal hit: scattered tests hit up to ~2 ms late and break up to ~10 % later)
  that minimises the *mean* over a fixed training set of ``TRAINING_DRAWS`` scattered
  tests (fixed seeds) of a smooth stand-in for each test's e_max,
  ``(Σ_i w_i e_i^8)^(1/8)`` (``w`` a sigmoid of the force around 1 kN, so the eq. 35
  samples count). The stand-in is minimised by iteratively reweighted Gauss–Newton: per
  test the residuals ``√w e⁴`` weighted by ``S^(1/8-1)``, which has the gradient of the
  mean. The Jacobian is by finite differences of 0.05 V (smaller steps vanish in the
  valve's hysteresis), refreshed every ``REFRESH_EVERY`` accepted steps or when a step
  fails, with Broyden rank-one updates after every trial shot in between. When even a
  fresh Jacobian gives no descent, a (1+1) evolution strategy spends the rest of the
  budget on the true objective (mean e_max). The budget is a number of shots
  (``SHOT_BUDGET`` per search), so the result does not depend on the machine's load.
  Two robust drives are searched per case: one on (a) the variation of ``hrt bench
  table1 --beyond --variation`` (:func:`hrt_gui.experiments.beyond.variation_scenario`:
  ±5 % strength and elongation, ±1 ms run-up jitter, default grip and start-position
  tolerances, one sigma) and one on (b) three sources alone (strength ±5 %,
  run-up jitter ±1 ms, the default grip tolerance), so each set's figure is that set's
  own bound.
* **held-out** — each robust drive is played on ``HELD_OUT_DRAWS`` *other* draws of its
  scatter set (the seeds of :mod:`benchmarks.bench_limits`, so its figures compare
  directly; the three-source draws share the full set's strength, timing and grip
  draws). The same draws are played with the starting drive (the baseline) and with the
  nominally best drive (a :mod:`benchmarks.bench_limits` search on the nominal test,
  0.4 ms knots, ``NOMINAL_SHOT_BUDGET`` shots, shorter than bench_limits's). Training
  figures are printed beside the held-out ones: the gap is the over-fitting.

The machine is a black box throughout: the search plays drives with
:func:`hrt_gui.machine.procedures.specimen_test` and reads only the records (velocity from
the LVDT via :func:`hrt_gui.signals.filters.record_velocity`, force from the load cell).

What the figure means: an **upper bound** on what the best fixed drive reaches under
this scatter, found with a few thousand shots of the machine. The truly best fixed drive
is at or below it; a longer or better search (more knots, another objective, more
training draws) could find lower, so a figure above 15 % does not *prove* the goal
unreachable — it shows that a search far richer than three shots on three different
specimens did not reach it. It says nothing about feedback (a controller reacting during
the test), about drives adapted to a measured property of the next specimen before the
shot, or about variation other than the one named. ``met`` is true when *every* held-out
test is at most 15 % (as in :mod:`benchmarks.bench_limits`); the value is the held-out
median of the full variation.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from benchmarks.bench_limits import _spline_basis as _basis
from benchmarks.bench_limits import scatter_sets as _variations
from benchmarks.common import Result
from hrt_gui.experiments.identified import identified_model
from hrt_gui.experiments.table1 import Table1Config, run_table1
from hrt_gui.machine import VirtualMachine
from hrt_gui.machine.procedures import (
    TABLE1_CASES,
    slack_for_hit_time,
    specimen_test,
    table1_specimen,
)
from hrt_gui.record import DriveSignal
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import velocity_errors

#: Scatter draws the robust drive is optimised on (fixed seeds, see ``_training_seeds``).
TRAINING_DRAWS = 12
#: Scatter draws it is judged on: the seeds of ``benchmarks.bench_limits`` (5000 + k).
HELD_OUT_DRAWS = 12
HELD_OUT_SEED = 5000
#: Shots of the machine spent by the robust search per case (about 10 ms each).
SHOT_BUDGET = 2400
#: Shots of the nominal (no scatter) search per case; bench_limits spends ~4000.
NOMINAL_SHOT_BUDGET = 1000
#: Knots of the robust correction: coarser than bench_limits's 0.4 ms, as the scattered
#: hit and fracture instants (a few 0.1 ms) blur finer features anyway; fewer coefficients
#: also fit fewer training draws less closely (less over-fitting).
KNOT_SPACING_S = 1e-3
NOMINAL_KNOT_SPACING_S = 4e-4
#: The correction's span around the nominal hit, s: later than bench_limits's 12 ms, since
#: scattered specimens hit up to ~2 ms late and hold up to ~10 % longer.
WINDOW_BEFORE_S = 0.012
WINDOW_AFTER_S = 0.016
FD_STEP_V = 0.05
POWER = 8
#: Accepted steps between finite-difference Jacobians (Broyden updates in between).
REFRESH_EVERY = 4
#: First step (V per spline coefficient) of the evolution strategy after LM stalls.
ES_SIGMA_V = 0.1
DRIVE_LIMIT_V = 10.0
FORCE_THRESHOLD_N = 1000.0


@dataclass
class _Case:
    """What the search of one Table 1 case starts from (all measured on the machine)."""

    velocity_m_s: float
    start_drive: DriveSignal
    specimen: object
    e_initial_m_s: float
    nominal_seed: int
    hit_s: float


def _setup(case_index: int, model) -> _Case:
    """Linear c₁ = 1 for three iterations; its best shot is the start (as ``bench_limits``)."""
    velocity, force = TABLE1_CASES[case_index]
    vm = VirtualMachine.default()
    table = run_table1(
        Table1Config(methods=("linear_c1_1",), cases=(TABLE1_CASES[case_index],)), model=model
    )
    runs = table.runs["linear_c1_1"][0]
    specimen = table1_specimen(force, slack_for_hit_time(vm, runs[0].drive, 0.042))
    record = runs[0].record
    hit = float(record.time_s[np.argmax(record.force_N > FORCE_THRESHOLD_N)])
    return _Case(
        velocity_m_s=velocity,
        start_drive=min(runs, key=lambda run: run.e_max).drive,
        specimen=specimen,
        e_initial_m_s=runs[0].e_max,
        nominal_seed=10_000 + 100 * case_index,
        hit_s=hit,
    )


class _Shooter:
    """Plays a drive on a fixed list of tests (seed, variation) and reads the records."""

    def __init__(self, case: _Case, tests: list[tuple[int, object]]) -> None:
        self.case = case
        self.tests = tests
        self.vm = VirtualMachine.default()
        self.shots = 0

    def e_max(self, drive: DriveSignal) -> np.ndarray:
        """Eq. 35 e_max of each test, in % of the nominal initial run."""
        return self.play(drive)[1] * 100.0

    def play(self, drive: DriveSignal) -> tuple[np.ndarray, np.ndarray]:
        """Residual rows ``√w (e/e0)^(P/2)`` per test and each test's e_max / e0."""
        rows, maxima = [], []
        for seed, variation in self.tests:
            self.shots += 1
            record = specimen_test(
                self.vm, drive, self.case.specimen, seed=seed, variation=variation
            )
            measured = record_velocity(record)
            error = np.abs(measured - self.case.velocity_m_s) / self.case.e_initial_m_s
            weight = 1.0 / (1.0 + np.exp(-(record.force_N - FORCE_THRESHOLD_N) / 100.0))
            rows.append(np.sqrt(weight) * error ** (POWER / 2))
            metrics = velocity_errors(
                record.time_s, measured, self.case.velocity_m_s, record.force_N
            )
            maxima.append(metrics.e_max_m_s / self.case.e_initial_m_s)
        return np.asarray(rows), np.asarray(maxima)


def robust_search(
    shooter: Any,
    basis: np.ndarray,
    budget: int,
    start: DriveSignal | None = None,
    safe: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[DriveSignal, np.ndarray, int]:
    """Reweighted Levenberg–Marquardt on the mean soft e_max (module docstring).

    Parameters
    ----------
    shooter
        Has ``tests`` (the training draws), a ``shots`` count and ``play(drive)`` giving
        per test the residual rows ``√w (e/e0)^(P/2)`` and e_max / e0 (as :class:`_Shooter`).
    basis
        Correction shapes, one row per coefficient.
    budget
        Shots of the machine the search may spend.
    start
        Drive the correction is added to (default ``shooter.case.start_drive``).
    safe
        Maps a drive in V onto the drives that may be played (default: clip to ±10 V).

    Returns
    -------
    tuple
        The drive of the lowest mean e_max seen at an accepted point, those e_max
        (fraction of the initial run, per training test), and the number of steps taken.
    """
    start = shooter.case.start_drive if start is None else start

    def drive_of(x: np.ndarray) -> DriveSignal:
        drive_V = start.drive_V + x @ basis
        if safe is None:
            drive_V = np.clip(drive_V, -DRIVE_LIMIT_V, DRIVE_LIMIT_V)
        else:
            drive_V = safe(drive_V)
        return DriveSignal(start.time_s, drive_V)

    def cost_of(rows: np.ndarray) -> float:
        return float(np.mean(np.sum(rows**2, axis=1) ** (1.0 / POWER)))

    def jacobian_at(x: np.ndarray, rows: np.ndarray) -> np.ndarray:
        out = np.empty((*rows.shape, x.size))
        for j in range(x.size):
            probe = x.copy()
            probe[j] += FD_STEP_V
            out[..., j] = (shooter.play(drive_of(probe))[0] - rows) / FD_STEP_V
        return out

    n_tests, n_params = len(shooter.tests), basis.shape[0]
    x = np.zeros(n_params)
    rows, maxima = shooter.play(drive_of(x))
    cost = cost_of(rows)
    best_x, best_maxima = x.copy(), maxima
    jacobian = jacobian_at(x, rows)
    damping, accepted, steps, fresh = 1e-2, 0, 0, True
    while shooter.shots + n_tests * (n_params + 8) <= budget:
        # Weights S_d^(1/P - 1) make Σ_d w_d ||r_d||² share the gradient of mean_d S_d^(1/P).
        weights = np.sum(rows**2, axis=1) ** (1.0 / POWER - 1.0)
        success = False
        for _ in range(8):
            hessian = np.einsum("d,dip,diq->pq", weights, jacobian, jacobian)
            gradient = np.einsum("d,dip,di->p", weights, jacobian, rows)
            scale = np.trace(hessian) / n_params + 1e-30
            step = np.linalg.solve(hessian + damping * scale * np.eye(n_params), -gradient)
            trial_rows, trial_maxima = shooter.play(drive_of(x + step))
            # Broyden: the trial shot tells the Jacobian what it missed along the step.
            miss = trial_rows - rows - jacobian @ step
            jacobian += np.einsum("di,p->dip", miss, step) / (step @ step)
            trial_cost = cost_of(trial_rows)
            if trial_cost < cost:
                x, rows, cost = x + step, trial_rows, trial_cost
                if trial_maxima.mean() < best_maxima.mean():
                    best_x, best_maxima = x.copy(), trial_maxima
                damping = max(damping / 3.0, 1e-5)
                success = True
                break
            damping *= 4.0
        steps += 1
        if not success and fresh:
            break  # even a fresh finite-difference Jacobian finds no descent: converged
        accepted += success
        fresh = False
        if not success or accepted % REFRESH_EVERY == 0:
            if shooter.shots + n_tests * n_params > budget:
                break
            jacobian, fresh = jacobian_at(x, rows), True
            damping = min(damping, 1e-2)
    # Once Levenberg–Marquardt stalls (the hysteresis makes the cost rough on the scale of
    # the finite-difference step), a (1+1) evolution strategy spends the rest of the budget
    # on the true objective, the mean eq. 35 e_max, with the 1/5 success rule for its step.
    rng = np.random.default_rng(0)
    sigma = ES_SIGMA_V
    while shooter.shots + n_tests <= budget:
        probe = best_x + sigma * rng.standard_normal(n_params)
        trial_maxima = shooter.play(drive_of(probe))[1]
        steps += 1
        if trial_maxima.mean() < best_maxima.mean():
            best_x, best_maxima = probe, trial_maxima
            sigma *= 1.5
        else:
            sigma *= 1.5**-0.25
    return drive_of(best_x), best_maxima, steps


#: The Table 1 cases' name of the search (kept for importers).
_search = robust_search


def _training_seeds(case_index: int) -> list[int]:
    # Disjoint from the held-out seeds (5000 + k) and from run_table1's (10_000 + 100 c + k).
    return [20_000 + 100 * case_index + k for k in range(TRAINING_DRAWS)]


def _stats(values: np.ndarray) -> str:
    return f"median {np.median(values):.0f} %, max {np.max(values):.0f} %"


def bench_scatter_robust_drive(cases: tuple[int, ...] | None = None) -> list[Result]:
    """Held-out e_max of the drive optimised over scatter, per Table 1 case.

    ``cases`` selects Table 1 cases by index (default all four), for quick experiments.
    """
    model = identified_model(seed=0)
    variations = dict(zip(("full", "three"), _variations(), strict=True))
    held_out = list(range(HELD_OUT_SEED, HELD_OUT_SEED + HELD_OUT_DRAWS))
    results = []
    for case_index in range(len(TABLE1_CASES)) if cases is None else cases:
        velocity, force = TABLE1_CASES[case_index]
        case = _setup(case_index, model)
        time_s = case.start_drive.time_s
        nominal = _Shooter(case, [(case.nominal_seed, None)])
        # The nominal search keeps bench_limits's fine knots: one test has no timing scatter.
        nominal_basis = _basis(
            time_s, case.hit_s - 0.012, case.hit_s + 0.012, NOMINAL_KNOT_SPACING_S
        )
        nominal_drive, nominal_best, _ = _search(nominal, nominal_basis, NOMINAL_SHOT_BUDGET)
        basis = _basis(
            time_s, case.hit_s - WINDOW_BEFORE_S, case.hit_s + WINDOW_AFTER_S, KNOT_SPACING_S
        )
        drives, training, log = {}, {}, []
        for label, variation in variations.items():
            # One robust drive per scatter set: each set's figure is that set's own bound.
            began = time.perf_counter()
            shooter = _Shooter(case, [(s, variation) for s in _training_seeds(case_index)])
            start_training = shooter.e_max(case.start_drive)
            shooter.shots = 0
            drives[label], best, steps = _search(shooter, basis, SHOT_BUDGET)
            training[label] = (start_training, 100.0 * best)
            seconds = time.perf_counter() - began
            log.append(f"{label}: {shooter.shots} shots, {steps} steps, {seconds:.0f} s")
        scores = {}
        for label, variation in variations.items():
            judge = _Shooter(case, [(s, variation) for s in held_out])
            scores[label] = {
                "start": judge.e_max(case.start_drive),
                "nominal": judge.e_max(nominal_drive),
                "robust": judge.e_max(drives[label]),
            }
        held = scores["full"]["robust"]
        notes = [f"held-out {HELD_OUT_DRAWS} draws"]
        for label, title in (("full", "full variation"), ("three", "three sources only")):
            got = scores[label]
            notes.append(
                f"{title}: robust {_stats(got['robust'])}; start {_stats(got['start'])};"
                f" nominal-best {_stats(got['nominal'])}; training {TRAINING_DRAWS} draws"
                f" robust {_stats(training[label][1])} (start {_stats(training[label][0])})"
            )
        notes.append(
            f"search {'; '.join(log)}; nominal-best {nominal.shots} shots,"
            f" nominal e_max {100 * nominal_best[0]:.0f} %"
        )
        results.append(
            Result(
                f"limits: scatter-robust drive, {velocity:g} m/s {force / 1e3:g} kN",
                float(np.median(held)),
                "%",
                "starting drive (linear c1=1 best shot), same held-out draws",
                float(np.median(scores["full"]["start"])),
                "<= 15 % (with variation)",
                bool(np.max(held) <= 15.0),
                note=" | ".join(notes),
            )
        )
    return results


BENCHMARKS = [bench_scatter_robust_drive]
