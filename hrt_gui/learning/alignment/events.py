"""Event alignment: index what is learned to the impact and to displacement, not to the clock.

The paper's learning methods index the correction by elapsed time from the start of the
drive. Two things break that in practice (Section 2: "the specimen is hit slightly
earlier at 41 ms [...] mounting tolerances and the slight acceleration of the actuator
shortly before impact"; Section 7: "control of drive signal corrections by displacement
rather than elapsed time [...] eliminates errors caused by different run-up times"):

* **Run-up timing.** When the valve starts a little late (controller timing, pilot
  stage), the whole test — run-up, impact, fracture — happens later on the logged time
  base, while the record's drive channel still shows the commanded drive. A correction
  learnt on the record's clock then lands that much off. :func:`runup_shift` measures the
  shift from the run-up itself: the instants at which the measured velocity passes 20, 35,
  50, 65 and 80 % of its pre-test plateau, against the same instants of the identified
  model's run-up (:func:`hrt_gui.model.linear_plant.simulate_linear` from rest). The
  record is then read on the drive's clock shifted by that amount. Because the shift is
  measured against the *model*, a constant error of the identified dead time is taken out
  at the same time: on the shifted clock the record looks as if the plant had the
  model's delay, which is what an inverse-model update assumes.
* **Impact instant.** The grips take the specimen at a *position* (the slack adaptor),
  so a drive that speeds up or slows down the run-up moves the impact in time.
  :func:`predict_impact_time` forecasts the next run's impact from the measured run-up
  position plus the model's position change under the new drive, and the instant at which
  that reaches the grip position found in the record (:func:`detect_impact`). A
  correction learnt for the old impact instant is moved to the new one by
  :func:`shift_correction` (used by :func:`event_aligned_change`).
* **Displacement-indexed specimen.** :class:`SpecimenMap` is the measured force as a
  function of piston position (grip position, loading curve, break position), so a model
  can say where the force of the next run will be once its motion is known. The
  model-based method (:mod:`hrt_gui.learning.model_based`) closes that loop inside its
  forecast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrt_gui.errors import RecordContentError
from hrt_gui.learning.alignment.grid import AlignedRecord
from hrt_gui.model.linear_plant import simulate_linear
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray
from hrt_gui.signals.fracture import detect_fracture

#: Velocity levels (fractions of the pre-test plateau) whose passing times give the shift.
RUNUP_LEVELS = (0.2, 0.35, 0.5, 0.65, 0.8)
#: Largest run-up shift searched for, s (a drive started more than this late is a setup error).
MAX_RUNUP_SHIFT_S = 0.01


@dataclass(frozen=True)
class Impact:
    """The impact of one test, found in its force record.

    Hit and break are those of the shared detector,
    :func:`hrt_gui.signals.fracture.detect_fracture`.

    Attributes
    ----------
    time_s
        Instant at which the force rises through the threshold (the hit), interpolated
        between samples (eq. 35's test start).
    index
        First loaded sample (the sample after the hit).
    position_m
        Piston position at that instant (the grip position plus the few µm the specimen
        stretches up to the threshold force).
    break_index
        Last loaded sample before the fracture; without a fracture (``broke`` false) the
        last sample above the threshold.
    break_position_m
        Position at ``break_index``.
    end_time_s
        Last instant with force above the threshold (fracture ringing included).
    confidence
        The detector's confidence in the break, 0-1 (0 without a fracture).
    broke
        Whether a fracture was found.
    """

    time_s: float
    index: int
    position_m: float
    break_index: int
    break_position_m: float
    end_time_s: float
    confidence: float = 0.0
    broke: bool = False


def detect_impact(
    time_s: FloatArray,
    force_N: FloatArray,
    position_m: FloatArray,
    threshold_N: float = 1000.0,
    source: str | None = None,
) -> Impact:
    """Find impact, fracture and end of a test in a record on any time grid.

    Raises
    ------
    RecordContentError
        If the force never exceeds the threshold.
    """
    t = np.asarray(time_s, dtype=np.float64)
    f = np.asarray(force_N, dtype=np.float64)
    y = np.asarray(position_m, dtype=np.float64)
    above = np.flatnonzero(f > threshold_N)
    if above.size == 0:
        raise RecordContentError(
            f"no force above the threshold of {threshold_N:g} N: no impact to align on", source
        )
    events = detect_fracture(t, f, threshold_N, source)
    first = min(events.hit_index + 1, f.size - 1)
    last = int(above[-1])
    fracture = events.break_index if events.broke else last
    return Impact(
        time_s=events.hit_s,
        index=first,
        position_m=float(np.interp(events.hit_s, t, y)),
        break_index=fracture,
        break_position_m=float(y[fracture]),
        end_time_s=float(t[last]),
        confidence=events.confidence,
        broke=events.broke,
    )


@dataclass(frozen=True)
class SpecimenMap:
    """Specimen force as a function of piston position, from one measured test.

    ``force(Y)`` follows the measured loading curve against the position ``Y`` (m) up to
    the break position, is zero beyond it (the specimen is broken), and zero before the
    grip position. When the piston moves back, the force unloads elastically with the
    initial stiffness. ``post_break_s`` is how long the load cell kept ringing above the
    threshold after the fracture in the measured test; a forecast of the next test counts
    that long after its own fracture as test time (eq. 35). ``break_split`` 1 lets the
    sample at which a forecast passes the break position carry the load for the part of
    its step before it (:func:`~hrt_gui.learning.model_based.coupled_linear.specimen_force`);
    0, the default, drops it at that sample.
    """

    position_m: FloatArray
    force_N: FloatArray
    grip_position_m: float
    break_position_m: float
    unload_stiffness_N_m: float
    post_break_s: float
    threshold_N: float
    break_split: float = 0.0

    def scaled(
        self, factor: float, grip_offset_m: float = 0.0, elongation_factor: float = 1.0
    ) -> SpecimenMap:
        """The map of a specimen ``factor`` times as strong, mounted ``grip_offset_m`` later.

        ``elongation_factor`` stretches the curve in position (a specimen that breaks at
        that many times the elongation).

        The forces are scaled at the same positions — a wider or narrower specimen of
        the same material: the same elongation at break, the same shape of the curve.
        """
        shift = float(grip_offset_m)
        base = self.grip_position_m
        stretch = float(elongation_factor)
        return SpecimenMap(
            position_m=base + shift + stretch * (self.position_m - base),
            force_N=self.force_N * factor,
            grip_position_m=base + shift,
            break_position_m=base + shift + stretch * (self.break_position_m - base),
            unload_stiffness_N_m=self.unload_stiffness_N_m * factor / stretch,
            post_break_s=self.post_break_s,
            threshold_N=self.threshold_N,
            break_split=self.break_split,
        )

    def force(self, position_m: FloatArray) -> FloatArray:
        """Force (N) along a monotone run of positions (no unloading; for plots and checks)."""
        y = np.asarray(position_m, dtype=np.float64)
        out = np.interp(y, self.position_m, self.force_N, left=0.0, right=0.0)
        return np.where(y > self.break_position_m, 0.0, out)


def specimen_map(
    aligned: AlignedRecord, threshold_N: float = 1000.0, *, smooth_samples: int = 3
) -> SpecimenMap:
    """Build the :class:`SpecimenMap` of the test in an aligned record.

    The loading curve runs from the last sample below 10 % of the threshold before the
    impact to the fracture (:func:`detect_impact`). Positions are made strictly increasing
    (a piston that stalls under load repeats positions; the force there is averaged), and
    the force is smoothed over ``smooth_samples`` to take out most of the load-cell ringing,
    which the piston does not feel.
    """
    force = np.asarray(aligned.force_N, dtype=np.float64)
    force = np.where(aligned.covered, force, 0.0)
    position = np.asarray(aligned.position_m, dtype=np.float64)
    impact = detect_impact(aligned.time_s, force, position, threshold_N, aligned.source)
    start = impact.index
    while start > 0 and force[start - 1] > 0.1 * threshold_N:
        start -= 1
    start = max(0, start - 1)
    stop = max(impact.break_index, impact.index + 1)
    y = np.maximum.accumulate(position[start : stop + 1])
    f = force[start : stop + 1].copy()
    if smooth_samples > 1 and f.size > smooth_samples:
        kernel = np.ones(smooth_samples) / smooth_samples
        f[1:-1] = np.convolve(f, kernel, mode="same")[1:-1]
    keep_y, inverse = np.unique(y, return_inverse=True)
    keep_f = np.bincount(inverse, weights=f) / np.bincount(inverse)
    keep_f[0] = min(keep_f[0], 0.0) if keep_f.size > 1 else keep_f[0]
    if keep_y.size < 2:
        keep_y = np.array([impact.position_m, impact.position_m + 1e-6])
        keep_f = np.array([0.0, float(force[impact.index])])
    rising = np.flatnonzero(keep_f > 0.5 * keep_f.max())
    knee = int(rising[0]) if rising.size else keep_f.size - 1
    span = max(keep_y[knee] - keep_y[0], 1e-9)
    stiffness = float(max(keep_f[knee] - keep_f[0], threshold_N) / span)
    post = max(0.0, impact.end_time_s - float(aligned.time_s[impact.break_index]))
    return SpecimenMap(
        position_m=keep_y,
        force_N=np.maximum(keep_f, 0.0),
        grip_position_m=float(keep_y[0]),
        break_position_m=float(impact.break_position_m),
        unload_stiffness_N_m=stiffness,
        post_break_s=post,
        threshold_N=threshold_N,
    )


def _passing_times(t: FloatArray, v: FloatArray, levels: FloatArray) -> FloatArray | None:
    """First instants at which ``v`` rises through each level (interpolated), or None."""
    out = np.empty(levels.size)
    for k, level in enumerate(levels):
        above = np.flatnonzero(v >= level)
        if above.size == 0 or above[0] == 0:
            return None
        i = int(above[0])
        a = (level - v[i - 1]) / (v[i] - v[i - 1])
        out[k] = t[i - 1] + a * (t[i] - t[i - 1])
    return out


@dataclass(frozen=True)
class RunupShift:
    """How much later the run-up of a record happened than the model predicts.

    Attributes
    ----------
    shift_s
        Record run-up time minus model run-up time (positive: the test ran late), s.
    spread_s
        Range of the per-level estimates, s (a large spread means the run-up shapes
        differ, i.e. the model fits the run-up poorly).
    found
        False when the record holds no run-up from rest (the shift is then 0).
    """

    shift_s: float
    spread_s: float
    found: bool


def runup_shift(
    model: PlantModel,
    drive_V: FloatArray,
    aligned: AlignedRecord,
    plateau_end_s: float,
    operating_velocity_m_s: float,
) -> RunupShift:
    """Time shift of the measured run-up against the identified model's run-up.

    Parameters
    ----------
    drive_V
        The drive the record was measured with (on the aligned grid; 0 V before it).
    aligned
        The record on the drive's grid.
    plateau_end_s
        End of the steady run-up (e.g. the profiling window start): the plateau velocity
        is the mean over the 5 ms before it.
    operating_velocity_m_s
        Operating velocity for the model's ζ₂ (eq. 15).
    """
    t = aligned.time_s
    dt = aligned.dt_s
    end = int(np.searchsorted(t, plateau_end_s))
    begin = max(0, end - round(0.005 / dt))
    measured = np.where(aligned.covered, aligned.velocity_m_s, np.nan)
    if end - begin < 3 or not np.all(np.isfinite(measured[: end + 1])):
        return RunupShift(0.0, 0.0, False)
    plateau = float(np.mean(measured[begin:end]))
    if plateau == 0.0 or abs(measured[0]) > 0.1 * abs(plateau):
        return RunupShift(0.0, 0.0, False)
    sign = np.sign(plateau)
    model_v = simulate_linear(
        model,
        drive_V,
        np.zeros(t.size),
        dt,
        operating_velocity_m_s,
        c1=0.0,
        initial_drive_V=0.0,
    )
    model_plateau = float(np.mean(model_v[begin:end]))
    if model_plateau * sign <= 0:
        return RunupShift(0.0, 0.0, False)
    levels = np.asarray(RUNUP_LEVELS)
    meas_times = _passing_times(t[: end + 1], sign * measured[: end + 1], levels * abs(plateau))
    model_times = _passing_times(
        t[: end + 1], sign * model_v[: end + 1], levels * abs(model_plateau)
    )
    if meas_times is None or model_times is None:
        return RunupShift(0.0, 0.0, False)
    estimates = meas_times - model_times
    shift = float(np.median(estimates))
    if abs(shift) > MAX_RUNUP_SHIFT_S:
        return RunupShift(0.0, float(np.ptp(estimates)), False)
    return RunupShift(shift, float(np.ptp(estimates)), True)


def model_position_change(
    model: PlantModel,
    old_drive_V: FloatArray,
    new_drive_V: FloatArray,
    sample_time_s: float,
    operating_velocity_m_s: float,
) -> FloatArray:
    """Position change (m) the model predicts from replacing the old drive by the new one.

    The model runs from rest without force (this is for the run-up up to the impact; the
    drives are equal before their first difference, so the change is exactly zero there).
    """
    old = np.asarray(old_drive_V, dtype=np.float64)
    new = np.asarray(new_drive_V, dtype=np.float64)
    zero = np.zeros(old.size)
    velocity = [
        simulate_linear(
            model, d, zero, sample_time_s, operating_velocity_m_s, c1=0.0, initial_drive_V=0.0
        )
        for d in (new, old)
    ]
    dv = velocity[0] - velocity[1]
    return np.concatenate(([0.0], np.cumsum(dv[:-1]) * sample_time_s))


def predict_impact_time(
    model: PlantModel,
    aligned: AlignedRecord,
    old_drive_V: FloatArray,
    new_drive_V: FloatArray,
    operating_velocity_m_s: float,
    grip_position_m: float | None = None,
    threshold_N: float = 1000.0,
    runup_shift_s: float = 0.0,
) -> float:
    """Forecast the impact instant of the next test, on the drive's clock.

    The next run-up position is the measured one plus the model's position change under
    the new drive (:func:`model_position_change`), delayed by ``runup_shift_s`` (the
    measured run-up shift, :func:`runup_shift`: the plant answers that much later than
    the model); the impact is where that reaches the grip position — the measured
    position at the last impact unless ``grip_position_m`` (the operator's known grip
    position) is given.

    Returns
    -------
    float
        Predicted impact instant, s (interpolated between samples).
    """
    impact = detect_impact(
        aligned.time_s, aligned.force_N, aligned.position_m, threshold_N, aligned.source
    )
    grip = impact.position_m if grip_position_m is None else float(grip_position_m)
    change = model_position_change(
        model, old_drive_V, new_drive_V, aligned.dt_s, operating_velocity_m_s
    )
    if runup_shift_s:
        t_grid = aligned.time_s
        change = np.interp(t_grid - runup_shift_s, t_grid, change, left=0.0)
    # Up to the old impact the measured position is the run-up; beyond it the piston was
    # held back by the specimen, so the run-up is continued with the old impact velocity.
    t = aligned.time_s
    y = np.asarray(aligned.position_m, dtype=np.float64).copy()
    i0 = impact.index
    lead = max(1, round(0.0005 / aligned.dt_s))
    slope = (y[i0 - 1] - y[max(0, i0 - 1 - lead)]) / (t[i0 - 1] - t[max(0, i0 - 1 - lead)])
    y[i0:] = y[i0 - 1] + slope * (t[i0:] - t[i0 - 1])
    forecast = y + change
    sign = 1.0 if slope >= 0 else -1.0
    above = np.flatnonzero(sign * (forecast - grip) >= 0.0)
    if above.size == 0:
        return float(t[-1])
    i = int(above[0])
    if i == 0:
        return float(t[0])
    a = (grip - forecast[i - 1]) / (forecast[i] - forecast[i - 1])
    return float(t[i - 1] + a * (t[i] - t[i - 1]))


def shift_correction(time_s: FloatArray, correction_V: FloatArray, shift_s: float) -> FloatArray:
    """The correction moved ``shift_s`` later (negative: earlier), fractional shifts interpolated.

    Zero enters at the ends, so a correction that was zero at its window edges stays so.
    """
    t = np.asarray(time_s, dtype=np.float64)
    c = np.asarray(correction_V, dtype=np.float64)
    return np.interp(t - shift_s, t, c, left=0.0, right=0.0)


def event_aligned_change(
    model: PlantModel,
    aligned: AlignedRecord,
    drive_V: FloatArray,
    change_V: FloatArray,
    operating_velocity_m_s: float,
    threshold_N: float = 1000.0,
    *,
    runup_shift_s: float = 0.0,
    iterations: int = 4,
    tolerance_s: float = 1e-6,
) -> tuple[FloatArray, float, float]:
    """Move a correction learnt on the last impact to the next run's predicted impact.

    The shift ``s`` solves ``s = t̂_impact(drive + change(t − s)) − t_impact`` by fixed-point
    iteration (the correction itself speeds up or slows down the run-up, and so moves
    the impact it is meant for). ``runup_shift_s`` is passed to
    :func:`predict_impact_time`.

    Returns
    -------
    (change_V, shift_s, predicted_impact_s)
    """
    impact = detect_impact(
        aligned.time_s, aligned.force_N, aligned.position_m, threshold_N, aligned.source
    )
    drive = np.asarray(drive_V, dtype=np.float64)
    shift = 0.0
    predicted = impact.time_s
    moved = np.asarray(change_V, dtype=np.float64)
    for _ in range(iterations):
        moved = shift_correction(aligned.time_s, change_V, shift)
        predicted = predict_impact_time(
            model,
            aligned,
            drive,
            drive + moved,
            operating_velocity_m_s,
            None,
            threshold_N,
            runup_shift_s,
        )
        new_shift = predicted - impact.time_s
        if abs(new_shift - shift) <= tolerance_s:
            shift = new_shift
            break
        shift = new_shift
    moved = shift_correction(aligned.time_s, change_V, shift)
    return moved, shift, predicted
