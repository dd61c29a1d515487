"""How far can any feed-forward drive go on the virtual machine? A bound for the learning methods.

The learning methods must improve a drive from one destroyed specimen
to the next with a model identified from records. This benchmark asks a different
question: with *unlimited* shots on the *same* specimen, what e_max (eq. 35) does the
best drive found reach? If even that misses a goal, the goal is beyond what a
feed-forward drive can do on this plant (valve delay, slew rate, the force's rise and
its sudden release at fracture), whatever the learning method.

The search treats the virtual machine as a black box, exactly like shooting a real
machine: it plays a drive, reads the record (velocity from the LVDT as everywhere, force
from the load cell) and never looks at the simulator's parameters. It starts from the
constant initial drive (the paper's first run; in a longer study this start reached
lower e_max than the best of the four shots of linear c₁ = 1, the paper's method, which
sits in a bang-bang basin) and corrects it by cubic B-splines from 15 ms before to 15 ms
after the hit, in rounds until ``SHOT_BUDGET`` shots are spent:

* Levenberg–Marquardt on ``Σ w_i (e_i/e_0)^p`` (p = 8 or 16, a smooth stand-in for the
  maximum; ``w`` a sigmoid of the force around 1 kN, so the eq. 35 samples count) with a
  finite-difference Jacobian (≥ 0.05 V: smaller steps vanish in the valve's hysteresis);
* the true minimax (eq. 35's maximum itself) by a trust-region sequential linear
  programme: minimise ``t`` subject to ``|e_i + J_i d| ≤ t`` on the loaded samples, the
  drive's ±full scale and slew limit as linear constraints, ``|d|∞ ≤ Δ`` (Δ adapted from
  the ratio of actual to predicted decrease);

each round on another knot grid (0.2–0.8 ms, later rounds shifted by a random fraction of
a knot), since the cost is rough (hysteresis, fracture instant, the loaded set changing)
and a search stalls where a change of grid moves on. Every shot is first made safe as
:func:`hrt_gui.learning.safety.checks.clip_drive` would (±full scale, forward and backward slew
limiter at the default limit of :func:`hrt_gui.learning.settings.default_limits`; the
change faded in and out over ``TAPER_S`` at the span edges), so the
drive found is one the safety check passes; the note says so per case. The result is an
*upper* bound on the best reachable e_max: a better search could find lower, never a real
learning method with 3 shots.

Baseline: linear c₁ = 1 after three iterations, measured in the same run.

Second figure per case: that best drive played on tests *with* scatter (the variation
of ``hrt bench table1 --beyond --variation``, and three sources alone (strength, run-up, grip):
strength, run-up timing, grip). A fixed drive cannot know the next specimen, so this is
what even the nominally best drive gives when the specimen changes under it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.interpolate import BSpline
from scipy.optimize import linprog

from benchmarks.common import Result
from hrt_gui.experiments.identified import identified_model
from hrt_gui.experiments.table1 import Table1Config, run_table1
from hrt_gui.learning.safety.checks import check_drive
from hrt_gui.learning.settings import default_limits, edge_taper
from hrt_gui.machine import VirtualMachine
from hrt_gui.machine.procedures import (
    TABLE1_CASES,
    slack_for_hit_time,
    specimen_test,
    table1_specimen,
)
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.record import DriveSignal
from hrt_gui.signals.filters import record_velocity

#: Shots of the best drive on scattered tests (variation bound).
SCATTER_SHOTS = 12
#: Shots of the machine per case (a count, not seconds, so the result does not depend on
#: the host's load; ~60 s of simulation here).
SHOT_BUDGET = 7500
#: Knot spacing of :func:`_basis` (kept for importers; the rounds use ``ROUNDS``).
KNOT_SPACING_S = 4e-4
FD_STEP_V = 0.05
POWER = 8
#: Span of the correction around the hit of the initial run, s (before, after).
SPAN_S = (0.015, 0.015)
#: Search rounds, cycled: (method, objective power, knot spacing s, finite-difference step V).
ROUNDS = (
    ("lm", 8, 4e-4, 0.05),
    ("minimax", 0, 2e-4, 0.2),
    ("lm", 16, 8e-4, 0.1),
    ("minimax", 0, 4e-4, 0.2),
    ("lm", 8, 3e-4, 0.05),
    ("minimax", 0, 3e-4, 0.1),
)
#: Most shots of a single round: a stalled round hands over to the next grid.
ROUND_SHOTS = 3750
#: Raised-cosine fade of the change at each span edge, s (as the learning methods' taper),
#: so that the change enters and leaves without a step (safety check 5).
TAPER_S = 1e-3

#: One shot as the searches read it: the velocity error per sample (m/s), the weight of
#: each sample in the objective (in [0, 1]; the samples above 0.5 are the minimax's
#: constraints) and the e_max the search minimises (inf when the specimen was never loaded).
Shot = tuple[np.ndarray, np.ndarray, float]


def force_weight(force_N: np.ndarray) -> np.ndarray:
    """Eq. 35's samples as a smooth weight: a sigmoid of the force around 1 kN."""
    return 1.0 / (1.0 + np.exp(-(np.asarray(force_N) - 1000.0) / 100.0))


def _spline_basis(time_s: np.ndarray, start_s: float, end_s: float, spacing_s: float) -> np.ndarray:
    """Cubic B-splines on knots ``spacing_s`` apart, one row per spline, zero outside."""
    inner = np.arange(start_s, end_s + 1e-12, spacing_s)
    knots = np.r_[[inner[0]] * 3, inner, [inner[-1]] * 3]
    n = knots.size - 4
    inside = (time_s >= start_s) & (time_s <= end_s)
    basis = np.zeros((n, time_s.size))
    for j in range(n):
        coefficients = np.zeros(n)
        coefficients[j] = 1.0
        basis[j, inside] = BSpline(knots, coefficients, 3)(time_s[inside])
    # The two outermost splines at each end stay zero: the correction fades in smoothly.
    return basis[2:-2]


def _basis(time_s: np.ndarray, start_s: float, end_s: float) -> np.ndarray:
    """:func:`_spline_basis` on ``KNOT_SPACING_S`` knots (kept for importers)."""
    return _spline_basis(time_s, start_s, end_s, KNOT_SPACING_S)


def _make_safe(drive_V: np.ndarray, full_scale_V: float, step_V: float) -> np.ndarray:
    """±full scale, then a forward and a backward slew limiter (as ``clip_drive`` does)."""
    drive = np.clip(np.asarray(drive_V, dtype=np.float64), -full_scale_V, full_scale_V)
    if np.max(np.abs(np.diff(drive))) <= step_V:
        return drive
    for i in range(1, drive.size):
        drive[i] = min(max(drive[i], drive[i - 1] - step_V), drive[i - 1] + step_V)
    for i in range(drive.size - 2, -1, -1):
        drive[i] = min(max(drive[i], drive[i + 1] - step_V), drive[i + 1] + step_V)
    return drive


def _levenberg_marquardt(
    shoot: Callable[[np.ndarray], Shot],
    start_V: np.ndarray,
    basis: np.ndarray,
    power: int,
    fd_step_V: float,
    e_initial: float,
    exhausted: Callable[[], bool],
) -> tuple[np.ndarray, float]:
    """LM on ``Σ w_i (e_i/e_0)^power`` (``w`` from the shot); returns the best drive seen."""

    def residual(x: np.ndarray) -> tuple[np.ndarray, float]:
        error, weight, e_max = shoot(start_V + x @ basis)
        if not np.isfinite(e_max):  # never loaded: a residual no step is kept for
            return np.full(weight.size, 1e6), e_max
        return np.sqrt(weight) * (np.abs(error) / e_initial) ** (power / 2), e_max

    x = np.zeros(basis.shape[0])
    r, best = residual(x)
    best_x, cost, damping = x, r @ r, 1e-2
    while not exhausted() and damping < 1e3:
        jacobian = np.empty((r.size, x.size))
        for j in range(x.size):
            probe = x.copy()
            probe[j] += fd_step_V
            jacobian[:, j] = (residual(probe)[0] - r) / fd_step_V
        gradient, hessian = jacobian.T @ r, jacobian.T @ jacobian
        scale = np.trace(hessian) / x.size + 1e-12
        for _ in range(8):
            step = np.linalg.solve(hessian + damping * scale * np.eye(x.size), -gradient)
            trial, e_max = residual(x + step)
            if trial @ trial < cost:
                x, r, cost = x + step, trial, trial @ trial
                if e_max < best:
                    best, best_x = e_max, x.copy()
                damping = max(damping / 3.0, 1e-4)
                break
            damping *= 4.0
    return start_V + best_x @ basis, best


def _minimax(
    shoot: Callable[[np.ndarray], Shot],
    start_V: np.ndarray,
    basis: np.ndarray,
    fd_step_V: float,
    limits: tuple[float, float],
    exhausted: Callable[[], bool],
) -> tuple[np.ndarray, float]:
    """Trust-region sequential LP on eq. 35's maximum, with the drive limits as constraints.

    ``limits`` is (full scale V, largest step between samples V). A step is kept when the
    measured e_max falls; after a refused step the samples the trial counted (weight above
    0.5) are added to the constraints (the counted set moves with the fracture instant) and
    Δ shrinks.
    """
    full_scale, step_limit = limits
    n = basis.shape[0]
    columns = np.flatnonzero(np.any(basis != 0, axis=0))
    lo, hi = max(int(columns[0]) - 1, 0), min(int(columns[-1]) + 1, basis.shape[1] - 1)
    local = basis[:, lo : hi + 1].T  # drive samples the correction can change
    slew = np.diff(local, axis=0)
    zeros = np.zeros((local.shape[0], 1))
    x = np.zeros(n)
    error, weight, e_max = shoot(start_V)
    best, best_x, delta = e_max, x, 0.3
    while not exhausted() and delta > 1e-3:
        jacobian = np.empty((error.size, n))
        for j in range(n):
            probe = x.copy()
            probe[j] += fd_step_V
            jacobian[:, j] = (shoot(start_V + probe @ basis)[0] - error) / fd_step_V
        active = weight > 0.5
        while not exhausted() and delta > 1e-3:
            rows, r = jacobian[active], error[active]
            current = (start_V + x @ basis)[lo : hi + 1]
            step_now = np.diff(current)
            room = np.maximum(step_limit, np.abs(step_now))  # never worse than now
            ones = np.ones((rows.shape[0], 1))
            a_ub = np.vstack(
                [
                    np.hstack([rows, -ones]),
                    np.hstack([-rows, -ones]),
                    np.hstack([local, zeros]),
                    np.hstack([-local, zeros]),
                    np.hstack([slew, zeros[1:]]),
                    np.hstack([-slew, zeros[1:]]),
                ]
            )
            b_ub = np.concatenate(
                [
                    -r,
                    r,
                    full_scale - current,
                    full_scale + current,
                    room - step_now,
                    room + step_now,
                ]
            )
            solution = linprog(
                np.r_[np.zeros(n), 1.0],
                A_ub=a_ub,
                b_ub=b_ub,
                bounds=[(-delta, delta)] * n + [(0.0, None)],
                method="highs",
            )
            if solution.status != 0:
                delta /= 2.0
                continue
            d, predicted = solution.x[:n], solution.x[n]
            trial_error, trial_weight, trial_max = shoot(start_V + (x + d) @ basis)
            if trial_max < e_max:
                ratio = (e_max - trial_max) / max(e_max - predicted, 1e-12)
                x, error, weight, e_max = x + d, trial_error, trial_weight, trial_max
                if e_max < best:
                    best, best_x = e_max, x.copy()
                delta = min(2.0 * delta, 5.0) if ratio > 0.75 else delta
                delta = delta / 2.0 if ratio < 0.25 else delta
                break
            active |= trial_weight > 0.5
            delta /= 4.0
    return start_V + best_x @ basis, best


def direct_search(
    shoot: Callable[[np.ndarray], Shot],
    safe: Callable[[np.ndarray], np.ndarray],
    shots: Callable[[], int],
    time_s: np.ndarray,
    start_V: np.ndarray,
    span: tuple[float, float],
    e_initial: float,
    limits: tuple[float, float],
    budget: int,
    *,
    round_shots: int = ROUND_SHOTS,
    seed: int = 0,
) -> tuple[np.ndarray, float]:
    """The rounds of the module docstring from ``start_V`` until ``budget`` shots are spent.

    Parameters
    ----------
    shoot
        Plays a drive and returns its :data:`Shot`; every call is one shot.
    safe
        The drive made safe (what ``shoot`` plays), for the drive returned.
    shots
        Shots spent so far (by ``shoot``).
    time_s
        The drive's time axis, s.
    start_V, span, e_initial
        First drive, span of the spline correction (s), and the initial run's e_max (the
        scale of the LM objective).
    limits
        (full scale V, largest step between samples V) of the minimax's constraints.
    round_shots
        Most shots of one round: a fixed count, so a shorter budget is a prefix of a
        longer one.
    seed
        Seed of the knot shifts after the first pass over the grids.

    Returns
    -------
    (drive_V, e_max)
        The safe drive of the lowest e_max of a round's best, and that e_max.
    """
    best_V = safe(np.asarray(start_V, dtype=np.float64))
    best = shoot(best_V)[2]
    rng = np.random.default_rng(seed)
    round_index = 0
    while shots() < budget:
        method, power, spacing, fd_step = ROUNDS[round_index % len(ROUNDS)]
        # After one pass over the grids, shift the knots so a stalled search sees new ones.
        offset = 0.0 if round_index < len(ROUNDS) else rng.uniform(0.0, spacing)
        basis = _spline_basis(time_s, span[0] + offset, span[1], spacing)
        round_end = min(shots() + round_shots, budget)

        def exhausted(end: int = round_end) -> bool:
            return shots() >= end

        if method == "lm":
            drive, e_max = _levenberg_marquardt(
                shoot, best_V, basis, power, fd_step, e_initial, exhausted
            )
        else:
            drive, e_max = _minimax(shoot, best_V, basis, fd_step, limits, exhausted)
        if e_max < best:
            best, best_V = e_max, safe(drive)
        round_index += 1
    return best_V, best


def _search(case_index: int, model) -> tuple[float, float, float, int, DriveSignal, object]:
    """Best e_max (%), linear c₁ = 1 e_max (%), initial e_max, shots, drive, specimen."""
    velocity, force = TABLE1_CASES[case_index]
    vm = VirtualMachine.default()
    table = run_table1(
        Table1Config(methods=("linear_c1_1",), cases=(TABLE1_CASES[case_index],)), model=model
    )
    runs = table.runs["linear_c1_1"][0]
    e_initial, e_linear = runs[0].e_max, runs[-1].e_max
    start_drive = runs[0].drive
    specimen = table1_specimen(force, slack_for_hit_time(vm, runs[0].drive, 0.042))
    seed = 10_000 + 100 * case_index
    time_s = start_drive.time_s
    hit = runs[0].record.time_s[np.argmax(runs[0].record.force_N > 1000.0)]
    span = (hit - SPAN_S[0], hit + SPAN_S[1])
    # The operator's datasheet gives the full scale; the slew limit is the tool's default.
    limits = default_limits(load_reference_machine().drive_full_scale)
    step_V = limits.max_slew_V_s * start_drive.dt_s * (1.0 - 1e-9)
    shots = 0

    taper = edge_taper(time_s, span, TAPER_S)
    initial_V = start_drive.drive_V

    def safe(drive_V: np.ndarray) -> np.ndarray:
        return _make_safe(initial_V + taper * (drive_V - initial_V), limits.amplitude_V, step_V)

    def shoot(drive_V: np.ndarray) -> Shot:
        nonlocal shots
        shots += 1
        record = specimen_test(vm, DriveSignal(time_s, safe(drive_V)), specimen, seed=seed)
        measured = record_velocity(record)
        error = measured - velocity
        loaded = record.force_N > 1000.0
        # A drive that never loads the specimen has no eq. 35 samples: it counts as worst.
        e_max = float(np.abs(error[loaded]).max()) if np.any(loaded) else np.inf
        return error, force_weight(record.force_N), e_max

    best_V, best = direct_search(
        shoot,
        safe,
        lambda: shots,
        time_s,
        start_drive.drive_V,
        span,
        e_initial,
        (limits.amplitude_V, step_V),
        SHOT_BUDGET,
        seed=case_index,
    )
    best_drive = DriveSignal(time_s, best_V)
    # The start is the initial drive, so the search span is the profiling window.
    window = span
    safety = check_drive(best_drive, start_drive, window, limits)
    best_drive.metadata["safety"] = safety.summary()
    best_drive.metadata["safety_window_s"] = f"{window[0]:.4f}..{window[1]:.4f}"
    return (
        100.0 * best / e_initial,
        100.0 * e_linear / e_initial,
        e_initial,
        shots,
        best_drive,
        specimen,
    )


def _under_scatter(
    drive: DriveSignal, specimen, velocity: float, e_initial: float, variation
) -> np.ndarray:
    """e_max (% of the nominal initial run) of one drive played on scattered tests."""
    vm = VirtualMachine.default()
    out = []
    for seed in range(SCATTER_SHOTS):
        record = specimen_test(vm, drive, specimen, seed=5000 + seed, variation=variation)
        measured = record_velocity(record)
        out.append(np.abs(measured - velocity)[record.force_N > 1000.0].max())
    return 100.0 * np.asarray(out) / e_initial


def scatter_sets():
    """The benchmark's full variation and three sources alone.

    The second has no elongation or start-position scatter: strength, run-up timing and
    grip tolerance only.
    """
    from hrt_gui.experiments.beyond import variation_scenario
    from hrt_gui.machine.variation import Variation

    full = variation_scenario()
    three_sources = Variation(
        strength_scatter=full.strength_scatter,
        elongation_scatter=0.0,
        runup_jitter_s=full.runup_jitter_s,
        grip_tolerance_m=full.grip_tolerance_m,
        start_position_tolerance_m=0.0,
    )
    return full, three_sources


def bench_feedforward_bound() -> list[Result]:
    """Best e_max found by direct search per Table 1 case, beside linear c₁ = 1."""
    model = identified_model(seed=0)
    benchmark_variation, three_sources = scatter_sets()
    results = []
    for case_index, (velocity, force) in enumerate(TABLE1_CASES):
        best, linear, e_initial, shots, drive, specimen = _search(case_index, model)
        scattered = _under_scatter(drive, specimen, velocity, e_initial, benchmark_variation)
        sources_only = _under_scatter(drive, specimen, velocity, e_initial, three_sources)
        results.append(
            Result(
                f"limits: best feed-forward e_max, {velocity:g} m/s {force / 1e3:g} kN",
                best,
                "%",
                "linear c1=1 after 3 iterations",
                linear,
                "<= 25 % of initial (the paper's iterated level)",
                best <= 25.0,
                note=f"{shots} shots on the same specimen; initial e_max {e_initial:.2f} m/s;"
                " an upper bound on what any drive reaches; check_drive against the initial"
                f" drive in {drive.metadata['safety_window_s']} s: {drive.metadata['safety']}",
            )
        )
        results.append(
            Result(
                f"limits: that drive under scatter, {velocity:g} m/s {force / 1e3:g} kN",
                float(np.median(scattered)),
                "%",
                goal="<= 15 % (with variation)",
                met=bool(np.max(scattered) <= 15.0),
                note=f"median of {SCATTER_SHOTS} scattered tests (the benchmark's variation:"
                f" {benchmark_variation.describe()}), max {np.max(scattered):.0f} %; strength,"
                f" run-up and grip scatter only: median {np.median(sources_only):.0f} %,"
                f" max {np.max(sources_only):.0f} %",
            )
        )
    return results


BENCHMARKS = [bench_feedforward_bound]
