"""Benchmark of identification: the five steps of Section 4.3 on the standard set.

The records are the virtual machine's standard identification set (16 calibration runs,
one shut-valve test, three square waves, four specimen tests, 10 kHz), simulated once
outside the timing. Timed: ``identify`` from the datasheet, every step, as ``hrt
identify`` runs it (without reading files). Goal: under 2 s.

Baseline (comparable work with independent library calls): a least-squares fit of the
same three square-wave records with the valve and actuator simulated by
``scipy.signal.lsim`` (continuous-time, 4th order, the same three parameters ω₁, ζ₁,
ζ₂₁ with the delay held), as one would write it without this package.
"""

from __future__ import annotations

import time

import numpy as np
from scipy import optimize, signal

from benchmarks.common import Result, best_time
from hrt_gui.identification import (
    fit_c1,
    fit_calibration,
    fit_shut_valve,
    fit_square_wave,
    identify,
    initial_model,
)
from hrt_gui.identification._records import measured_velocity
from hrt_gui.identification.square_wave import square_wave_window
from hrt_gui.model.parameters import load_reference_machine

SPECIMEN_VELOCITIES = [2.5, 2.5, 5.0, 5.0]


def _records() -> dict:
    from hrt_gui.machine import VirtualMachine
    from hrt_gui.machine.procedures import standard_identification_set

    return standard_identification_set(VirtualMachine.default(), seed=0)


def _lsim_baseline(records: list, model) -> None:
    """Fit ω₁, ζ₁, ζ₂₁ of valve × actuator with scipy.signal.lsim per evaluation."""
    prepared = []
    for rec in records:
        section = square_wave_window(rec.drive_V, "baseline")
        v = measured_velocity(rec)
        u = np.asarray(model.calibration.velocity(rec.drive_V))  # steady-state velocity demand
        speed = 0.5 * float(
            model.calibration.velocity(section.low_V) + model.calibration.velocity(section.high_V)
        )
        prepared.append((rec.time_s, u, v, slice(section.start, section.stop), speed))

    def residuals(x: np.ndarray) -> np.ndarray:
        omega1, zeta1, zeta21 = x
        out = []
        for t, u, v, window, speed in prepared:
            z2 = zeta21 * speed + model.zeta20
            w2 = model.omega2
            den = np.polymul([1.0, 2 * zeta1 * omega1, omega1**2], [1.0, 2 * z2 * w2, w2**2])
            system = signal.lti([omega1**2 * w2**2], den)
            _, y, _ = signal.lsim(system, np.roll(u, round(model.delay / (t[1] - t[0]))), t)
            out.append((y - v)[window])
        return np.concatenate(out)

    optimize.least_squares(
        residuals,
        [model.omega1, model.zeta1, model.zeta21],
        x_scale=[100.0, 0.1, 0.01],
        diff_step=1e-4,
        max_nfev=60,
    )


def bench_identification() -> list[Result]:
    """Full identification of the standard set, and each step on its own."""
    records = _records()
    machine = load_reference_machine()

    def full() -> object:
        return identify(
            machine,
            records["calibration"],
            records["shut_valve"][0],
            records["square_wave"],
            records["specimen"],
            specimen_velocities_m_s=SPECIMEN_VELOCITIES,
        )

    result = full()  # warm-up: imports, filter designs
    seconds = best_time(full, repeat=3)
    model = result.model
    start = time.perf_counter()
    _lsim_baseline(records["square_wave"], model)
    baseline = time.perf_counter() - start
    out = [
        Result(
            "identification: full standard set (Section 4.3, steps 1-5)",
            seconds,
            "s",
            "scipy lsim + least_squares, square waves only",
            baseline,
            goal="< 2 s",
            met=seconds < 2.0,
        )
    ]
    step_model = initial_model(machine).with_updates(calibration=model.calibration)
    steps = {
        "calibration (16 runs)": lambda: fit_calibration(records["calibration"]),
        "shut valve": lambda: fit_shut_valve(records["shut_valve"][0], step_model),
        "square waves (3)": lambda: fit_square_wave(
            records["square_wave"], step_model.with_updates(omega2=model.omega2)
        ),
        "specimen c1, mass auto (4)": lambda: fit_c1(
            records["specimen"], model, SPECIMEN_VELOCITIES
        ),
    }
    for name, func in steps.items():
        out.append(Result(f"identification step: {name}", best_time(func, repeat=3), "s"))
    return out


BENCHMARKS = [bench_identification]
