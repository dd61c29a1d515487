"""Virtual machine speed: one 70 ms specimen test at 10 kHz logging.

Goal: one test in at most 20 ms, and at least 30x faster than
``scipy.integrate.solve_ivp(method="LSODA")`` on the same right-hand side at matched
accuracy. "Matched accuracy": both are compared with a reference run of the fixed-step
integrator at a 20x smaller step; LSODA's tolerance is tightened (rtol 1e-3, 1e-4, ...)
until its RMS velocity error on the logged samples is no worse than the fixed-step run's,
and that LSODA run is timed. (RMS rather than max: at the fracture the force collapses
within 50 us, and the largest error of either integrator sits at that one instant.)
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from benchmarks.common import Result, best_time
from hrt_gui.machine import VirtualMachine
from hrt_gui.machine.plant import initial_state, rhs_vector
from hrt_gui.machine.procedures import slack_for_hit_time, table1_specimen
from hrt_gui.machine.truth import pack_machine

RATE_HZ = 10_000.0
DURATION_S = 0.07


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def _case() -> tuple[VirtualMachine, object, object]:
    vm = VirtualMachine.default()
    drive = vm.constant_drive(2.5, DURATION_S, RATE_HZ)
    specimen = table1_specimen(100e3, slack_for_hit_time(vm, drive))
    return vm, drive, specimen


def bench_run_and_lsoda() -> list[Result]:
    vm, drive, specimen = _case()
    vm.run(drive, specimen)  # compile / load the numba cache outside the timing
    ours_s = best_time(lambda: vm.run(drive, specimen, seed=1), repeat=7)
    truth = vm._truth
    fixed = vm.simulate(drive, specimen)
    reference = vm.simulate(drive, specimen, internal_step_s=truth.internal_step / 20)
    u_ref = reference.channels["velocity_m_s"]
    ours_error = _rms(fixed.channels["velocity_m_s"] - u_ref)

    pm = pack_machine(truth)
    ps = specimen.pack(truth.start_position)
    s0 = initial_state(pm, truth.start_position)
    values = np.ascontiguousarray(drive.drive_V)
    dt = drive.dt_s
    t_eval = fixed.time_s
    scale = np.maximum(np.abs(s0), 1e-3)
    scale[3:6] = np.array([1e5, 1e5, 1e-6])  # pressures (Pa), delivered volume (m^3)

    def lsoda(rtol: float):
        return solve_ivp(
            lambda t, s: rhs_vector(t, s, pm, ps, values, dt),
            (0.0, float(t_eval[-1])),
            s0,
            method="LSODA",
            t_eval=t_eval,
            rtol=rtol,
            atol=rtol * scale,
        )

    chosen = None
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
        start = time.perf_counter()
        sol = lsoda(rtol)
        elapsed = time.perf_counter() - start
        if not sol.success or sol.y.shape[1] != t_eval.size:
            continue
        error = _rms(sol.y[7] - u_ref)
        if error <= ours_error:
            chosen = (rtol, error, elapsed)
            break
    if chosen is None:
        note = "LSODA never reached the fixed-step accuracy (timed at rtol 1e-8)"
        chosen = (1e-8, error, elapsed)
    else:
        # Time the matched LSODA run once more and keep the faster of the two.
        start = time.perf_counter()
        lsoda(chosen[0])
        chosen = (chosen[0], chosen[1], min(chosen[2], time.perf_counter() - start))
        note = (
            f"rms velocity error vs 20x finer step: fixed-step {ours_error:.2e} m/s,"
            f" LSODA {chosen[1]:.2e} m/s at rtol {chosen[0]:g}"
        )
    lsoda_s = chosen[2]
    ours_ms, lsoda_ms = ours_s * 1e3, lsoda_s * 1e3
    return [
        Result(
            name="machine: one 70 ms specimen test at 10 kHz (run + sensors)",
            value=ours_ms,
            unit="ms",
            goal="<= 20 ms",
            met=ours_ms <= 20.0,
        ),
        Result(
            name="machine: fixed-step RK4 vs solve_ivp(LSODA), matched accuracy",
            value=ours_ms,
            unit="ms",
            baseline_name="solve_ivp LSODA",
            baseline_value=lsoda_ms,
            goal=">= 30x faster",
            met=lsoda_ms / ours_ms >= 30.0,
            note=note,
        ),
    ]


def bench_identification_set() -> list[Result]:
    vm = VirtualMachine.default()
    from hrt_gui.machine import standard_identification_set

    standard_identification_set(vm, 0)
    seconds = best_time(lambda: standard_identification_set(VirtualMachine.default(), 0), repeat=2)
    return [
        Result(
            name="machine: standard identification set (23 records, incl. calibration)",
            value=seconds * 1e3,
            unit="ms",
        )
    ]


BENCHMARKS = [bench_run_and_lsoda, bench_identification_set]
