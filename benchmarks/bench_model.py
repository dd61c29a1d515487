"""Benchmarks of the core model: forward nonlinear model, linear inverse chain, nonlinear inverse.

Each figure is printed beside a baseline measured in the same run:

* forward model, a 70 ms test logged at 10 kHz, against ``solve_ivp(LSODA, rtol=1e-6)``
  on the same right-hand side, at matched accuracy (both measured against a tight
  ``solve_ivp(Radau, rtol=1e-10)`` reference). The LSODA baseline is given the
  numba-compiled right-hand side (the conservative, fastest baseline); the note also
  gives it with the same function uncompiled;
* the linear inverse chain (eq. 26–28) on a 100k-sample record against one
  ``scipy.signal.lfilter`` pass of the second-order actuator model over the same record,
  for a typical 15 ms profiling window and for a window spanning the whole record;
* the nonlinear inverse (eq. 32–34) including the smoothing of its inputs, on typical
  records (70 ms at 10 kHz, 100 ms at 100 kHz) against the goal of 100 ms, and on a long
  one (1 s at 100 kHz) for scale.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate

from benchmarks.common import Result, best_time, lfilter_pass_s, ms_result
from hrt_gui.model import nonlinear
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.inverse import linear_inverse_correction
from hrt_gui.model.linear import (
    actuator_omega2,
    actuator_zeta20,
    actuator_zeta21,
    calibration_gain,
)
from hrt_gui.model.nonlinear_inverse import demand_motion, inverse_for_motion, measured_force
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.model.plant_model import PlantModel

TS = 1e-4
START_M = -0.19
LSODA = "solve_ivp LSODA rtol 1e-6 (compiled rhs)"


def _forward_case():
    machine = load_reference_machine()
    t = np.arange(701) * TS  # 70 ms at 10 kHz
    drive = np.where(t > 2e-3, 2.5, 0.0)
    force = np.interp(t, [0, 43e-3, 44e-3, 46.6e-3, 46.7e-3, 1.0], [0, 0, 50e3, 50e3, 0, 0])
    return machine, t, drive, force


def _max_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)))


def bench_forward_model() -> list[Result]:
    """Forward nonlinear model vs solve_ivp LSODA rtol 1e-6 at matched accuracy."""
    machine, t, drive, force = _forward_case()
    y0 = nonlinear.initial_state(machine, drive[0], force[0], START_M)
    rhs = nonlinear.make_rhs(machine, drive, force, TS)
    span = (0.0, t[-1])
    atol = [1e-2, 1e-2, 1e-11, 1e-9, 1e-11, 1e-8]
    reference = integrate.solve_ivp(
        rhs, span, y0, method="Radau", rtol=1e-10, atol=atol, t_eval=t
    ).y[3]

    def lsoda(f=rhs):
        return integrate.solve_ivp(f, span, y0, method="LSODA", rtol=1e-6, t_eval=t)

    lsoda_error = _max_error(lsoda().y[3], reference)
    lsoda_time = best_time(lsoda, repeat=5)

    # Plain-Python evaluation of the very same function, for the note.
    py_rhs_inner = getattr(nonlinear.rhs, "py_func", nonlinear.rhs)
    p = nonlinear.parameter_vector(machine)
    wn = drive / machine.drive_full_scale

    def py_rhs(tk, s):
        return np.array(py_rhs_inner(tk, *s, p, wn, force, TS, machine.delay))

    lsoda_py_time = best_time(lambda: lsoda(py_rhs), repeat=2)

    def run(step):
        return nonlinear.simulate_nonlinear(
            machine, drive, force, TS, initial_position_m=START_M, internal_step_s=step
        )

    # Largest step dividing T_s whose error is no worse than LSODA's (matched accuracy).
    chosen, chosen_error = None, None
    for step in (100e-6, 50e-6, 25e-6, 20e-6, 10e-6, 5e-6):
        error = _max_error(run(step).velocity_m_s, reference)
        if error <= lsoda_error:
            chosen, chosen_error = step, error
            break
    results = []
    if chosen is not None:
        rk4_time = best_time(lambda: run(chosen), repeat=20)
        results.append(
            ms_result(
                "forward model 70 ms @10 kHz (RK4, matched accuracy)",
                rk4_time,
                baseline_name=LSODA,
                baseline_s=lsoda_time,
                goal=">= 30x faster",
                met=lsoda_time / rk4_time >= 30.0,
                note=(
                    f"step {chosen * 1e6:.0f} us; max|dU| vs Radau 1e-10: RK4 {chosen_error:.2g},"
                    f" LSODA {lsoda_error:.2g} m/s; LSODA with the uncompiled rhs"
                    f" {lsoda_py_time * 1e3:.0f} ms"
                ),
            )
        )

    # The runner-up of the integrator choice (see hrt_gui/model/nonlinear.py).
    def euler():
        return nonlinear.simulate_nonlinear(
            machine,
            drive,
            force,
            TS,
            initial_position_m=START_M,
            internal_step_s=10e-6,
            method="semi-implicit-euler",
        )

    euler_error = _max_error(euler().velocity_m_s, reference)
    results.append(
        ms_result(
            "forward model 70 ms @10 kHz (semi-implicit Euler, 10 us)",
            best_time(euler, repeat=10),
            baseline_name=LSODA,
            baseline_s=lsoda_time,
            note=f"max|dU| vs Radau 1e-10: {euler_error:.2g} m/s (not matched: rejected)",
        )
    )
    default = run(None)
    default_time = best_time(lambda: run(None), repeat=20)
    results.append(
        ms_result(
            "forward model 70 ms @10 kHz (RK4, default 20 us step)",
            default_time,
            baseline_name=LSODA,
            baseline_s=lsoda_time,
            note=f"max|dU| vs Radau 1e-10: {_max_error(default.velocity_m_s, reference):.2g} m/s",
        )
    )
    return results


def _plant_model() -> PlantModel:
    machine = load_reference_machine()
    gain = calibration_gain(machine)
    drive = np.array([-10.0, -0.2, 0.0, 0.2, 10.0])
    table = CalibrationTable(drive, gain * np.array([-10.0, -0.1, 0.0, 0.1, 10.0]))
    return PlantModel(
        omega1=machine.omega1,
        zeta1=machine.zeta1,
        delay=machine.delay,
        omega2=actuator_omega2(machine),
        zeta20=max(actuator_zeta20(machine), 0.05),
        zeta21=actuator_zeta21(machine),
        c1=0.5,
        calibration=table,
        machine=machine,
    )


def bench_linear_inverse() -> list[Result]:
    """Linear inverse chain on 100k samples vs one scipy.signal.lfilter pass."""
    model = _plant_model()
    n = 100_000
    t = np.arange(n) * TS
    rng = np.random.default_rng(0)
    demand = np.full(n, 5.0)
    measured = 5.0 + 0.5 * np.sin(50 * t) + rng.normal(0, 0.01, n)
    force = np.clip(3e4 * np.sin(20 * t), 0, None)
    one_pass = lfilter_pass_s(model.omega2, model.zeta2(5.0), TS, measured, repeat=20)
    results = []
    windows = {
        "typical 15 ms window": (t > 5.0) & (t < 5.015),
        "whole-record window": np.ones(n, dtype=bool),
    }
    for label, window in windows.items():
        elapsed = best_time(
            lambda w=window: linear_inverse_correction(model, demand, measured, force, TS, 5.0, w),
            repeat=20,
        )
        results.append(
            ms_result(
                f"linear inverse chain, 100k samples, {label}",
                elapsed,
                baseline_name="1 lfilter pass",
                baseline_s=one_pass,
                goal="< 10 lfilter passes",
                met=elapsed < 10 * one_pass,
                note=f"= {elapsed / one_pass:.2f} lfilter passes",
            )
        )
    return results


def bench_nonlinear_inverse() -> list[Result]:
    """Nonlinear inverse (eq. 32–34) from demand motion and force, typical and long record."""
    machine = load_reference_machine()
    results = []
    cases = (
        ("70 ms @10 kHz", 1e-4, 0.07, True),
        ("100 ms @100 kHz", 1e-5, 0.1, True),
        ("1 s @100 kHz (stress, no goal)", 1e-5, 1.0, False),
    )
    for label, ts, duration, typical in cases:
        t = np.arange(round(duration / ts) + 1) * ts
        target = np.where(t > 0.005, 4.0, 0.0)
        force_raw = np.interp(t, [0, 0.043, 0.044, 0.0466, 0.0467, 10], [0, 0, 50e3, 50e3, 0, 0])

        def run(t=t, target=target, force_raw=force_raw, ts=ts):
            motion = demand_motion(target, ts, START_M, 150.0)
            force, force_rate = measured_force(force_raw, ts, 500.0)
            return inverse_for_motion(
                machine,
                t,
                motion,
                force,
                force_rate,
                omega1=machine.omega1,
                zeta1=machine.zeta1,
                delay=machine.delay,
            )

        run()
        elapsed = best_time(run, repeat=5)
        results.append(
            ms_result(
                f"nonlinear inverse incl. smoothing, {label}",
                elapsed,
                goal="<= 100 ms" if typical else None,
                met=elapsed <= 0.1 if typical else None,
                note=f"{t.size} samples",
            )
        )
    return results


BENCHMARKS = [bench_forward_model, bench_linear_inverse, bench_nonlinear_inverse]
