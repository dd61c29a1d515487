"""The forecast velocity a model-based drive was computed with, as a history file.

``hrt iterate --history`` learns from its series: after a shot, how the update foresaw
the change the shot measured (:mod:`hrt_gui.learning.model_based.change_agreement`)
sets how far the next update trusts the model. That needs the forecast itself, so the
history keeps it beside the drive, ``forecast_NNN.csv``::

    time_s,forecast_velocity_m_s
    0,5.0
    0.0001,5.0
    ...

on the drive's own time grid (SI units; written atomically).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.io.atomic import atomic_write_text
from hrt_gui.record import DriveSignal, FloatArray

#: Header line of the file.
HEADER = "time_s,forecast_velocity_m_s"
#: A forecast faster than this is not a velocity of this machine class, m/s.
MAX_ABS_M_S = 1000.0


def checked_forecast(drive: DriveSignal, velocity_m_s: FloatArray, location: str) -> FloatArray:
    """``velocity_m_s`` as a float array on ``drive``'s grid, or one clear error."""
    velocity = np.asarray(velocity_m_s, dtype=np.float64)
    if velocity.shape != drive.time_s.shape:
        raise InputError(
            f"has {velocity.size} samples; the drive has {drive.time_s.size}", location=location
        )
    bad = np.flatnonzero(~np.isfinite(velocity) | (np.abs(velocity) > MAX_ABS_M_S))
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"sample {i} is {float(velocity[i])!r} m/s (finite, at most {MAX_ABS_M_S:g} m/s)",
            location=location,
        )
    return velocity


def write_forecast_csv(path: Path, drive: DriveSignal, velocity_m_s: FloatArray) -> None:
    """Write the forecast of ``drive``'s shot (checked first) to ``path`` atomically."""
    velocity = checked_forecast(drive, velocity_m_s, str(path))
    pairs = zip(drive.time_s.tolist(), velocity.tolist(), strict=True)
    rows = "\n".join(f"{t!r},{v!r}" for t, v in pairs)
    atomic_write_text(path, f"{HEADER}\n{rows}\n")


def read_forecast_csv(path: Path, drive: DriveSignal) -> FloatArray:
    """The forecast velocity stored for ``drive`` (m/s on its grid).

    Raises
    ------
    InputError
        Naming the file if it is missing, malformed or not on the drive's grid.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the forecast: {exc}", path) from None
    lines = text.splitlines()
    if not lines or lines[0].strip() != HEADER:
        raise InputError(f"the first line must be {HEADER!r}", path, "line 1")
    try:
        table = np.loadtxt(lines[1:], delimiter=",", dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise InputError(f"not two numbers per line: {exc}", path) from None
    if table.shape[1] != 2:
        raise InputError("must have two columns, time_s and forecast_velocity_m_s", path)
    if table.shape[0] != drive.time_s.size or not np.allclose(
        table[:, 0], drive.time_s, rtol=0.0, atol=1e-9
    ):
        raise InputError("its time column is not the drive's", path, "time_s")
    return checked_forecast(drive, table[:, 1], str(path))
