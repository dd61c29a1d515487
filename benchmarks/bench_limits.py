"""How far can any feed-forward drive go on the virtual machine? A bound for issues 5 and 8.

The learning methods (issues 5 and 8) must improve a drive from one destroyed specimen
to the next with a model identified from records. This benchmark asks a different
question: with *unlimited* shots on the *same* specimen, what e_max (eq. 35) does the
best drive found reach? If even that misses a goal, the goal is beyond what a
feed-forward drive can do on this plant (valve delay, slew rate, the force's rise and
its sudden release at fracture), whatever the learning method.

The search treats the virtual machine as a black box, exactly like shooting a real
machine: it plays a drive, reads the record (velocity from the LVDT as everywhere, force
from the load cell) and never looks at the simulator's parameters. It starts from the
best of the four shots of linear c₁ = 1 (issue 5's method, default settings, the model
identified from simulated records) and runs a Levenberg–Marquardt search on a cubic
B-spline correction (0.4 ms knots from 12 ms before to 12 ms after the hit) minimising
``Σ w_i (e_i/e_0)^8`` (a smooth stand-in for the maximum; ``w`` a sigmoid of the force
around 1 kN, so the eq. 35 samples count), with a finite-difference Jacobian of 0.05 V
(smaller steps vanish in the valve's hysteresis). Each case takes a few thousand shots
(``SHOT_BUDGET_S`` of simulation). The result is an *upper* bound on the best reachable
e_max: a better search could find lower, never a real learning method with 3 shots.

Baseline: linear c₁ = 1 after three iterations, measured in the same run.

Second figure per case: that best drive played on tests *with* scatter (the variation
of ``hrt bench table1 --beyond --variation``, and the issue's three sources alone:
strength, run-up timing, grip). A fixed drive cannot know the next specimen, so this is
what even the nominally best drive gives when the specimen changes under it.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.interpolate import BSpline

from benchmarks.common import Result
from hrt_gui.learning.alignment import record_velocity
from hrt_gui.learning.table1 import Table1Config, identified_model, run_table1
from hrt_gui.machine import VirtualMachine
from hrt_gui.machine.procedures import (
    TABLE1_CASES,
    slack_for_hit_time,
    specimen_test,
    table1_specimen,
)
from hrt_gui.record import DriveSignal

#: Shots of the best drive on scattered tests (variation bound).
SCATTER_SHOTS = 12
#: Simulation time spent searching per case, s.
SHOT_BUDGET_S = 40.0
KNOT_SPACING_S = 4e-4
FD_STEP_V = 0.05
POWER = 8


def _basis(time_s: np.ndarray, start_s: float, end_s: float) -> np.ndarray:
    inner = np.arange(start_s, end_s + 1e-12, KNOT_SPACING_S)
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


def _search(case_index: int, model) -> tuple[float, float, float, int, DriveSignal, object]:
    velocity, force = TABLE1_CASES[case_index]
    vm = VirtualMachine.default()
    table = run_table1(
        Table1Config(methods=("linear_c1_1",), cases=(TABLE1_CASES[case_index],)), model=model
    )
    runs = table.runs["linear_c1_1"][0]
    e_initial, e_linear = runs[0].e_max, runs[-1].e_max
    start_drive = min(runs, key=lambda run: run.e_max).drive
    specimen = table1_specimen(force, slack_for_hit_time(vm, runs[0].drive, 0.042))
    seed = 10_000 + 100 * case_index
    time_s = start_drive.time_s
    hit = runs[0].record.time_s[np.argmax(runs[0].record.force_N > 1000.0)]
    basis = _basis(time_s, hit - 0.012, hit + 0.012)
    shots = 0

    def shoot(x: np.ndarray) -> tuple[np.ndarray, float]:
        nonlocal shots
        shots += 1
        drive = np.clip(start_drive.drive_V + x @ basis, -10.0, 10.0)
        record = specimen_test(vm, DriveSignal(time_s, drive), specimen, seed=seed)
        measured, _ = record_velocity(record)
        error = np.abs(measured - velocity) / e_initial
        weight = 1.0 / (1.0 + np.exp(-(record.force_N - 1000.0) / 100.0))
        e_max = float(error[record.force_N > 1000.0].max())
        return np.sqrt(weight) * error ** (POWER / 2), e_max

    x = np.zeros(basis.shape[0])
    residual, best = shoot(x)
    best_x = x
    cost = residual @ residual
    damping = 1e-2
    began = time.perf_counter()
    while time.perf_counter() - began < SHOT_BUDGET_S and damping < 1e3:
        jacobian = np.empty((residual.size, x.size))
        for j in range(x.size):
            probe = x.copy()
            probe[j] += FD_STEP_V
            jacobian[:, j] = (shoot(probe)[0] - residual) / FD_STEP_V
        gradient, hessian = jacobian.T @ residual, jacobian.T @ jacobian
        scale = np.trace(hessian) / x.size + 1e-12
        for _ in range(8):
            step = np.linalg.solve(hessian + damping * scale * np.eye(x.size), -gradient)
            trial, e_max = shoot(x + step)
            if trial @ trial < cost:
                x, residual, cost = x + step, trial, trial @ trial
                if e_max < best:
                    best, best_x = e_max, x.copy()
                damping = max(damping / 3.0, 1e-4)
                break
            damping *= 4.0
    best_drive = DriveSignal(time_s, np.clip(start_drive.drive_V + best_x @ basis, -10.0, 10.0))
    return 100.0 * best, 100.0 * e_linear / e_initial, e_initial, shots, best_drive, specimen


def _under_scatter(
    drive: DriveSignal, specimen, velocity: float, e_initial: float, variation
) -> np.ndarray:
    """e_max (% of the nominal initial run) of one drive played on scattered tests."""
    vm = VirtualMachine.default()
    out = []
    for seed in range(SCATTER_SHOTS):
        record = specimen_test(vm, drive, specimen, seed=5000 + seed, variation=variation)
        measured, _ = record_velocity(record)
        out.append(np.abs(measured - velocity)[record.force_N > 1000.0].max())
    return 100.0 * np.asarray(out) / e_initial


def bench_feedforward_bound() -> list[Result]:
    """Best e_max found by direct search per Table 1 case, beside linear c₁ = 1."""
    from hrt_gui.learning.table1_beyond import variation_scenario
    from hrt_gui.machine.variation import Variation

    model = identified_model(seed=0)
    benchmark_variation = variation_scenario()
    # The issue's three scatter sources alone (no elongation or start-position scatter).
    issue_variation = Variation(
        strength_scatter=benchmark_variation.strength_scatter,
        elongation_scatter=0.0,
        runup_jitter_s=benchmark_variation.runup_jitter_s,
        grip_tolerance_m=benchmark_variation.grip_tolerance_m,
        start_position_tolerance_m=0.0,
    )
    results = []
    for case_index, (velocity, force) in enumerate(TABLE1_CASES):
        best, linear, e_initial, shots, drive, specimen = _search(case_index, model)
        scattered = _under_scatter(drive, specimen, velocity, e_initial, benchmark_variation)
        issue_only = _under_scatter(drive, specimen, velocity, e_initial, issue_variation)
        results.append(
            Result(
                f"limits: best feed-forward e_max, {velocity:g} m/s {force / 1e3:g} kN",
                best,
                "%",
                "linear c1=1 after 3 iterations",
                linear,
                "<= 25 % of initial (issue 5)",
                best <= 25.0,
                note=f"{shots} shots on the same specimen; initial e_max {e_initial:.2f} m/s;"
                " an upper bound on what any drive reaches",
            )
        )
        results.append(
            Result(
                f"limits: that drive under scatter, {velocity:g} m/s {force / 1e3:g} kN",
                float(np.median(scattered)),
                "%",
                goal="<= 15 % (issue 8, with variation)",
                met=bool(np.max(scattered) <= 15.0),
                note=f"median of {SCATTER_SHOTS} scattered tests (the benchmark's variation:"
                f" {benchmark_variation.describe()}), max {np.max(scattered):.0f} %; strength,"
                f" run-up and grip scatter only: median {np.median(issue_only):.0f} %,"
                f" max {np.max(issue_only):.0f} %",
            )
        )
    return results


BENCHMARKS = [bench_feedforward_bound]
