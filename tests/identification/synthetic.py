"""Synthetic records with known parameters for the fitter tests (no virtual machine).

Motion is generated as velocity and integrated to LVDT position with the trapezoidal
rule, so that the central-difference velocity estimate is free of a half-sample shift;
then LVDT noise is added, as a real record has.
"""

from __future__ import annotations

import numpy as np

from hrt_gui.record import Record

FS_HZ = 10_000.0
LVDT_NOISE_M = 3e-6


def position_from_velocity(velocity_m_s: np.ndarray, fs_Hz: float = FS_HZ) -> np.ndarray:
    """Trapezoidal integral, starting at 0 m."""
    steps = 0.5 * (velocity_m_s[1:] + velocity_m_s[:-1]) / fs_Hz
    return np.concatenate(([0.0], np.cumsum(steps)))


def record(
    drive_V: np.ndarray,
    velocity_m_s: np.ndarray,
    force_N: np.ndarray | None = None,
    *,
    seed: int = 0,
    source: str = "synthetic",
    fs_Hz: float = FS_HZ,
) -> Record:
    """A record whose LVDT shows ``velocity_m_s`` (plus noise)."""
    rng = np.random.default_rng(seed)
    n = drive_V.size
    position = position_from_velocity(velocity_m_s, fs_Hz) + rng.normal(0.0, LVDT_NOISE_M, n)
    force = np.zeros(n) if force_N is None else force_N
    return Record(np.arange(n) / fs_Hz, drive_V, position, force, source=source)
