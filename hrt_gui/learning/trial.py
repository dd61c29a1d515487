"""A prepared trial: a record made ready for learning once, and handed to every consumer.

A test record goes through the same steps before any method, check or plot can use it:
put it on the drive's time grid (:mod:`hrt_gui.learning.alignment.grid`, with its
velocity from :func:`hrt_gui.signals.filters.record_velocity`), build the target on that
grid, find the profiling window around the test
(:func:`~hrt_gui.learning.settings.profiling_window`), refuse a record that moves against
the target, find hit and break with the shared detector
(:func:`hrt_gui.signals.fracture.detect_fracture`) and measure the velocity errors of
eq. 35. :func:`prepare_trial` does all of that once and returns a
:class:`Trial`; the learning methods (:mod:`hrt_gui.learning.paper`,
:mod:`hrt_gui.learning.model_based`), the check before the shot
(:func:`hrt_gui.learning.model_based.forecast.check_before_shot`) and the GUI take the
trial instead of re-deriving any of it.

Two extents of the drive grid are prepared:

* ``extent="region"`` (the paper's methods): only the part of the grid around the test
  (:func:`~hrt_gui.learning.alignment.grid.align_region`), a few milliseconds per
  iteration even on a 10 s record.
* ``extent="full"`` (the model-based methods): the whole grid
  (:func:`~hrt_gui.learning.alignment.grid.align_record`), since the run-up is needed to
  measure its timing and to run the model from rest. With a model, the record is then
  read again on the run-up clock (:func:`~hrt_gui.learning.alignment.events.runup_shift`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from hrt_gui.errors import RecordContentError
from hrt_gui.learning.alignment.events import runup_shift
from hrt_gui.learning.alignment.grid import (
    AlignedRecord,
    AlignedRegion,
    align_record,
    align_region,
)
from hrt_gui.learning.paper.initial import target_on_grid
from hrt_gui.learning.safety.checks import window_mask
from hrt_gui.learning.settings import (
    METRIC_VELOCITY_CUTOFF_HZ,
    IterationSettings,
    profiling_window,
)
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record
from hrt_gui.signals.fracture import FractureEvents, detect_fracture
from hrt_gui.signals.metrics import trial_errors

#: The extents of the drive grid a trial can be prepared on (module docstring).
EXTENTS = ("region", "full")


@dataclass(frozen=True)
class Trial:
    """One measured test, on the drive's grid, with everything the learning needs.

    Attributes
    ----------
    aligned
        The record on the drive's grid: around the test (:class:`AlignedRegion`) or on
        the whole grid (:class:`AlignedRecord`); its velocity, force and position.
    target_m_s
        Target velocity on the same samples.
    window
        Profiling window, s (around the test, inside the record's span).
    mask
        Samples of ``aligned`` inside the window.
    operating_velocity_m_s
        Mean target over the window (the operating point of eq. 15 and 19).
    metrics
        e_max, e_mean of eq. 35 and the window of the samples they count (floats), on
        the paper's 500 Hz velocity whatever filter feeds the method.
    fracture
        Hit and break of the test on the grid (the shared detector): the test from hit
        to break, the break instant and its confidence.
    runup_shift_s, runup_found
        The run-up shift the record was read with (``extent="full"`` with event
        alignment), s, and whether a run-up from rest was found.
    """

    aligned: AlignedRegion | AlignedRecord
    target_m_s: FloatArray
    window: tuple[float, float]
    mask: FloatArray
    operating_velocity_m_s: float
    metrics: dict[str, float]
    fracture: FractureEvents
    runup_shift_s: float = 0.0
    runup_found: bool = False

    @property
    def extent(self) -> str:
        """ "full" on the whole drive grid, "region" around the test only."""
        return "full" if isinstance(self.aligned, AlignedRecord) else "region"

    @property
    def force_N(self) -> FloatArray:
        """Measured force on the grid, N (zero where the record does not reach)."""
        aligned = self.aligned
        if isinstance(aligned, AlignedRecord):
            return np.where(aligned.covered, aligned.force_N, 0.0)
        return aligned.force_N

    @property
    def test_mask(self) -> FloatArray:
        """Samples of the test itself, from the hit to the break (Figure 2's shading)."""
        t = self.aligned.time_s
        end = self.fracture.break_s if self.fracture.broke else float(t[-1])
        return (t >= self.fracture.hit_s) & (t <= end)


def check_direction(
    measured_m_s: FloatArray, target_m_s: FloatArray, test: FloatArray, source: str | None
) -> None:
    """Refuse a record that moves against the target during the test (``test`` mask).

    Raises
    ------
    RecordContentError
        If the mean measured and mean target velocity have opposite signs (or the
        record stands still against a moving target): a sign-convention mismatch.
    """
    measured_mean = float(np.mean(measured_m_s[test]))
    target_mean = float(np.mean(target_m_s[test]))
    if target_mean != 0.0 and measured_mean * target_mean <= 0.0:
        raise RecordContentError(
            f"during the test the record moves at {measured_mean:.3g} m/s against a target of"
            f" {target_mean:.3g} m/s: check the sign conventions (docs/learning.md)",
            source,
        )


def error_metrics(
    time_s: FloatArray,
    velocity_m_s: FloatArray,
    target_m_s: FloatArray,
    force_N: FloatArray,
    settings: IterationSettings,
    source: str | None,
) -> dict[str, float]:
    """Velocity errors of the test, floats: eq. 35 as written (``e_max_m_s``,
    ``e_mean_m_s``, ... of :func:`~hrt_gui.signals.metrics.velocity_errors`) and over the
    test itself, hit → break (``e_max_test_m_s``, ``e_mean_test_m_s``, the headline;
    :func:`~hrt_gui.signals.metrics.trial_errors`)."""
    errors = trial_errors(
        time_s, velocity_m_s, target_m_s, force_N, settings.force_threshold_N, source
    )
    metrics = {k: float(v) for k, v in errors.eq35.as_dict().items()}
    metrics["e_max_test_m_s"] = float(errors.hit_to_break.e_max_m_s)
    metrics["e_mean_test_m_s"] = float(errors.hit_to_break.e_mean_m_s)
    return metrics


def prepare_trial(
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
    target_time_s: FloatArray | None = None,
    *,
    extent: str = "region",
    model: PlantModel | None = None,
    event_alignment: bool = True,
) -> Trial:
    """Prepare the trial of ``record``, measured with ``drive`` (module docstring).

    Parameters
    ----------
    target_velocity_m_s
        A constant target (m/s), an array on the drive's grid, or with ``target_time_s``
        a profile to interpolate.
    settings
        The method's settings (:meth:`IterationSettings.for_method`): threshold, window,
        velocity filter, clock alignment.
    extent
        "region" or "full" (module docstring).
    model, event_alignment
        With ``extent="full"``, a model and ``event_alignment``: read the record on the
        run-up clock (the run-up shift against the model is added to the clock offset;
        without a run-up from rest the settings' clock is kept).

    Raises
    ------
    RecordContentError
        If the record has no test (force never above the threshold), does not overlap
        the drive, or moves against the target (a sign-convention mismatch).
    InputError
        If ``extent`` is not one of :data:`EXTENTS`.
    """
    if extent == "region":
        return _region_trial(drive, record, target_velocity_m_s, settings, target_time_s)
    if extent != "full":
        from hrt_gui.errors import InputError

        raise InputError(f"unknown trial extent {extent!r} (choose from {', '.join(EXTENTS)})")
    trial = _full_trial(drive, record, target_velocity_m_s, settings, target_time_s, None)
    if model is None or not event_alignment:
        return trial
    shift = runup_shift(
        model, drive.drive_V, trial.aligned, trial.window[0], trial.operating_velocity_m_s
    )
    if not shift.found:
        return trial
    shifted = _full_trial(
        drive,
        record,
        target_velocity_m_s,
        settings,
        target_time_s,
        trial.aligned.offset_s + shift.shift_s,
    )
    # The errors of the test are those of the record itself, whatever the clock.
    return replace(shifted, runup_shift_s=shift.shift_s, runup_found=True, metrics=trial.metrics)


def _trial(
    aligned: AlignedRegion | AlignedRecord,
    target: FloatArray,
    force: FloatArray,
    window: tuple[float, float],
    mask: FloatArray,
    metrics: dict[str, float],
    settings: IterationSettings,
    source: str | None,
) -> Trial:
    """The trial with its operating point and hit and break (the shared detector)."""
    return Trial(
        aligned=aligned,
        target_m_s=target,
        window=window,
        mask=mask,
        operating_velocity_m_s=float(np.mean(target[mask])),
        metrics=metrics,
        fracture=detect_fracture(aligned.time_s, force, settings.force_threshold_N, source),
    )


def _region_trial(
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
    target_time_s: FloatArray | None,
) -> Trial:
    """The trial around the test only (:func:`align_region`)."""

    def aligned_at(cutoff_Hz: float) -> AlignedRegion:
        return align_region(
            record,
            drive,
            align=settings.align,
            time_offset_s=settings.time_offset_s,
            velocity_cutoff_Hz=cutoff_Hz,
            force_threshold_N=settings.force_threshold_N,
            before_s=settings.window_before_s,
            after_s=settings.window_after_s,
        )

    aligned = aligned_at(settings.velocity_filter_Hz)
    if target_time_s is None and np.ndim(target_velocity_m_s) == 1:
        full = np.asarray(target_velocity_m_s, dtype=np.float64)
        if full.size != drive.n_samples:
            raise RecordContentError(
                f"target has {full.size} samples, the drive {drive.n_samples}", record.source
            )
        target = full[aligned.region].copy()
    else:
        target = target_on_grid(aligned.time_s, target_time_s, target_velocity_m_s)
    force = aligned.force_N
    window = profiling_window(aligned.time_s, force, settings, record.source)
    mask = window_mask(aligned.time_s, window)
    test = force > settings.force_threshold_N
    check_direction(aligned.velocity_m_s, target, test, record.source)
    metric_velocity = aligned.velocity_m_s
    if settings.velocity_filter_Hz != METRIC_VELOCITY_CUTOFF_HZ:
        # The record's errors are always those of eq. 35 on the paper's 500 Hz velocity,
        # whatever filter feeds the inverse model, so iterations stay comparable.
        metric_velocity = aligned_at(METRIC_VELOCITY_CUTOFF_HZ).velocity_m_s
    metrics = error_metrics(aligned.time_s, metric_velocity, target, force, settings, record.source)
    return _trial(aligned, target, force, window, mask, metrics, settings, record.source)


def _full_trial(
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
    target_time_s: FloatArray | None,
    offset_s: float | None,
) -> Trial:
    """The trial on the whole grid (:func:`align_record`), on the clock ``offset_s`` if given."""
    align = settings.align if offset_s is None else "time"
    offset = settings.time_offset_s if offset_s is None else offset_s
    aligned = align_record(
        record,
        drive,
        align=align,
        time_offset_s=offset,
        velocity_cutoff_Hz=settings.velocity_filter_Hz,
    )
    target = target_on_grid(aligned.time_s, target_time_s, target_velocity_m_s)
    force = np.where(aligned.covered, aligned.force_N, 0.0)
    window = profiling_window(aligned.time_s, force, settings, record.source)
    first, last = aligned.covered_span
    window = (max(window[0], first), min(window[1], last))
    mask = window_mask(aligned.time_s, window)
    test = mask & (force > settings.force_threshold_N)
    check_direction(aligned.velocity_m_s, target, test, record.source)
    covered = aligned.covered
    metric_velocity = aligned.velocity_m_s
    if settings.velocity_filter_Hz != METRIC_VELOCITY_CUTOFF_HZ:
        # The errors reported are those of eq. 35 on the 500 Hz velocity (as hrt metrics
        # and the paper's methods report them), whatever filter the update itself uses.
        metric_velocity = align_record(
            record,
            drive,
            align=align,
            time_offset_s=offset,
            velocity_cutoff_Hz=METRIC_VELOCITY_CUTOFF_HZ,
        ).velocity_m_s
    metrics = error_metrics(
        aligned.time_s[covered],
        metric_velocity[covered],
        target[covered],
        force[covered],
        settings,
        record.source,
    )
    return _trial(aligned, target, force, window, mask, metrics, settings, record.source)
