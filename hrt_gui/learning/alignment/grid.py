"""Bring a record from any source onto the time grid of the drive it was measured with.

A learning iteration compares what the machine did (the record) with what it was told
(the drive) sample by sample, so the record is first put on the drive's grid:

* **Velocity.** :func:`hrt_gui.signals.filters.record_velocity`: the record's velocity
  channel if it has one, else the LVDT position differentiated and zero-phase filtered
  (4th-order Butterworth, 500 Hz by default; the paper, Sections 2 and 4.2). This is done
  at the record's own rate, before resampling.
* **Clock.** With ``align="time"`` the record's time axis is taken to be the drive's clock
  (drive sample 0 at record time ``time_offset_s``, 0 by default). With ``align="drive"``
  the offset is found by least-squares matching of the record's drive channel with the
  drive (zero before the drive starts), to a fraction of a sample.
* **Rate.** Velocity, force and position are linearly interpolated onto the drive's grid.
  When the record is sampled faster than the drive, its force is first averaged over one
  drive interval (a centred moving average) so that load-cell ringing does not alias; a
  moving average does not overshoot, so a sudden fracture does not leave filter ringing
  above the force threshold (a Butterworth would, and would lengthen the test).
* **Length.** Only drive samples inside the record's span can belong to the test; the
  profiling window is kept inside that span.
* **Position offset.** Only position differences matter to the linear method; the
  nonlinear inverse uses the record's position as the piston displacement ``Y`` of eq. 30
  (``Y = 0`` at mid-stroke, the machine description's convention).

Sign conventions are those of :mod:`hrt_gui.record` (positive drive → positive velocity,
position increasing in the test direction, force > 0 when the specimen resists);
records with other conventions must be converted when they are imported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrt_gui.errors import RecordContentError
from hrt_gui.record import DriveSignal, FloatArray, Record
from hrt_gui.signals.filters import record_velocity, record_velocity_source


@dataclass(frozen=True)
class AlignedRecord:
    """A record resampled onto a drive's whole time grid.

    Attributes
    ----------
    time_s
        The drive's time axis.
    velocity_m_s, force_N, position_m
        The record's channels on that axis.
    covered
        True where the drive sample lies inside the record's time span.
    offset_s
        Record time minus drive time.
    velocity_source
        "velocity channel" or "position (zero-phase Butterworth N Hz)".
    source
        The record's source, for messages.
    """

    time_s: FloatArray
    velocity_m_s: FloatArray
    force_N: FloatArray
    position_m: FloatArray
    covered: FloatArray
    offset_s: float
    velocity_source: str
    source: str | None

    @property
    def dt_s(self) -> float:
        """Sample interval of the drive grid, s."""
        return float((self.time_s[-1] - self.time_s[0]) / (self.time_s.size - 1))

    @property
    def covered_span(self) -> tuple[float, float]:
        """First and last drive time covered by the record."""
        index = np.flatnonzero(self.covered)
        return float(self.time_s[index[0]]), float(self.time_s[index[-1]])


@dataclass(frozen=True)
class AlignedRegion:
    """A record resampled onto a drive's time grid, around its test only.

    Only the *region* of the drive grid around the test is computed (the profiling
    window, the nonlinear inverse's lead-in and lead-out, and the filter tails all lie
    inside it): on a 10 s record this keeps an iteration at a few milliseconds.

    Attributes
    ----------
    region
        The slice of the drive grid the arrays below cover.
    n_drive
        Number of samples of the whole drive.
    time_s
        The drive's time axis on the region.
    velocity_m_s, force_N, position_m
        The record's channels on that axis.
    offset_s
        Record time minus drive time.
    velocity_source
        "velocity channel" or "position (zero-phase Butterworth N Hz)".
    source
        The record's source, for messages.
    """

    region: slice
    n_drive: int
    time_s: FloatArray
    velocity_m_s: FloatArray
    force_N: FloatArray
    position_m: FloatArray
    offset_s: float
    velocity_source: str
    source: str | None

    @property
    def dt_s(self) -> float:
        """Sample interval of the drive grid, s."""
        return float((self.time_s[-1] - self.time_s[0]) / (self.time_s.size - 1))

    def embed(self, values: FloatArray) -> FloatArray:
        """A whole-drive array: ``values`` on the region, zero elsewhere."""
        out = np.zeros(self.n_drive)
        out[self.region] = values
        return out


def estimate_offset(record: Record, drive: DriveSignal) -> float:
    """Record time minus drive time, from the record's drive channel.

    Minimises ``Σ (w_record(t) - w_drive(t - offset))²`` over the record, the drive being
    0 V outside its span, with a parabolic refinement to a fraction of a sample.

    Raises
    ------
    RecordContentError
        If the drive channel of the record carries no feature to align on.
    """
    rate = drive.sample_rate_Hz
    start = float(record.time_s[0])
    n = int(np.floor((record.time_s[-1] - start) * rate)) + 1
    grid = start + np.arange(n) / rate
    r = np.interp(grid, record.time_s, record.drive_V)
    d = np.asarray(drive.drive_V, dtype=np.float64)
    scale = max(float(np.max(np.abs(d))), float(np.max(np.abs(r))))
    if scale == 0.0 or np.ptp(r) <= 1e-6 * scale:
        raise RecordContentError(
            "the record's drive channel is constant: nothing to align on"
            " (use time alignment with an explicit offset)",
            record.source,
        )
    # E(L) = Σ r_i² - 2 Σ r_i d_{i-L} + Σ_{i in record} d_{i-L}², for lags L at which the
    # drive's first sample sits at record sample L (L from -(len d - 1) to n - 1).
    from scipy import signal  # scipy.signal: ~1 s to import (scipy.stats), only when used

    cross = signal.correlate(r, d, mode="full", method="fft")
    energy = signal.correlate(np.ones(n), d * d, mode="full", method="fft")
    cost = float(np.dot(r, r)) - 2.0 * cross + energy
    # Demand an overlap of at least a quarter of the shorter signal.
    lags = np.arange(-(d.size - 1), n)
    overlap = np.minimum(lags + d.size, n) - np.maximum(lags, 0)
    cost = np.where(overlap >= max(2, min(n, d.size) // 4), cost, np.inf)
    best = int(np.argmin(cost))
    fraction = 0.0
    if 0 < best < cost.size - 1 and np.all(np.isfinite(cost[best - 1 : best + 2])):
        left, mid, right = cost[best - 1], cost[best], cost[best + 1]
        curvature = left - 2.0 * mid + right
        if curvature > 0:
            fraction = float(np.clip(0.5 * (left - right) / curvature, -0.5, 0.5))
    lag = lags[best] + fraction
    return start + lag / rate - float(drive.time_s[0])


#: Margin of the computed region beyond the profiling window on each side, s: covers the
#: nonlinear inverse's lead-in/out, the tails of L (eq. 28) and the velocity filter's.
REGION_MARGIN_S = 0.03


def align_region(
    record: Record,
    drive: DriveSignal,
    *,
    align: str = "time",
    time_offset_s: float = 0.0,
    velocity_cutoff_Hz: float = 500.0,
    force_threshold_N: float = 1000.0,
    before_s: float = 0.010,
    after_s: float = 0.005,
) -> AlignedRegion:
    """Resample ``record`` onto ``drive``'s time grid around its test (module docstring).

    Parameters
    ----------
    force_threshold_N, before_s, after_s
        The test (force above the threshold) and how far the profiling window reaches
        around it; the region computed is that window plus :data:`REGION_MARGIN_S`.

    Raises
    ------
    RecordContentError
        If the record and the drive do not overlap, the record has no test, or
        alignment by drive fails.
    """
    offset = estimate_offset(record, drive) if align == "drive" else float(time_offset_s)
    drive_t = np.asarray(drive.time_s, dtype=np.float64)
    record_t = record.time_s
    tolerance = 1e-6 * record.dt_s
    first = int(np.searchsorted(drive_t + offset, record_t[0] - tolerance, side="left"))
    last = int(np.searchsorted(drive_t + offset, record_t[-1] + tolerance, side="right")) - 1
    if last - first < 1:
        raise RecordContentError(
            f"record spans {record_t[0]:.6g}–{record_t[-1]:.6g} s but the drive,"
            f" offset by {offset:.6g} s, spans {drive_t[0] + offset:.6g}–"
            f"{drive_t[-1] + offset:.6g} s: no overlap",
            record.source,
        )
    same_grid = (
        record.n_samples == drive.n_samples
        and abs(record.dt_s - drive.dt_s) <= 1e-9 * drive.dt_s
        and abs(record_t[0] - drive_t[0] - offset) <= tolerance
    )
    force = np.asarray(record.force_N, dtype=np.float64)
    if same_grid:
        force_grid = force
    else:
        width = round(record.sample_rate_Hz / drive.sample_rate_Hz)
        if width >= 2:
            from scipy import ndimage

            force = ndimage.uniform_filter1d(force, size=width, mode="nearest")
        force_grid = np.zeros(drive_t.size)
        force_grid[first : last + 1] = np.interp(
            drive_t[first : last + 1] + offset, record_t, force
        )
    loaded = np.flatnonzero(force_grid[first : last + 1] > force_threshold_N)
    if loaded.size == 0:
        peak = float(np.max(record.force_N))
        raise RecordContentError(
            f"no force above the threshold of {force_threshold_N:g} N (peak {peak:.4g} N)",
            record.source,
        )
    dt = drive.dt_s
    lo = max(first, first + int(loaded[0]) - math.ceil((before_s + REGION_MARGIN_S) / dt))
    hi = min(last, first + int(loaded[-1]) + math.ceil((after_s + REGION_MARGIN_S) / dt))
    region = slice(lo, hi + 1)
    query = drive_t[region] + offset
    # The record's samples under the region, plus 10 ms for the velocity filter to settle.
    pad = 0.010
    k0 = max(0, int(np.searchsorted(record_t, query[0] - pad)) - 1)
    k1 = min(record.n_samples, int(np.searchsorted(record_t, query[-1] + pad)) + 2)
    velocity = record_velocity(record, velocity_cutoff_Hz, samples=slice(k0, k1))
    note = record_velocity_source(record, velocity_cutoff_Hz)
    if same_grid:
        position = np.asarray(record.position_m[region], dtype=np.float64)
        velocity_region = velocity[lo - k0 : hi + 1 - k0]
    else:
        position = np.interp(query, record_t, record.position_m)
        velocity_region = np.interp(query, record_t[k0:k1], velocity)
    return AlignedRegion(
        region=region,
        n_drive=drive.n_samples,
        time_s=drive_t[region].copy(),
        velocity_m_s=velocity_region,
        force_N=np.array(force_grid[region], dtype=np.float64),
        position_m=position,
        offset_s=offset,
        velocity_source=note,
        source=record.source,
    )


def align_record(
    record: Record,
    drive: DriveSignal,
    *,
    align: str = "time",
    time_offset_s: float = 0.0,
    velocity_cutoff_Hz: float = 500.0,
) -> AlignedRecord:
    """Resample ``record`` onto ``drive``'s whole time grid (see the module docstring).

    The learning methods use the faster :func:`align_region`; this whole-grid form is for
    callers that need the run-up as well (event alignment, plots).

    Raises
    ------
    RecordContentError
        If the record and the drive do not overlap, or alignment by drive fails.
    """
    velocity = record_velocity(record, velocity_cutoff_Hz)
    note = record_velocity_source(record, velocity_cutoff_Hz)
    offset = estimate_offset(record, drive) if align == "drive" else float(time_offset_s)
    force = np.asarray(record.force_N, dtype=np.float64)
    width = round(record.sample_rate_Hz / drive.sample_rate_Hz)
    if width >= 2:
        from scipy import ndimage

        force = ndimage.uniform_filter1d(force, size=width, mode="nearest")
    query = np.asarray(drive.time_s, dtype=np.float64) + offset
    tolerance = 1e-6 * record.dt_s
    covered = (query >= record.time_s[0] - tolerance) & (query <= record.time_s[-1] + tolerance)
    if np.count_nonzero(covered) < 2:
        raise RecordContentError(
            f"record spans {record.time_s[0]:.6g}–{record.time_s[-1]:.6g} s but the drive,"
            f" offset by {offset:.6g} s, spans {query[0]:.6g}–{query[-1]:.6g} s: no overlap",
            record.source,
        )
    return AlignedRecord(
        time_s=np.asarray(drive.time_s, dtype=np.float64).copy(),
        velocity_m_s=np.interp(query, record.time_s, velocity),
        force_N=np.interp(query, record.time_s, force),
        position_m=np.interp(query, record.time_s, record.position_m),
        covered=covered,
        offset_s=offset,
        velocity_source=note,
        source=record.source,
    )
