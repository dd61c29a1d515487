"""Shared test material: a plant model and an independent test-rig simulator.

The simulator below is deliberately *not* this project's virtual machine: a plain
explicit-Euler integration (5 µs steps) of the paper's continuous-time structure
(eq. 4 valve with dead time, eq. 16 actuator with the load factor of eq. 18) and an
elastic specimen that breaks. It stands in for "a record written by an independent
script": its own sample rate, start position, pre-trigger and file.
"""

from __future__ import annotations

import math

import numpy as np

from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.linear import calibration_gain
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, Record
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import trial_errors, velocity_errors

#: Target velocity of the ``constant_drive_shot`` fixture (conftest.py), m/s.
SHOT_VELOCITY_M_S = 5.0


def make_model(c1: float = 0.5) -> PlantModel:
    """A plausible identified model of the reference machine (values of its datasheet)."""
    machine = load_reference_machine()
    gain = calibration_gain(machine)
    return PlantModel(
        omega1=machine.omega1,
        zeta1=machine.zeta1,
        delay=machine.delay,
        omega2=1400.0,
        zeta20=0.05,
        zeta21=0.08,
        c1=c1,
        calibration=CalibrationTable.linear(gain, machine.drive_full_scale),
        machine=machine,
    )


def e_max(target_m_s: float, record: Record) -> float:
    """Largest velocity error (m/s) of a record against a constant target, in its test."""
    velocity = record_velocity(record)
    return velocity_errors(record.time_s, velocity, target_m_s, record.force_N).e_max_m_s


def e_max_test(target_m_s: float, record: Record) -> float:
    """Largest velocity error (m/s) over the test itself, hit → break (the headline)."""
    velocity = record_velocity(record)
    errors = trial_errors(record.time_s, velocity, target_m_s, record.force_N)
    return errors.hit_to_break.e_max_m_s


def rig_record(
    drive: DriveSignal,
    model: PlantModel,
    *,
    rate_Hz: float = 20_000.0,
    start_position_m: float = -0.12,
    pretrigger_s: float = 0.005,
    gap_m: float = 0.09,
    stiffness_N_m: float = 1.0e7,
    breaking_force_N: float = 60e3,
    c1_true: float = 0.7,
    noise_m: float = 0.0,
    seed: int = 0,
) -> Record:
    """Simulate a test on the independent rig and return its record.

    The record is sampled at ``rate_Hz`` and starts ``pretrigger_s`` before the drive
    (its time axis is the drive's clock, so it begins at ``-pretrigger_s``). Before the
    drive starts, the valve sees 0 V.
    """
    m = model.machine
    h = 5e-6
    t_end = drive.time_s[-1]
    steps = round((t_end + pretrigger_s) / h)
    times = -pretrigger_s + h * np.arange(steps + 1)
    # The drive the valve sees, delayed by the dead time (eq. 4); 0 V before the start.
    delayed = np.interp(times - model.delay, drive.time_s, drive.drive_V, left=0.0)
    gain = float(model.calibration.slope(1.0))
    w1, z1 = model.omega1, model.zeta1
    w2 = model.omega2
    x = xd = 0.0
    u = 0.0
    w_state = 0.0
    y = start_position_m
    force = 0.0
    broken = False
    grip = start_position_m + gap_m
    out_y = np.empty(steps + 1)
    out_f = np.empty(steps + 1)
    area_dp = m.area * m.pressure_drop
    for i in range(steps + 1):
        out_y[i] = y
        out_f[i] = force
        # valve: x'' = w1² (W - x) - 2 z1 w1 x'
        xdd = w1 * w1 * (delayed[i] - x) - 2.0 * z1 * w1 * xd
        # eq. 16 in state form: u' = w - f/M, w' = w2² (xv - u) - 2ζ2 w2 w
        z2 = model.zeta2(u)
        ratio = max(0.01, 1.0 - c1_true * force / area_dp)
        xv = gain * x * math.sqrt(ratio)
        wd = w2 * w2 * (xv - u) - 2.0 * z2 * w2 * w_state
        x += h * xd
        xd += h * xdd
        w_state += h * wd
        new_force = 0.0
        if not broken and y > grip:
            new_force = stiffness_N_m * (y - grip)
            if new_force >= breaking_force_N:
                broken = True
                new_force = 0.0
        y += h * u
        u += h * (w_state - force / m.M)
        force = new_force
    first = -round(pretrigger_s * rate_Hz)
    grid = np.arange(first, round(t_end * rate_Hz) + 1) / rate_Hz
    position = np.interp(grid, times, out_y)
    if noise_m:
        position = position + noise_m * np.random.default_rng(seed).standard_normal(grid.size)
    return Record(
        time_s=grid,
        drive_V=np.interp(grid, drive.time_s, drive.drive_V, left=0.0),
        position_m=position,
        force_N=np.interp(grid, times, out_f),
        metadata={"generator": "independent explicit-Euler rig (tests/learning/helpers.py)"},
        source="independent rig",
    )
