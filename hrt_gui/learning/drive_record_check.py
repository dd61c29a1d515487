"""Does a record belong to the drive it is said to be measured with? Checked before learning.

Every learning step (paper Sections 4.2 and 5.2: eq. 26–28 add the measured velocity
error, through the inverse model, to *the drive that produced it*) is only meaningful when
the record was made with that drive. A record of another test (another target, another
iteration) is accepted by the arithmetic without complaint and gives a drive that is
confidently wrong: a 5 m/s drive learnt from a 2.5 m/s record forecasts a small error and
plays 3.2 m/s. :func:`check_drive_record` compares the pair before anything is computed:

* **Drive channel.** Records carry the drive that was played (:class:`~hrt_gui.record.Record`
  ``drive_V``). A real controller's record may start at another instant and be sampled at
  another rate than the drive file, so the lag (record time minus drive time) is found
  first: least squares over whole drive samples by FFT cross-correlation (the drive being
  0 V before it starts, as the valve sees it), bounded to ``±max_lag_s`` around the offset
  the iteration assumes, then refined to a fraction of a sample by a bounded scalar
  minimisation on the record's own samples. Then every record sample inside the drive's
  span must lie within the range the drive takes over 1½–2 drive intervals either side
  of the aligned instant (which covers a hold-or-interpolate playback and the residual
  lag) widened by the tolerance below.
* **Tolerance** (:func:`drive_tolerance`): ``N_LSB`` steps of a 16-bit converter over
  ±full scale (``LSB = 2·FS / 2¹⁶``, 0.31 mV at 10 V): ½ LSB each for the drive file's
  int16 samples (RPC III), the controller's D/A and the A/D that logs the drive channel,
  and 2½ LSB for resampling a quantised signal onto another rate — plus ``N_SIGMA`` times
  the drive channel's own noise, estimated robustly from its second differences (MAD; a
  drive is smooth, so its second differences are noise except at a few knots). The
  noise term is capped at :data:`MAX_NOISE_FRACTION` of full scale so that a channel too
  noisy to tell drives apart is refused rather than waved through.
* **Metadata**, where both sides have them: the target velocity of the record
  (``target_velocity_m_s``) against the drive's; ``drive_sample_rate_Hz`` and
  ``drive_n_samples`` of the record, and ``sample_rate_Hz`` and ``n_samples`` of the
  drive, against the drive's actual samples.
* **Coverage.** The profiling window (the test, force above the threshold, widened by the
  settings' before/after, paper Section 5.2; clipped to the drive) must lie inside the
  part of the drive the record covers.

The lag search runs only when the pair does not match at the offset the iteration
assumes (``time_offset_s`` for time alignment, 0 otherwise): a matching pair costs one
pass over the record (about a millisecond for 10⁵ samples).

A mismatch refuses the pair (:class:`DriveRecordMismatch`, an
:class:`~hrt_gui.errors.InputError`: the CLI exits 2, the GUI shows a red banner). A record
whose drive channel is all zero (a controller that does not log it) cannot be checked: a
warning, not a refusal; so is a record that matches only at another offset than the one a
time-aligned iteration assumes (the iteration would misalign it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.record import DriveSignal, FloatArray, Record
from hrt_gui.signals.running import running_max, running_min

#: Quantisation budget of the drive channel, in LSB of a 16-bit ±full-scale converter
#: (module docstring: ½ file + ½ D/A + ½ logging A/D + 2½ resampling).
N_LSB = 4.0
#: Multiple of the drive channel's estimated noise (σ) added to the tolerance: a sample
#: beyond 6σ occurs with probability 2·10⁻⁹, so a million-sample record of a matching pair
#: is refused by chance with probability 2·10⁻³.
N_SIGMA = 6.0
#: Largest noise term, as a fraction of full scale (50 mV at 10 V).
MAX_NOISE_FRACTION = 0.005
#: Default bound of the lag search around the offset the iteration assumes, s.
DEFAULT_MAX_LAG_S = 0.5
#: Default full scale when neither the caller nor the drive's metadata gives one, V.
DEFAULT_FULL_SCALE_V = 10.0
#: Relative tolerance of the metadata comparisons (target velocity, sample rate).
METADATA_RTOL = 1e-3

STATUSES = ("ok", "warning", "refused")


class DriveRecordMismatch(InputError):
    """The record was not made with the drive it is paired with (nothing was computed).

    Attributes
    ----------
    check
        The :class:`DriveRecordCheck` that refused the pair.
    """

    def __init__(self, check: DriveRecordCheck) -> None:
        self.check = check
        super().__init__(check.message())


@dataclass(frozen=True)
class DriveRecordCheck:
    """Outcome of :func:`check_drive_record`.

    Attributes
    ----------
    status
        "ok", "warning" (the pair may be used, see ``reasons``) or "refused".
    reasons
        What is wrong (refusals first), one phrase each; empty when ok.
    lag_s
        Record time minus drive time found from the drive channel, s (None when the
        record has no drive channel or no feature to align on).
    max_difference_V
        Largest distance of the record's drive channel from the drive beyond what
        resampling explains, V (None when not compared).
    at_time_s
        Drive time of that largest difference, s.
    tolerance_V
        The tolerance the difference was held against, V.
    drive_source, record_source
        Names of the two inputs, for messages.
    """

    status: str
    reasons: tuple[str, ...] = ()
    lag_s: float | None = None
    max_difference_V: float | None = None
    at_time_s: float | None = None
    tolerance_V: float = math.nan
    drive_source: str = "the drive"
    record_source: str = "the record"
    warnings: tuple[str, ...] = field(default=(), repr=False)

    @property
    def ok(self) -> bool:
        """True when nothing at all was found."""
        return self.status == "ok"

    @property
    def refused(self) -> bool:
        """True when the pair must not be learnt from."""
        return self.status == "refused"

    def message(self) -> str:
        """One line naming both inputs and every reason."""
        if self.status == "ok":
            return (
                f"record {self.record_source} matches drive {self.drive_source}"
                f" (drive channel within {self.tolerance_V:.3g} V)"
            )
        head = (
            f"record {self.record_source} was not made with drive {self.drive_source}"
            if self.refused
            else f"record {self.record_source} with drive {self.drive_source}"
        )
        return f"{head}: {'; '.join(self.reasons)}"

    def raise_if_refused(self) -> DriveRecordCheck:
        """Raise :class:`DriveRecordMismatch` when refused; return self otherwise."""
        if self.refused:
            raise DriveRecordMismatch(self)
        return self

    def to_dict(self) -> dict[str, Any]:
        """Plain form for JSON summaries."""
        return {
            "status": self.status,
            "reasons": list(self.reasons),
            "lag_s": self.lag_s,
            "max_difference_V": self.max_difference_V,
            "at_time_s": self.at_time_s,
            "tolerance_V": self.tolerance_V,
        }


def lsb_V(full_scale_V: float) -> float:
    """One step of a 16-bit converter over ±``full_scale_V``, V."""
    return 2.0 * float(full_scale_V) / 65536.0


def channel_noise_V(values: FloatArray) -> float:
    """Robust noise σ of a smooth channel from its second differences (MAD), V.

    For white noise of σ the second difference has σ·√6; the median absolute deviation
    ignores the few knots where the signal itself bends.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.size < 5:
        return 0.0
    # Every k-th second difference: a median of 10⁵ values is as good as of 10⁷.
    second = np.diff(values, 2)[:: max(1, values.size // 100_000)]
    mad = float(np.median(np.abs(second - np.median(second))))
    return mad / 0.6744897501960817 / math.sqrt(6.0)


def drive_tolerance(full_scale_V: float, noise_V: float = 0.0) -> float:
    """The drive-channel tolerance of the module docstring, V."""
    noise = min(N_SIGMA * max(0.0, float(noise_V)), MAX_NOISE_FRACTION * float(full_scale_V))
    return N_LSB * lsb_V(full_scale_V) + noise


def _full_scale(drive: DriveSignal, full_scale_V: float | None) -> float:
    if full_scale_V is not None:
        return float(full_scale_V)
    try:
        value = float(drive.metadata.get("drive_full_scale_V", ""))
    except ValueError:
        value = math.nan
    return value if math.isfinite(value) and value > 0 else DEFAULT_FULL_SCALE_V


def _number(metadata: dict[str, str], key: str) -> float | None:
    try:
        value = float(metadata[key])
    except (KeyError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _metadata_reasons(drive: DriveSignal, record: Record) -> list[str]:
    """Disagreements between the pair's metadata and the drive's samples."""
    reasons = []
    drive_target = _number(drive.metadata, "target_velocity_m_s")
    record_target = _number(record.metadata, "target_velocity_m_s")
    if (
        drive_target is not None
        and record_target is not None
        and not math.isclose(drive_target, record_target, rel_tol=METADATA_RTOL, abs_tol=1e-6)
    ):
        reasons.append(
            f"target velocity {record_target:g} m/s in the record, {drive_target:g} m/s"
            " in the drive"
        )
    checks = (
        (drive.metadata, "sample_rate_Hz", drive.sample_rate_Hz, "drive's metadata", "Hz"),
        (record.metadata, "drive_sample_rate_Hz", drive.sample_rate_Hz, "record's metadata", "Hz"),
        (drive.metadata, "n_samples", drive.n_samples, "drive's metadata", "samples"),
        (record.metadata, "drive_n_samples", drive.n_samples, "record's metadata", "samples"),
    )
    for metadata, key, actual, where, unit in checks:
        stated = _number(metadata, key)
        if stated is not None and not math.isclose(stated, actual, rel_tol=METADATA_RTOL):
            reasons.append(f"{key} = {stated:g} {unit} in the {where}, the drive has {actual:g}")
    return reasons


def _record_on_drive_rate(record: Record, rate_Hz: float) -> tuple[float, FloatArray]:
    """The record's drive channel on a grid of the drive's rate from the record's start."""
    start = float(record.time_s[0])
    n = int(np.floor((record.time_s[-1] - start) * rate_Hz + 1e-9)) + 1
    grid = start + np.arange(n) / rate_Hz
    return start, np.interp(grid, record.time_s, record.drive_V)


def coarse_lag(record: Record, drive: DriveSignal, prior_s: float, max_lag_s: float) -> float:
    """Least-squares lag over whole drive samples within ``prior_s ± max_lag_s``, s.

    Minimises ``Σ (w_record(t) - w_drive(t - lag))²`` with the drive 0 V outside its span
    (the cost expanded into FFT cross-correlations, as
    :func:`hrt_gui.learning.alignment.grid.estimate_offset`), over lags with at least a quarter
    of the shorter signal in common.
    """
    rate = drive.sample_rate_Hz
    start, r = _record_on_drive_rate(record, rate)
    d = np.asarray(drive.drive_V, dtype=np.float64)
    n = r.size
    from scipy import signal  # scipy.signal: ~1 s to import (scipy.stats), only when used

    cross = signal.correlate(r, d, mode="full", method="fft")
    energy = signal.correlate(np.ones(n), d * d, mode="full", method="fft")
    cost = float(np.dot(r, r)) - 2.0 * cross + energy
    lags = np.arange(-(d.size - 1), n)
    offsets = start + lags / rate - float(drive.time_s[0])
    overlap = np.minimum(lags + d.size, n) - np.maximum(lags, 0)
    allowed = (overlap >= max(2, min(n, d.size) // 4)) & (
        np.abs(offsets - prior_s) <= max_lag_s + 0.5 / rate
    )
    if not np.any(allowed):
        return float(prior_s)
    best = int(np.argmin(np.where(allowed, cost, np.inf)))
    return float(offsets[best])


def _expected(drive: DriveSignal, times_s: FloatArray) -> FloatArray:
    """The drive at drive times ``times_s``: 0 V before it starts, held after it ends."""
    d = drive.drive_V
    return np.interp(times_s, drive.time_s, d, left=0.0, right=float(d[-1]))


#: Record samples the fine lag search uses at most: those where the drive changes most
#: (a flat stretch says nothing about the lag), so a long record costs no more than a short.
REFINE_SAMPLES = 20_000


def _padded_envelope(drive: DriveSignal) -> tuple[FloatArray, FloatArray]:
    """Max and min of the drive over two samples either side, on ``[0 V, drive, last]``."""
    d = np.asarray(drive.drive_V, dtype=np.float64)
    padded = np.concatenate(([0.0], d, [d[-1]]))
    return running_max(padded, 5), running_min(padded, 5)


def _positions(drive: DriveSignal, times_s: FloatArray) -> FloatArray:
    """Fractional indices of drive times into the padded drive of :func:`_padded_envelope`."""
    return (times_s - float(drive.time_s[0])) / drive.dt_s + 1.0


def refine_lag(record: Record, drive: DriveSignal, lag_s: float) -> float:
    """The lag to a fraction of a sample: bounded least squares within one drive interval.

    Only the :data:`REFINE_SAMPLES` record samples where the drive changes most enter
    the sum.
    """
    dt = drive.dt_s
    aligned = record.time_s - lag_s
    use = np.flatnonzero((aligned >= drive.time_s[0] - 2 * dt) & (aligned <= drive.time_s[-1]))
    if use.size < 3:
        return lag_s
    high, low = _padded_envelope(drive)
    index = np.clip(np.rint(_positions(drive, aligned[use])).astype(np.int64), 0, high.size - 1)
    width = high[index] - low[index]
    if use.size > REFINE_SAMPLES:
        use = use[np.argpartition(width, -REFINE_SAMPLES)[-REFINE_SAMPLES:]]
    times = record.time_s[use]
    values = record.drive_V[use]

    def cost(lag: float) -> float:
        return float(np.sum((values - _expected(drive, times - lag)) ** 2))

    from scipy import optimize  # imports scipy.stats too: only for the fine search

    found = optimize.minimize_scalar(
        cost, bounds=(lag_s - dt, lag_s + dt), method="bounded", options={"xatol": 1e-3 * dt}
    )
    # The bounded search can settle on a flat stretch; never worse than the start point.
    return float(found.x) if cost(float(found.x)) <= cost(lag_s) else lag_s


def compare(record: Record, drive: DriveSignal, lag_s: float) -> tuple[float, float | None, int]:
    """Largest distance of the record's drive channel from the drive's envelope.

    The envelope at a record sample is the range of the drive over the two drive samples
    either side of the one nearest the aligned instant (0 V before the drive's start
    included), at least 1½ drive intervals either way: a playback that holds rather than
    interpolates, or a residual lag below a sample, does not count as a difference.

    Returns
    -------
    (max_difference_V, at_drive_time_s, samples_compared)
    """
    high, low = _padded_envelope(drive)
    dt = drive.dt_s
    t0, t1 = float(drive.time_s[0]), float(drive.time_s[-1])
    tol = 1e-6 * dt
    # Record times are increasing: the samples inside the drive's span are one slice.
    k0 = int(np.searchsorted(record.time_s, t0 + lag_s - tol, side="left"))
    k1 = int(np.searchsorted(record.time_s, t1 + lag_s + tol, side="right"))
    if k1 <= k0:
        return math.nan, None, 0
    times = record.time_s[k0:k1]
    index = np.rint(_positions(drive, times - lag_s)).astype(np.intp)
    np.clip(index, 0, high.size - 1, out=index)
    values = record.drive_V[k0:k1]
    excess = np.maximum(values - high[index], low[index] - values)
    worst = int(np.argmax(excess))
    return max(float(excess[worst]), 0.0), float(times[worst]) - lag_s, k1 - k0


def _coverage_reason(
    record: Record, drive: DriveSignal, lag_s: float, settings: Any | None
) -> str | None:
    """Why the record does not cover the profiling window, or None."""
    threshold = float(getattr(settings, "force_threshold_N", 1000.0))
    before = float(getattr(settings, "window_before_s", 0.010))
    after = float(getattr(settings, "window_after_s", 0.005))
    loaded = np.flatnonzero(record.force_N > threshold)
    if loaded.size == 0:
        return None  # no test: the learning step says so itself
    first = float(record.time_s[loaded[0]]) - lag_s
    last = float(record.time_s[loaded[-1]]) - lag_s
    drive_start, drive_end = float(drive.time_s[0]), float(drive.time_s[-1])
    window = (max(drive_start, first - before), min(drive_end, last + after))
    covered = (
        max(drive_start, float(record.time_s[0]) - lag_s),
        min(drive_end, float(record.time_s[-1]) - lag_s),
    )
    slack = drive.dt_s
    if window[0] < covered[0] - slack or window[1] > covered[1] + slack:
        return (
            f"the record covers t = {covered[0] * 1e3:.1f}–{covered[1] * 1e3:.1f} ms of the"
            f" drive, not the whole profiling window {window[0] * 1e3:.1f}–"
            f"{window[1] * 1e3:.1f} ms"
        )
    return None


def check_drive_record(
    drive: DriveSignal,
    record: Record,
    settings: Any | None = None,
    *,
    full_scale_V: float | None = None,
    max_lag_s: float = DEFAULT_MAX_LAG_S,
    tolerance_V: float | None = None,
    drive_name: str | None = None,
    record_name: str | None = None,
) -> DriveRecordCheck:
    """Check that ``record`` was made with ``drive`` (module docstring).

    Parameters
    ----------
    drive, record
        The drive played and the record said to be measured with it.
    settings
        :class:`~hrt_gui.learning.settings.IterationSettings` (force threshold, window
        before/after, ``align`` and ``time_offset_s``); defaults when None.
    full_scale_V
        Drive full scale, V (default: the drive's metadata ``drive_full_scale_V``, else
        10 V).
    max_lag_s
        Bound of the lag search around the assumed offset, s.
    tolerance_V
        Override of the derived drive-channel tolerance, V.
    drive_name, record_name
        Names used in messages (default: the inputs' sources).

    Returns
    -------
    DriveRecordCheck
        Never raises for a mismatch; call :meth:`DriveRecordCheck.raise_if_refused`.
    """
    drive_label = drive_name or drive.source or "(unnamed drive)"
    record_label = record_name or record.source or "(unnamed record)"
    fs = _full_scale(drive, full_scale_V)
    align = str(getattr(settings, "align", "time"))
    prior = float(getattr(settings, "time_offset_s", 0.0)) if align == "time" else 0.0
    refusals = _metadata_reasons(drive, record)
    warnings: list[str] = []
    r = np.asarray(record.drive_V, dtype=np.float64)
    floor = N_LSB * lsb_V(fs)
    tol = float(tolerance_V) if tolerance_V is not None else floor
    lag: float | None = None
    difference: float | None = None
    at_time: float | None = None
    if float(np.max(np.abs(r))) <= floor:
        warnings.append(
            "the record has no drive channel (all 0 V): could not check that it was made"
            " with this drive"
        )
        coverage_lag = prior
    else:
        # The offset the iteration assumes first: when the pair matches there (the usual
        # case) no lag search is needed, and the check costs one pass over the record.
        lag = prior
        difference, at_time, compared = compare(record, drive, prior)
        if tolerance_V is None and (compared == 0 or difference > tol):
            # The noise term only matters once the quantisation budget is exceeded.
            tol = drive_tolerance(fs, channel_noise_V(r))
        if (compared == 0 or difference > tol) and float(np.ptp(r)) > tol:
            # A constant channel has nothing to align on; otherwise search the lag.
            found = refine_lag(record, drive, coarse_lag(record, drive, prior, max_lag_s))
            found_difference, found_at, found_compared = compare(record, drive, found)
            if found_compared > 0 and (compared == 0 or found_difference < difference):
                lag, difference, at_time, compared = (
                    found,
                    found_difference,
                    found_at,
                    found_compared,
                )
        coverage_lag = lag
        if compared == 0:
            refusals.append(
                f"the record does not overlap the drive (record time minus drive time"
                f" {lag * 1e3:.3f} ms)"
            )
        elif difference > tol:
            refusals.append(
                f"drive channel differs by {difference:.3g} V at t = {at_time * 1e3:.1f} ms"
                f" (tolerance {tol:.2g} V, record time minus drive time {lag * 1e3:.3f} ms)"
            )
        elif align == "time" and lag != prior:
            warnings.append(
                f"the record matches the drive {(lag - prior) * 1e3:.3f} ms later than the"
                " time alignment assumes: align by the drive channel (--align drive) or"
                f" give the offset (--time-offset {lag:.6g})"
            )
    coverage = _coverage_reason(record, drive, coverage_lag, settings)
    if coverage is not None:
        refusals.append(coverage)
    status = "refused" if refusals else "warning" if warnings else "ok"
    return DriveRecordCheck(
        status=status,
        reasons=(*refusals, *warnings),
        lag_s=lag,
        max_difference_V=difference,
        at_time_s=at_time,
        tolerance_V=tol,
        drive_source=drive_label,
        record_source=record_label,
        warnings=tuple(warnings),
    )


def ensure_drive_record(
    drive: DriveSignal, record: Record, settings: Any | None = None, **options: Any
) -> DriveRecordCheck:
    """:func:`check_drive_record`, raising :class:`DriveRecordMismatch` when refused."""
    return check_drive_record(drive, record, settings, **options).raise_if_refused()
