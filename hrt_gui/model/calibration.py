"""Velocity calibration table: steady-state drive (V) to velocity (m/s) at zero load.

The nonlinear block of Figure 3 (and of the inverse, Figure 4): "In the simplest case, it
is a constant gain as shown in equation (13). In practice, however, it is implemented as
lookup table based on measured values for various operating points. This can account for
valve nonlinearities, e.g. deadband due to spool overlap." The table is strictly
monotone in velocity except for an optional flat deadband around zero drive; both
directions are allowed. It is extrapolated linearly beyond its ends with the slope of
the outermost segment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrt_gui._jit import njit
from hrt_gui.errors import InputError
from hrt_gui.record import FloatArray


@dataclass(frozen=True)
class CalibrationTable:
    """Monotone piecewise-linear map from drive voltage to steady-state velocity.

    Parameters
    ----------
    drive_V
        Strictly increasing drive voltages.
    velocity_m_s
        Non-decreasing velocities; equal neighbours form a deadband.
    """

    drive_V: FloatArray
    velocity_m_s: FloatArray

    def __post_init__(self) -> None:
        drive = np.asarray(self.drive_V, dtype=np.float64)
        velocity = np.asarray(self.velocity_m_s, dtype=np.float64)
        if drive.ndim != 1 or drive.shape != velocity.shape or drive.size < 2:
            raise InputError(
                "calibration needs at least two (drive, velocity) pairs of equal count"
            )
        if not (np.all(np.isfinite(drive)) and np.all(np.isfinite(velocity))):
            raise InputError("calibration values must be finite")
        if np.any(np.diff(drive) <= 0):
            raise InputError("calibration drive values must strictly increase")
        if np.any(np.diff(velocity) < 0):
            raise InputError("calibration velocities must not decrease with drive")
        if velocity[1] == velocity[0] or velocity[-1] == velocity[-2]:
            raise InputError("calibration table must not end in a flat segment")
        object.__setattr__(self, "drive_V", drive)
        object.__setattr__(self, "velocity_m_s", velocity)

    @classmethod
    def linear(cls, gain_m_s_per_V: float, full_scale_V: float) -> CalibrationTable:
        """A constant-gain table (eq. 13) over ±full scale."""
        drive = np.array([-full_scale_V, 0.0, full_scale_V])
        return cls(drive, gain_m_s_per_V * drive)

    def velocity(self, drive_V: FloatArray | float) -> FloatArray:
        """Steady-state velocity (m/s) for a drive (V)."""
        return _extrapolate(np.asarray(drive_V, dtype=np.float64), self.drive_V, self.velocity_m_s)

    def drive(self, velocity_m_s: FloatArray | float) -> FloatArray:
        """Inverse: the drive (V) that gives a steady-state velocity (m/s).

        Inside a deadband the midpoint of the flat segment is returned (the inverse is
        then not unique, and the midpoint is the drive that needs the least correction
        either way). Just above (below) a deadband the segment starting at its upper
        (lower) end is used, so the inverse jumps across the deadband.
        """
        u = np.asarray(velocity_m_s, dtype=np.float64)
        speeds, lower, upper, middle = self._inverse_knots()
        flat = np.ascontiguousarray(u.reshape(-1))
        out = np.empty_like(flat)
        inverse_lookup(flat, speeds, lower, upper, middle, out)
        return out.reshape(u.shape)

    def _inverse_knots(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Distinct velocities with the lowest, highest and middle drive at each (cached)."""
        cached = self.__dict__.get("_knots")
        if cached is None:
            speeds, first = np.unique(self.velocity_m_s, return_index=True)
            last = np.append(first[1:] - 1, self.velocity_m_s.size - 1)
            lower, upper = self.drive_V[first], self.drive_V[last]
            cached = (speeds, lower, upper, 0.5 * (lower + upper))
            object.__setattr__(self, "_knots", cached)
        return cached

    def slope(self, drive_V: FloatArray | float) -> FloatArray:
        """Local gain d(velocity)/d(drive), (m/s)/V, of the segment containing each drive."""
        d = np.asarray(drive_V, dtype=np.float64)
        seg = np.clip(np.searchsorted(self.drive_V, d) - 1, 0, self.drive_V.size - 2)
        return (self.velocity_m_s[seg + 1] - self.velocity_m_s[seg]) / (
            self.drive_V[seg + 1] - self.drive_V[seg]
        )

    def to_dict(self) -> dict[str, list[float]]:
        """``{"drive_V": [...], "velocity_m_s": [...]}`` as in the model file."""
        return {"drive_V": self.drive_V.tolist(), "velocity_m_s": self.velocity_m_s.tolist()}


@njit
def inverse_lookup(
    u: FloatArray,
    speeds: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    middle: FloatArray,
    out: FloatArray,
) -> None:
    """Inverse table lookup over an array, one compiled pass (the ILC runs it per record).

    Segment ``k`` runs from the upper drive of knot ``k`` to the lower drive of knot
    ``k + 1`` (so a deadband is jumped across); an exact hit on a knot gives its middle
    drive; beyond the ends the end segments continue. The segment search walks from the
    previous sample's segment, O(1) per sample for a smooth signal. Knots from
    :meth:`CalibrationTable._inverse_knots`. The loop is written out: a scalar helper
    returning (drive, segment), unpacked into an array element, measured 25x slower with
    numba 0.68.
    """
    m = speeds.size
    k = 0
    for i in range(u.size):
        x = u[i]
        while k > 0 and x < speeds[k]:
            k -= 1
        while k < m - 2 and x >= speeds[k + 1]:
            k += 1
        if x == speeds[k]:
            out[i] = middle[k]
        else:
            slope = (lower[k + 1] - upper[k]) / (speeds[k + 1] - speeds[k])
            out[i] = upper[k] + (x - speeds[k]) * slope


def _extrapolate(x: FloatArray, xp: FloatArray, fp: FloatArray) -> FloatArray:
    """``np.interp`` continued linearly beyond both ends with the end segments' slopes."""
    out = np.interp(x, xp, fp)
    low = (fp[1] - fp[0]) / (xp[1] - xp[0])
    high = (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    out = np.where(x < xp[0], fp[0] + low * (x - xp[0]), out)
    return np.where(x > xp[-1], fp[-1] + high * (x - xp[-1]), out)
