"""Measured or simulated test records and drive signals.

A :class:`Record` holds one test as uniformly sampled channels in SI units: time (s),
drive (V), position (m), force (N) and optionally velocity (m/s) and acceleration (m/s²).
A :class:`DriveSignal` is the time-drive pair that is played to the machine.

Sign convention (stated once, used everywhere): positive drive opens the valve towards
positive velocity; position increases in the direction of the test motion; force is
positive when the specimen resists that motion (tension in a tensile test). Records from
controllers with other conventions are converted on import (see :mod:`hrt_gui.io`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hrt_gui.errors import InputError

FloatArray = NDArray[np.float64]

#: Relative tolerance on the sample interval for a time axis to count as uniform.
UNIFORM_TIME_RTOL = 1e-3


#: Samples per block of the validation passes: a block's temporaries stay in the CPU
#: cache, so a 10-million-sample axis is checked in a few tens of milliseconds.
_BLOCK = 1 << 16


def all_finite(values: FloatArray) -> bool:
    """Whether every value is finite, in one pass and without a full-size temporary.

    A NaN or an infinity makes the sum non-finite, so a finite sum proves every value
    finite. A non-finite sum may also be an overflow of finite values: then ``min`` and
    ``max`` decide (they propagate NaN and expose ±inf).
    """
    if values.size == 0:
        return True
    with np.errstate(over="ignore", invalid="ignore"):  # inf - inf, overflow: expected here
        if np.isfinite(values.sum()):
            return True
    return bool(np.isfinite(values.min()) and np.isfinite(values.max()))


def _steps_ok(time_s: FloatArray, dt: float, tolerance: float) -> bool:
    """Whether every step is positive and within ``tolerance`` of ``dt``, block by block.

    ``|step - dt|`` is monotone in the step, so its maximum over a block is reached at
    the block's smallest or largest step: comparing those two is the same test as the
    element-wise one of :func:`check_time_axis` (``tests/io/test_record_checks.py``
    compares both).
    """
    n = time_s.size
    steps = np.empty(min(_BLOCK, n - 1))
    for start in range(0, n - 1, _BLOCK):
        stop = min(start + _BLOCK, n - 1)
        block = steps[: stop - start]
        np.subtract(time_s[start + 1 : stop + 1], time_s[start:stop], out=block)
        low, high = block.min(), block.max()
        if not (low > 0 and high - dt <= tolerance and dt - low <= tolerance):
            return False
    return True


def check_time_axis(time_s: FloatArray, source: str | None = None) -> float:
    """Validate a time axis and return its sample interval.

    Raises
    ------
    InputError
        If the axis has fewer than two samples, is not finite, not increasing or not
        uniformly sampled (within :data:`UNIFORM_TIME_RTOL`).
    """
    if time_s.ndim != 1 or time_s.size < 2:
        raise InputError("needs at least two samples", source, "column 'time_s'")
    if not all_finite(time_s):
        row = int(np.flatnonzero(~np.isfinite(time_s))[0])
        raise InputError("time is not finite", source, f"sample {row}")
    dt = (time_s[-1] - time_s[0]) / (time_s.size - 1)
    if dt > 0 and _steps_ok(time_s, dt, UNIFORM_TIME_RTOL * dt):
        return float(dt)
    # Something is wrong: find the first offending sample with full-size arrays.
    steps = np.diff(time_s)
    if np.any(steps <= 0):
        row = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise InputError("time does not increase", source, f"sample {row}")
    bad = np.abs(steps - dt) > UNIFORM_TIME_RTOL * dt
    if not np.any(bad):  # cannot happen (the block test is the same test); be safe
        return float(dt)
    row = int(np.flatnonzero(bad)[0]) + 1
    raise InputError(
        f"time is not uniformly sampled (step {steps[row - 1]:.6g} s, mean {dt:.6g} s)",
        source,
        f"sample {row}",
    )


def _as_channel(name: str, values: object, n: int | None, source: str | None) -> FloatArray:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 1:
        raise InputError("must be one-dimensional", source, f"column '{name}'")
    if n is not None and array.size != n:
        raise InputError(f"has {array.size} samples, time has {n}", source, f"column '{name}'")
    if not all_finite(array):
        row = int(np.flatnonzero(~np.isfinite(array))[0])
        raise InputError("value is not finite", source, f"column '{name}', sample {row}")
    return array


class UniformTime:
    """``n_samples``, ``dt_s`` and ``sample_rate_Hz`` of anything with a uniform ``time_s``."""

    time_s: FloatArray

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.time_s.size)

    @property
    def dt_s(self) -> float:
        """Sample interval, s."""
        return float((self.time_s[-1] - self.time_s[0]) / (self.time_s.size - 1))

    @property
    def sample_rate_Hz(self) -> float:
        """Sample rate, Hz."""
        return 1.0 / self.dt_s


@dataclass
class Record(UniformTime):
    """One test record, uniformly sampled, SI units.

    Parameters
    ----------
    time_s, drive_V, position_m, force_N
        Required channels of equal length.
    velocity_m_s, acceleration_m_s2
        Optional channels; ``None`` when not measured.
    metadata
        Free-form string pairs (machine, specimen, seed, software version, ...).
    source
        Where the record came from (a file path, "simulated"), used in messages.
    """

    time_s: FloatArray
    drive_V: FloatArray
    position_m: FloatArray
    force_N: FloatArray
    velocity_m_s: FloatArray | None = None
    acceleration_m_s2: FloatArray | None = None
    metadata: dict[str, str] = field(default_factory=dict)
    source: str | None = None

    def __post_init__(self) -> None:
        self.time_s = _as_channel("time_s", self.time_s, None, self.source)
        check_time_axis(self.time_s, self.source)
        n = self.time_s.size
        self.drive_V = _as_channel("drive_V", self.drive_V, n, self.source)
        self.position_m = _as_channel("position_m", self.position_m, n, self.source)
        self.force_N = _as_channel("force_N", self.force_N, n, self.source)
        if self.velocity_m_s is not None:
            self.velocity_m_s = _as_channel("velocity_m_s", self.velocity_m_s, n, self.source)
        if self.acceleration_m_s2 is not None:
            self.acceleration_m_s2 = _as_channel(
                "acceleration_m_s2", self.acceleration_m_s2, n, self.source
            )
        self.metadata = {str(k): str(v) for k, v in self.metadata.items()}

    def channels(self) -> dict[str, FloatArray]:
        """All present channels by their CSV column name, time first."""
        out = {
            "time_s": self.time_s,
            "drive_V": self.drive_V,
            "position_m": self.position_m,
            "force_N": self.force_N,
        }
        if self.velocity_m_s is not None:
            out["velocity_m_s"] = self.velocity_m_s
        if self.acceleration_m_s2 is not None:
            out["acceleration_m_s2"] = self.acceleration_m_s2
        return out

    def drive(self) -> DriveSignal:
        """The drive channel as a :class:`DriveSignal`."""
        return DriveSignal(self.time_s.copy(), self.drive_V.copy(), dict(self.metadata))


@dataclass
class DriveSignal(UniformTime):
    """A drive signal: uniformly sampled time (s) and drive voltage (V)."""

    time_s: FloatArray
    drive_V: FloatArray
    metadata: dict[str, str] = field(default_factory=dict)
    source: str | None = None

    def __post_init__(self) -> None:
        self.time_s = _as_channel("time_s", self.time_s, None, self.source)
        check_time_axis(self.time_s, self.source)
        self.drive_V = _as_channel("drive_V", self.drive_V, self.time_s.size, self.source)
        self.metadata = {str(k): str(v) for k, v in self.metadata.items()}

    @classmethod
    def uniform(
        cls, drive_V: FloatArray, sample_rate_Hz: float, metadata: dict[str, str] | None = None
    ) -> DriveSignal:
        """A drive starting at t = 0 with the given sample rate."""
        drive_V = np.asarray(drive_V, dtype=np.float64)
        time_s = np.arange(drive_V.size, dtype=np.float64) / float(sample_rate_Hz)
        return cls(time_s, drive_V, dict(metadata or {}))
