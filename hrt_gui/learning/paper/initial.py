"""Initial drives: the paper's first run, from the steady-state calibration table.

"For the first run, a constant drive signal is derived based on the known steady-state
drive signal/velocity characteristics of the machine" (Section 2, and Section 5.2). The
drive starts at t = 0 at the calibration-table voltage of the target velocity. For a
time-varying target the same table maps every sample of the (interpolated) target
profile to its steady-state drive.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.io.csv_records import read_csv_columns
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray
from hrt_gui.validation import check_sample_count


def _check_rate(rate_Hz: float) -> float:
    if not (math.isfinite(rate_Hz) and rate_Hz > 0):
        raise InputError(f"sample rate must be positive, got {rate_Hz!r}", location="rate")
    return float(rate_Hz)


def constant_drive(
    model: PlantModel, velocity_m_s: float, duration_s: float, rate_Hz: float
) -> DriveSignal:
    """Constant drive for a constant target velocity, starting at t = 0.

    Parameters
    ----------
    model
        Identified model; only its calibration table is used (inverse of Figure 3's
        nonlinear block).
    velocity_m_s
        Target velocity (positive in the test direction).
    duration_s
        Length of the drive, s; the drive has ``round(duration_s * rate_Hz)`` samples.
    rate_Hz
        Drive sample rate, Hz.
    """
    rate = _check_rate(rate_Hz)
    if not math.isfinite(velocity_m_s):
        raise InputError(f"velocity must be finite, got {velocity_m_s!r}", location="velocity")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise InputError(f"duration must be positive, got {duration_s!r}", location="duration")
    # Checked before rounding or allocating: 1e6 s at 1e9 Hz must not reach np.full.
    n = round(check_sample_count(duration_s * rate, "the drive", "duration"))
    if n < 2:
        raise InputError(
            f"duration {duration_s:g} s at {rate:g} Hz gives fewer than two samples",
            location="duration",
        )
    level = float(model.calibration.drive(float(velocity_m_s)))
    metadata = {
        "kind": "initial constant drive (calibration table)",
        "target_velocity_m_s": repr(float(velocity_m_s)),
        "iteration": "0",
        "drive_full_scale_V": repr(float(model.machine.drive_full_scale)),
    }
    return DriveSignal.uniform(np.full(n, level), rate, metadata)


def profile_drive(
    model: PlantModel, time_s: FloatArray, velocity_m_s: FloatArray, rate_Hz: float
) -> DriveSignal:
    """Steady-state drive for a time-varying target velocity profile.

    The profile is linearly interpolated onto a uniform grid from t = 0 to its last
    time (held at its first value before its first time) and each sample is mapped
    through the inverse calibration table.

    Parameters
    ----------
    time_s, velocity_m_s
        Target profile: increasing times (s, need not be uniform) and velocities (m/s).
    rate_Hz
        Drive sample rate, Hz.
    """
    rate = _check_rate(rate_Hz)
    target_t, target_v = _validated_profile(time_s, velocity_m_s)
    grid = target_grid(target_t, rate)
    target = np.interp(grid, target_t, target_v)
    drive = model.calibration.drive(target)
    metadata = {
        "kind": "initial profile drive (calibration table)",
        "iteration": "0",
        "drive_full_scale_V": repr(float(model.machine.drive_full_scale)),
    }
    return DriveSignal(grid, np.asarray(drive, dtype=np.float64), metadata)


def target_grid(time_s: FloatArray, rate_Hz: float) -> FloatArray:
    """Uniform grid from 0 to the profile's last time at ``rate_Hz``."""
    end = float(np.asarray(time_s)[-1])
    n = check_sample_count(math.floor(end * rate_Hz + 1e-9) + 1, "the drive", "rate")
    if n < 2:
        raise InputError("target profile must last at least two samples", location="time_s")
    return np.arange(n, dtype=np.float64) / rate_Hz


def _validated_profile(
    time_s: FloatArray, velocity_m_s: FloatArray
) -> tuple[FloatArray, FloatArray]:
    t = np.asarray(time_s, dtype=np.float64)
    v = np.asarray(velocity_m_s, dtype=np.float64)
    if t.ndim != 1 or t.shape != v.shape or t.size < 2:
        raise InputError("target profile needs at least two (time, velocity) pairs")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise InputError("target profile values must be finite")
    if np.any(np.diff(t) <= 0):
        row = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise InputError("target profile time does not increase", location=f"row {row}")
    if t[-1] <= 0:
        raise InputError("target profile must end after t = 0", location="time_s")
    return t, v


def read_target_profile(path: str | Path) -> tuple[FloatArray, FloatArray]:
    """Read a target profile CSV with columns ``time_s,velocity_m_s``.

    Raises
    ------
    InputError
        Naming the file and the problem (missing column, non-number, time not increasing).
    """
    path = Path(path)
    names, data, _, _ = read_csv_columns(path)
    for name in ("time_s", "velocity_m_s"):
        if name not in names:
            raise InputError(f"column '{name}' is missing (need time_s,velocity_m_s)", path)
    try:
        return _validated_profile(
            data[:, names.index("time_s")], data[:, names.index("velocity_m_s")]
        )
    except InputError as exc:
        raise InputError(exc.reason, path, exc.location) from None


def target_on_grid(
    time_s: FloatArray, target_time_s: FloatArray | None, target_velocity_m_s: FloatArray | float
) -> FloatArray:
    """The target velocity sampled on a drive's time grid.

    A scalar target is constant; a profile is linearly interpolated (ends held).
    """
    grid = np.asarray(time_s, dtype=np.float64)
    if target_time_s is None:
        value = np.asarray(target_velocity_m_s, dtype=np.float64)
        if value.ndim == 0:
            return np.full(grid.shape, float(value))
        if value.shape != grid.shape:
            raise InputError(
                f"target has {value.size} samples, the drive {grid.size}", location="target"
            )
        return value.copy()
    t, v = _validated_profile(target_time_s, np.asarray(target_velocity_m_s))
    return np.interp(grid, t, v)
