"""Benchmarks of learning control: one complete iteration, as ``hrt iterate`` runs it.

"One iteration" here is everything between reading the record and having a checked
drive: aligning the record onto the drive's grid (velocity from the LVDT by a zero-phase
4th-order Butterworth, resampling), finding the window, the method itself, the edge
taper and the five safety checks.

* linear, 100k samples (10 s at 10 kHz, the test in the middle), goal ≤ 10 ms. Filter
  passes: the velocity filter is one ``sosfiltfilt`` (two passes of a two-section SOS)
  over the region around the test only (window ± 30 ms + 10 ms settling, ~1000 samples);
  the method's own filter ``L`` (eq. 28) is two ``lfilter`` passes, forward and backward,
  over the profiling window and its decaying tails; the FIR inverses A⁻¹ and V⁻¹
  (eq. 26–27) are slice arithmetic. Over all 100k samples run only O(n) numpy passes:
  the force threshold, the copy of the drive and the five safety checks.
  Baseline: one ``scipy.signal.lfilter`` pass of the second-order actuator model over the
  same 100k samples.
* nonlinear, a typical test (75 ms at 10 kHz), goal ≤ 100 ms; also on the 100k record.
  Baseline: the same linear iteration.
"""

from __future__ import annotations

import numpy as np

from benchmarks.common import Result, best_time, lfilter_pass_s, ms_result
from hrt_gui.learning import IterationSettings, constant_drive, iterate
from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.linear import calibration_gain
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import Record

RATE_HZ = 10_000.0
TARGET_M_S = 2.5


def _model() -> PlantModel:
    machine = load_reference_machine()
    return PlantModel(
        omega1=machine.omega1,
        zeta1=machine.zeta1,
        delay=machine.delay,
        omega2=1300.0,
        zeta20=0.05,
        zeta21=0.07,
        c1=0.5,
        calibration=CalibrationTable.linear(calibration_gain(machine), machine.drive_full_scale),
        machine=machine,
    )


def _case(n_samples: int, impact_s: float) -> tuple[PlantModel, object, Record]:
    """A drive and a synthetic record: 2.5 m/s, a 4 ms, 80 kN test with a velocity dip."""
    model = _model()
    drive = constant_drive(model, TARGET_M_S, n_samples / RATE_HZ, RATE_HZ)
    t = drive.time_s
    loaded = (t >= impact_s) & (t <= impact_s + 0.004)
    phase = np.clip((t - impact_s) / 0.004, 0.0, 1.0)
    velocity = TARGET_M_S - np.where(loaded, 1.5 * np.sin(np.pi * phase), 0.0)
    position = -0.19 + np.cumsum(velocity) / RATE_HZ
    position += 2e-6 * np.random.default_rng(0).standard_normal(t.size)
    force = np.where(loaded, 80e3 * np.sin(np.pi * phase) ** 0.3, 0.0)
    return model, drive, Record(t, drive.drive_V, position, force)


def bench_linear_100k() -> list[Result]:
    model, drive, record = _case(100_000, 5.0)
    settings = IterationSettings(c1=1.0)
    result = iterate("linear", model, drive, record, TARGET_M_S, settings)
    assert result.safety.ok, result.safety.summary()
    seconds = best_time(
        lambda: iterate("linear", model, drive, record, TARGET_M_S, settings), repeat=20
    )
    baseline = lfilter_pass_s(
        model.omega2, model.zeta2(TARGET_M_S), 1.0 / RATE_HZ, record.position_m
    )
    return [
        ms_result(
            "linear iteration, 100k samples (align + method + checks)",
            seconds,
            baseline_name="one lfilter pass, 100k",
            baseline_s=baseline,
            goal="<= 10 ms",
            met=seconds <= 0.010,
            note="lfilter x2 (L, window+tails) + sosfiltfilt x2 (test region: the 300 Hz"
            " velocity of the method, the 500 Hz one of its metrics)",
        )
    ]


def bench_nonlinear() -> list[Result]:
    out = []
    for n, impact, label in ((750, 0.042, "75 ms at 10 kHz"), (100_000, 5.0, "100k samples")):
        case = _case(n, impact)
        iterate("nonlinear", *case, TARGET_M_S)  # compile the JIT first
        seconds = best_time(lambda case=case: iterate("nonlinear", *case, TARGET_M_S), repeat=10)
        linear = best_time(lambda case=case: iterate("linear", *case, TARGET_M_S), repeat=10)
        out.append(
            ms_result(
                f"nonlinear iteration, {label}",
                seconds,
                baseline_name="linear iteration, same record",
                baseline_s=linear,
                goal="<= 100 ms",
                met=seconds <= 0.100,
            )
        )
    return out


BENCHMARKS = [bench_linear_100k, bench_nonlinear]
