"""Test procedures on the virtual machine: Section 4.3 identification steps, specimen tests.

Each procedure plays drives on a :class:`~hrt_gui.machine.virtual_machine.VirtualMachine`
and returns :class:`~hrt_gui.record.Record` objects, exactly what a real controller would
hand to the identification: constant-drive calibration runs without specimen in both
directions (step 2), the shut-valve test at mid stroke (step 3), square-wave drives around
several mean velocities (step 4), and specimen tests (step 5, and the learning-control
runs that play a given drive with a given specimen). Seeds make every set reproducible;
run ``i`` of a procedure uses ``seed + i``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.machine.specimens import ElasticPlasticSpecimen
from hrt_gui.machine.variation import Variation
from hrt_gui.machine.virtual_machine import DEFAULT_RATE_HZ, VirtualMachine
from hrt_gui.record import DriveSignal, Record
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report

#: The four cases of Table 1: (target velocity m/s, specimen breaking force N).
TABLE1_CASES: list[tuple[float, float]] = [(2.5, 50e3), (2.5, 100e3), (5.0, 50e3), (5.0, 100e3)]

#: Drives (V) of the default calibration runs, applied in both directions.
DEFAULT_CALIBRATION_DRIVES_V = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)
#: Mean velocities (m/s) of the default square-wave tests.
DEFAULT_SQUARE_WAVE_VELOCITIES_M_S = (1.0, 2.5, 5.0)
#: Time (s) at which the grips take the specimen in the default specimen tests: after the
#: run-up has settled, like the 43.2 ms of the paper's Figure 2.
DEFAULT_HIT_TIME_S = 0.042
#: Default specimen-test duration (s): impact at ~42 ms, fracture a few ms later, then
#: enough of the post-break motion to see the load-cell ringing decay.
DEFAULT_SPECIMEN_DURATION_S = 0.075
#: Travel (m) a calibration or square-wave run may use: from the start position to this
#: distance before the far bump stop.
_STOP_MARGIN_M = 0.02


def _usable_travel(vm: VirtualMachine) -> float:
    _, hi = vm.stroke_limits_m
    return hi - _STOP_MARGIN_M - vm.start_position_m


def _duration_for(vm: VirtualMachine, velocity_m_s: float, longest_s: float) -> float:
    """Run length (s) that keeps a run at ``velocity_m_s`` off the far bump stop."""
    # The run-up lags the drive by a few ms; 5 ms covers delay, valve and actuator.
    limit = _usable_travel(vm) / max(abs(velocity_m_s), 1e-3) + 0.005
    return float(min(longest_s, limit))


def calibration_runs(
    vm: VirtualMachine,
    drives_V: Sequence[float] | None = None,
    *,
    duration_s: float = 0.08,
    rate_Hz: float = DEFAULT_RATE_HZ,
    seed: int = 0,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> list[Record]:
    """Constant-drive runs without specimen (Section 4.3 step 2), both directions by default.

    Each drive is held from t = 0 for ``duration_s`` or until the piston would come near the
    far bump stop, whichever is shorter; positive drives start at the machine's start
    position, negative drives at its mirror image.

    Parameters
    ----------
    drives_V
        Drive levels (V); default ± :data:`DEFAULT_CALIBRATION_DRIVES_V`.
    """
    if drives_V is None:
        drives = [d for level in DEFAULT_CALIBRATION_DRIVES_V for d in (level, -level)]
    else:
        drives = [float(d) for d in drives_V]
    table = vm.calibration_table()
    records = []
    for i, level in enumerate(drives):
        check(cancel)
        if not math.isfinite(level) or level == 0.0:
            raise InputError(f"calibration drive must be finite and non-zero, got {level!r}")
        velocity = float(table.velocity(level))
        n = round(_duration_for(vm, velocity, duration_s) * rate_Hz) + 1
        drive = DriveSignal.uniform(np.full(n, level), rate_Hz)
        start = vm.start_position_m if level > 0 else -vm.start_position_m
        record = vm.run(drive, seed=seed + i, start_position_m=start)
        record.metadata.update({"procedure": "calibration", "drive_level_V": f"{level:.6g}"})
        records.append(record)
        report(progress, (i + 1) / len(drives), f"calibration run {i + 1}/{len(drives)}")
    return records


def shut_valve_test(
    vm: VirtualMachine,
    *,
    velocity_m_s: float = 1.0,
    shut_position_m: float = 0.0,
    start_position_m: float = -0.08,
    after_s: float = 0.04,
    rate_Hz: float = DEFAULT_RATE_HZ,
    seed: int = 0,
) -> Record:
    """Accelerate, then shut the valve (0 V) at mid stroke (Section 4.3 step 3).

    The controller watches the LVDT and switches the drive to 0 V at the sample where the
    position passes ``shut_position_m``; the piston then oscillates on the oil columns
    (ω₂, ζ₂₀). The shut time is stored in the metadata as ``shut_time_s``. A modest
    velocity keeps the pressure swing (≈ U·sqrt(k_oil·M)/A) clear of cavitation.
    """
    if not start_position_m < shut_position_m:
        raise InputError("the shut position must lie ahead of the start position")
    level = float(vm.calibration_table().drive(velocity_m_s))
    run_up = (shut_position_m - start_position_m) / velocity_m_s + 0.01
    n = round((run_up + after_s) * rate_Hz) + 1
    probe = vm.simulate(
        DriveSignal.uniform(np.full(n, level), rate_Hz), start_position_m=start_position_m
    )
    crossed = np.flatnonzero(probe.channels["position_m"] >= shut_position_m)
    if crossed.size == 0:
        raise InputError("the piston does not reach the shut position; raise the velocity")
    shut = int(crossed[0])
    values = np.full(shut + round(after_s * rate_Hz) + 1, level)
    values[shut:] = 0.0
    record = vm.run(
        DriveSignal.uniform(values, rate_Hz), seed=seed, start_position_m=start_position_m
    )
    record.metadata.update(
        {
            "procedure": "shut-valve",
            "shut_time_s": f"{shut / rate_Hz:.6g}",
            "shut_position_m": f"{shut_position_m:.6g}",
            "drive_level_V": f"{level:.6g}",
        }
    )
    return record


def square_wave_drive(
    vm: VirtualMachine,
    mean_velocity_m_s: float,
    *,
    amplitude_fraction: float = 0.2,
    frequency_Hz: float = 40.0,
    lead_in_s: float = 0.015,
    duration_s: float = 0.1,
    rate_Hz: float = DEFAULT_RATE_HZ,
) -> DriveSignal:
    """Constant lead-in at the mean drive, then a square wave of ± ``amplitude_fraction`` of it."""
    table = vm.calibration_table()
    mean = float(table.drive(mean_velocity_m_s))
    duration = _duration_for(vm, mean_velocity_m_s * (1 + amplitude_fraction), duration_s)
    t = np.arange(round(duration * rate_Hz) + 1) / rate_Hz
    phase = np.floor((t - lead_in_s) * 2.0 * frequency_Hz)
    square = np.where(phase % 2 == 0, 1.0, -1.0)
    values = np.where(t < lead_in_s, mean, mean * (1.0 + amplitude_fraction * square))
    if np.max(np.abs(values)) > vm.drive_full_scale_V:
        raise InputError(
            f"square wave around {mean_velocity_m_s:g} m/s exceeds the drive full scale"
        )
    return DriveSignal.uniform(
        values,
        rate_Hz,
        {
            "drive": f"square wave {frequency_Hz:g} Hz, ±{amplitude_fraction:g} x {mean:.6g} V",
            "mean_velocity_m_s": f"{mean_velocity_m_s:g}",
        },
    )


def square_wave_tests(
    vm: VirtualMachine,
    mean_velocities_m_s: Sequence[float] = DEFAULT_SQUARE_WAVE_VELOCITIES_M_S,
    *,
    amplitude_fraction: float = 0.2,
    frequency_Hz: float = 40.0,
    rate_Hz: float = DEFAULT_RATE_HZ,
    seed: int = 0,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> list[Record]:
    """Square-wave drives around several mean velocities, no specimen (Section 4.3 step 4)."""
    records = []
    for i, velocity in enumerate(mean_velocities_m_s):
        check(cancel)
        drive = square_wave_drive(
            vm,
            float(velocity),
            amplitude_fraction=amplitude_fraction,
            frequency_Hz=frequency_Hz,
            rate_Hz=rate_Hz,
        )
        start = vm.start_position_m if velocity > 0 else -vm.start_position_m
        record = vm.run(drive, seed=seed + i, start_position_m=start)
        record.metadata.update({"procedure": "square-wave", **drive.metadata})
        records.append(record)
        report(progress, (i + 1) / len(mean_velocities_m_s), f"square wave {i + 1}")
    return records


def slack_for_hit_time(
    vm: VirtualMachine,
    drive: DriveSignal,
    hit_time_s: float = DEFAULT_HIT_TIME_S,
    *,
    start_position_m: float | None = None,
) -> float:
    """Slack length (m) that makes the grips take the specimen at ``hit_time_s`` under ``drive``.

    What the operator does when setting up the slack adaptor: the distance the piston
    travels without specimen until ``hit_time_s``.
    """
    probe = vm.simulate(drive, start_position_m=start_position_m)
    index = round(hit_time_s * drive.sample_rate_Hz)
    if not 0 < index < probe.time_s.size:
        raise InputError(f"hit time {hit_time_s:g} s lies outside the drive")
    return float(probe.channels["position_m"][index] - probe.channels["position_m"][0])


def table1_specimen(
    breaking_force_N: float, slack_m: float = 0.1, *, mode: str = "tension"
) -> ElasticPlasticSpecimen:
    """The velocity-independent specimen of the paper's Section 6 for a breaking force.

    Stiffness and elongation at break were calibrated so that the initial runs of the four
    Table 1 cases reproduce the paper's e_max and e_mean (see ``tests/machine/test_fidelity.py``):
    the paper gives only the breaking forces (50 kN and 100 kN). Other forces interpolate
    the two calibrated specimens linearly.
    """
    if not (math.isfinite(breaking_force_N) and breaking_force_N > 0):
        raise InputError(f"breaking force must be positive, got {breaking_force_N!r}")
    f = (breaking_force_N - 50e3) / 50e3
    stiffness = TABLE1_STIFFNESS_N_M[0] + f * (TABLE1_STIFFNESS_N_M[1] - TABLE1_STIFFNESS_N_M[0])
    elongation = TABLE1_ELONGATION_M[0] + f * (TABLE1_ELONGATION_M[1] - TABLE1_ELONGATION_M[0])
    yield_ratio = TABLE1_YIELD_RATIO[0] + f * (TABLE1_YIELD_RATIO[1] - TABLE1_YIELD_RATIO[0])
    yield_ratio = min(max(yield_ratio, 0.5), 1.0)
    stiffness = max(stiffness, 0.2 * TABLE1_STIFFNESS_N_M[0])
    elongation = max(elongation, 1.2 * breaking_force_N / stiffness)
    return ElasticPlasticSpecimen(
        breaking_force_N=float(breaking_force_N),
        elongation_at_break_m=float(elongation),
        stiffness_N_m=float(stiffness),
        yield_ratio=float(yield_ratio),
        slack_m=float(slack_m),
        mode=mode,
    )


#: Calibrated Table 1 specimens (50 kN, 100 kN): stiffness N/m, elongation at break m.
#: Ductile steel-like strips: ~1 mm elastic elongation (specimen plus grip interfaces), then
#: nearly flat hardening to fracture. Values from fitting the eight Table 1 figures of the
#: initial runs (the paper only states the breaking forces).
TABLE1_STIFFNESS_N_M = (6.5e7, 1.0e8)
TABLE1_ELONGATION_M = (0.019, 0.011)
TABLE1_YIELD_RATIO = (0.93, 0.90)


def specimen_test(
    vm: VirtualMachine,
    drive: DriveSignal,
    specimen: ElasticPlasticSpecimen,
    *,
    seed: int = 0,
    log_rate_Hz: float | None = None,
    variation: Variation | None = None,
    start_position_m: float | None = None,
) -> Record:
    """Play ``drive`` with ``specimen`` in the grips (Section 4.3 step 5, learning-control runs)."""
    record = vm.run(
        drive,
        specimen,
        seed=seed,
        log_rate_Hz=log_rate_Hz,
        variation=variation,
        start_position_m=start_position_m,
    )
    record.metadata["procedure"] = "specimen"
    return record


def initial_specimen_test(
    vm: VirtualMachine,
    velocity_m_s: float,
    breaking_force_N: float,
    *,
    duration_s: float = DEFAULT_SPECIMEN_DURATION_S,
    rate_Hz: float = DEFAULT_RATE_HZ,
    hit_time_s: float = DEFAULT_HIT_TIME_S,
    seed: int = 0,
    variation: Variation | None = None,
) -> Record:
    """The paper's initial run: constant drive from the calibration, Table 1 specimen.

    The slack is set (as an operator would) so the grips take the specimen at
    ``hit_time_s`` after the run-up has settled.
    """
    drive = vm.constant_drive(velocity_m_s, duration_s, rate_Hz)
    specimen = table1_specimen(breaking_force_N, slack_for_hit_time(vm, drive, hit_time_s))
    record = specimen_test(vm, drive, specimen, seed=seed, variation=variation)
    record.metadata.update(
        {
            "target_velocity_m_s": f"{velocity_m_s:g}",
            "breaking_force_N": f"{breaking_force_N:g}",
            "run": "initial (constant drive)",
        }
    )
    return record


def standard_identification_set(vm: VirtualMachine, seed: int = 0) -> dict[str, list[Record]]:
    """Everything Section 4.3 needs, as a real operator would record it.

    Keys ``"calibration"`` (constant drives ± :data:`DEFAULT_CALIBRATION_DRIVES_V`),
    ``"shut_valve"`` (one test), ``"square_wave"`` (around
    :data:`DEFAULT_SQUARE_WAVE_VELOCITIES_M_S`) and ``"specimen"`` (the initial runs of the
    four :data:`TABLE1_CASES`, in that order). Seeds are offset per group so no two records
    share sensor noise.
    """
    return {
        "calibration": calibration_runs(vm, seed=seed),
        "shut_valve": [shut_valve_test(vm, seed=seed + 100)],
        "square_wave": square_wave_tests(vm, seed=seed + 200),
        "specimen": [
            initial_specimen_test(vm, v, f, seed=seed + 300 + i)
            for i, (v, f) in enumerate(TABLE1_CASES)
        ],
    }


#: Steel strip of the paper's Figure 2 (4 m/s, "the force quickly rises to 15 kN", the
#: specimen breaks 3.6 ms after the hit). The paper gives only the force and the timing:
#: stiffness 10 MN/m (strip plus wedge grips) makes the rise "quick" (~0.3 ms to yield at
#: 4 m/s); 11 mm elongation at break is what 3.6 ms of loading at the dipped mean velocity
#: of ~3.2 m/s stretches (on :meth:`VirtualMachine.figure2`: fracture at 46.8 ms).
FIGURE2_SPECIMEN = ElasticPlasticSpecimen(
    breaking_force_N=15e3, elongation_at_break_m=0.011, stiffness_N_m=1.0e7, yield_ratio=0.8
)
FIGURE2_VELOCITY_M_S = 4.0
#: Figure 2: "the specimen is hit after 43.2 ms".
FIGURE2_HIT_TIME_S = 0.0432
#: Duration (s) of :func:`figure2_test`: the hit at 43.2 ms, the fracture ~4 ms later and
#: ~20 ms for the load-cell ringing to decay.
FIGURE2_DURATION_S = 0.07


def figure2_test(
    vm: VirtualMachine | None = None,
    *,
    specimen: ElasticPlasticSpecimen | None = None,
    seed: int = 0,
    duration_s: float = FIGURE2_DURATION_S,
    rate_Hz: float = DEFAULT_RATE_HZ,
) -> Record:
    """The paper's Figure 2 first run: 4 m/s steel-specimen test with a constant drive.

    As in the paper, "a constant drive signal is derived based on the known steady-state
    drive signal/velocity characteristics of the machine" (the machine's own velocity
    calibration, :meth:`VirtualMachine.constant_drive`), and the slack is set so that the
    grips take the specimen at 43.2 ms.

    Parameters
    ----------
    vm
        Machine to test on; by default :meth:`VirtualMachine.figure2`, the look-alike of
        the real machine of Figure 2 (the default, Table 1 machine has stiffer oil columns
        and a faster valve, so its dip is about a third of the figure's).
    specimen
        Specimen (its slack is replaced); :data:`FIGURE2_SPECIMEN` by default.
    seed, duration_s, rate_Hz
        Sensor-noise seed, test length (s) and drive/log rate (Hz).
    """
    vm = VirtualMachine.figure2() if vm is None else vm
    specimen = FIGURE2_SPECIMEN if specimen is None else specimen
    drive = vm.constant_drive(FIGURE2_VELOCITY_M_S, duration_s, rate_Hz)
    slack = slack_for_hit_time(vm, drive, FIGURE2_HIT_TIME_S)
    record = specimen_test(vm, drive, specimen.with_changes(slack_m=slack), seed=seed)
    record.metadata.update(
        {"target_velocity_m_s": f"{FIGURE2_VELOCITY_M_S:g}", "run": "Figure 2 look-alike"}
    )
    return record
