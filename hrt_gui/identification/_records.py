"""Record helpers shared by the fitters: names, measured velocity, hashing, model filtering."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.record import FloatArray, Record
from hrt_gui.signals import iir
from hrt_gui.signals.filters import (
    DEFAULT_VELOCITY_CUTOFF_HZ,
    cutoff_for_rate,
    odd_padlen,
    record_velocity,
    velocity_filter_sos,
)


def record_name(record: Record, index: int | None = None, role: str = "record") -> str:
    """A name for messages: the record's source, else ``"<role> record <index>"``."""
    if record.source:
        return str(record.source)
    return f"{role} record {index + 1}" if index is not None else f"{role} record"


def measured_velocity(record: Record, cutoff_Hz: float = DEFAULT_VELOCITY_CUTOFF_HZ) -> FloatArray:
    """Velocity (m/s) from the LVDT position, zero-phase filtered (Section 2/4.2).

    :func:`~hrt_gui.signals.filters.record_velocity` from the position: the fits pass
    the model through the same filter (:func:`filter_like_measurement`), so they compare
    with the LVDT velocity even when the record has a velocity channel.
    """
    return record_velocity(record, cutoff_Hz, channel=False)


def filter_like_measurement(
    values: FloatArray, sample_rate_Hz: float, cutoff_Hz: float = DEFAULT_VELOCITY_CUTOFF_HZ
) -> FloatArray:
    """Pass a model response through the measurement's zero-phase low-pass.

    Comparing the model with filtered data is fair only if the model sees the same
    filter; zero phase means this costs no delay, only the same magnitude roll-off.
    The same design and edge handling as
    :func:`~hrt_gui.signals.filters.zero_phase_lowpass` (order 4, odd padding).
    """
    values = np.asarray(values, dtype=np.float64)
    sos = velocity_filter_sos(cutoff_for_rate(cutoff_Hz, sample_rate_Hz), sample_rate_Hz)
    return iir.sosfiltfilt(sos, values, padlen=odd_padlen(sos, values.size), padtype="odd")


def initial_drive(record: Record, table: CalibrationTable, velocity_m_s: FloatArray) -> float:
    """The drive (V) the plant was in steady state at before the record starts.

    A controller's record often starts with the drive already at its first level while
    the piston is still at rest (the valve held 0 V before). The model must start where
    the plant was, so the drive is inferred from the measured velocity over the first
    0.5 ms through the inverse calibration table (0 V for a piston at rest).
    """
    n0 = max(3, round(5e-4 * record.sample_rate_Hz))
    return float(table.drive(float(np.mean(velocity_m_s[:n0]))))


def record_sha256(record: Record) -> dict[str, str]:
    """SHA-256 of the record for provenance: of its file when it has one, else its channels.

    Returns ``{"source": ..., "sha256": ..., "of": "file" | "channels"}``.
    """
    source = record.source or ""
    path = Path(source) if source else None
    if path is not None and path.is_file():
        digest = hashlib.sha256()
        with path.open("rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
        return {"source": source, "sha256": digest.hexdigest(), "of": "file"}
    digest = hashlib.sha256()
    for name, values in record.channels().items():
        # Name and little-endian float64 bytes: independent of platform byte order.
        digest.update(name.encode("utf-8"))
        digest.update(np.ascontiguousarray(values, dtype="<f8").tobytes())
    return {"source": source or "unnamed", "sha256": digest.hexdigest(), "of": "channels"}
