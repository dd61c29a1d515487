"""Record helpers shared by the fitters: names, measured velocity, hashing, model filtering."""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numpy as np
from scipy import signal

from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.record import FloatArray, Record
from hrt_gui.signals.filters import DEFAULT_VELOCITY_CUTOFF_HZ, velocity_from_position


def record_name(record: Record, index: int | None = None, role: str = "record") -> str:
    """A name for messages: the record's source, else ``"<role> record <index>"``."""
    if record.source:
        return str(record.source)
    return f"{role} record {index + 1}" if index is not None else f"{role} record"


def measured_velocity(record: Record, cutoff_Hz: float = DEFAULT_VELOCITY_CUTOFF_HZ) -> FloatArray:
    """Velocity (m/s) from the LVDT position, zero-phase filtered (Section 2/4.2).

    The filter's cut-off is limited to 0.45 × the sample rate so that low-rate records
    still work (the paper's 500 Hz assumes a logging rate of several kHz).
    """
    fs = record.sample_rate_Hz
    return velocity_from_position(record.position_m, fs, min(cutoff_Hz, 0.45 * fs))


@functools.lru_cache(maxsize=32)
def _lowpass_sos(cutoff_Hz: float, sample_rate_Hz: float, order: int) -> FloatArray:
    # Designing the filter costs more than applying it to a record; fits apply it to
    # every model response, hundreds of times, always with the same design.
    return signal.butter(order, cutoff_Hz / (0.5 * sample_rate_Hz), btype="low", output="sos")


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
    sos = _lowpass_sos(float(min(cutoff_Hz, 0.45 * sample_rate_Hz)), float(sample_rate_Hz), 4)
    padlen = min(values.size - 1, 3 * (2 * sos.shape[0] + 1) * 4)
    return signal.sosfiltfilt(sos, values, padlen=padlen, padtype="odd")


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
