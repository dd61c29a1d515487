"""The nonlinear learning method of Section 5.2 and its velocity-perturbed variant.

"Only the force data in conjunction with *demand* motion is used as input for the
inverse model after the first trial. In theory, the output is a drive signal that
maintains the demand motion under the influence of the measured force" (Section 5.2).
The inverse model is :func:`hrt_gui.model.nonlinear_inverse.inverse_nonlinear`
(eq. 29–34 with the spool dynamics of eq. 4 inverted and advanced by δ).

How the whole-record inverse becomes a drive that changes only inside the window:

* **Demand.** Inside the profiling window the demand velocity is the target; outside
  it the measured velocity; in between the same raised-cosine fade as the drive. The
  variant "nonlinear-velocity" adds ``velocity_fraction · (target − measured)`` to the
  target inside the window ("perturb the demand velocity input of the nonlinear inverse
  model with a fraction of the velocity error").
* **Segment.** The inverse is solved from 5 ms before the window (where the piston runs
  steadily, so the default initial pressures of eq. 5 hold) to 3 ms after it plus the
  valve delay: only this part can reach the window's drive.
* **Level.** The inverse model's valve gain is the machine description's ``Kv``; the
  identified calibration table is what the machine really does at zero load. With
  ``calibrate_level`` (default) the inverse drive ``W`` is mapped to the zero-load velocity
  the description predicts for it (eq. 13: ``x_v = Kv·sqrt((Ps − Pr)/2)/A · W/W_fs``)
  and back through the identified table, so that the drive level agrees with the linear
  method's and the steady run before the test is not disturbed by a gain mismatch.
* **Blend.** The new drive is the previous drive plus the faded difference
  ``w · (W_inverse − W_previous)`` inside the window, the previous drive bit for bit
  outside it (:func:`hrt_gui.learning.paper.linear.blend`).
"""

from __future__ import annotations

import numpy as np

from hrt_gui.learning.paper.linear import blend
from hrt_gui.learning.safety.checks import DriveLimits
from hrt_gui.learning.settings import (
    IterationResult,
    IterationSettings,
    default_limits,
    edge_taper,
)
from hrt_gui.learning.trial import Trial, prepare_trial
from hrt_gui.model.linear import calibration_gain
from hrt_gui.model.nonlinear_inverse import demand_motion, inverse_for_motion, measured_force
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record

#: Time the inverse model runs before the window to settle, s.
LEAD_IN_S = 0.005
#: Time after the window (plus the valve delay) that the inverse model still covers, s.
LEAD_OUT_S = 0.003


def demand_velocity(
    inputs: Trial, settings: IterationSettings, perturb_velocity: bool
) -> FloatArray:
    """Demand velocity for the inverse: target inside the window, measured outside, faded."""
    measured = inputs.aligned.velocity_m_s
    target = inputs.target_m_s
    if perturb_velocity:
        target = target + settings.velocity_fraction * (target - measured)
    weights = edge_taper(inputs.aligned.time_s, inputs.window, settings.taper_s)
    return measured + weights * (target - measured)


def nonlinear_drive(
    model: PlantModel,
    inputs: Trial,
    settings: IterationSettings,
    perturb_velocity: bool,
) -> tuple[FloatArray, slice, dict[str, object]]:
    """Drive (V) from the nonlinear inverse over the segment around the window.

    Returns
    -------
    (drive_V, segment, details)
        The inverse drive on the samples of ``segment`` (a slice of the region arrays) and
        diagnostics (samples where the inverse left its valid region, the segment).
    """
    aligned = inputs.aligned
    t = aligned.time_s
    dt = aligned.dt_s
    first = int(np.searchsorted(t, inputs.window[0] - LEAD_IN_S, side="left"))
    last = int(np.searchsorted(t, inputs.window[1] + model.delay + LEAD_OUT_S, side="right"))
    segment = slice(max(0, first), min(t.size, max(last, first + 3)))
    demand = demand_velocity(inputs, settings, perturb_velocity)[segment]
    motion = demand_motion(
        demand, dt, float(aligned.position_m[segment][0]), settings.smoothing_cutoff_Hz
    )
    force, force_rate = measured_force(aligned.force_N[segment], dt, settings.smoothing_cutoff_Hz)
    result = inverse_for_motion(
        model.machine,
        t[segment],
        motion,
        force,
        force_rate,
        omega1=model.omega1,
        zeta1=model.zeta1,
        delay=model.delay,
    )
    drive = np.asarray(result.drive_V, dtype=np.float64)
    if settings.calibrate_level:
        # eq. 13 with the description's Kv, then the identified table inverted.
        drive = np.asarray(model.calibration.drive(calibration_gain(model.machine) * drive))
    window_part = inputs.mask[segment]
    details = {
        "inverse_invalid_samples": int(np.count_nonzero(~result.valid & window_part)),
        "inverse_segment_s": f"{t[segment][0]!r},{t[segment][-1]!r}",
    }
    return drive, segment, details


def nonlinear_iteration(
    model: PlantModel,
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings,
    *,
    perturb_velocity: bool = False,
    limits: DriveLimits | None = None,
    clip: bool = False,
    target_time_s: FloatArray | None = None,
    trial: Trial | None = None,
) -> IterationResult:
    """One iteration of the nonlinear method (Section 5.2), optionally velocity-perturbed.

    Parameters are those of :func:`hrt_gui.learning.paper.linear.linear_iteration` (also
    ``trial``, the record prepared with this method's settings);
    ``perturb_velocity`` selects the "nonlinear-velocity" variant (fraction
    ``settings.velocity_fraction`` of the velocity error added to the demand).
    """
    settings = settings.for_method("nonlinear")
    inputs = trial or prepare_trial(drive, record, target_velocity_m_s, settings, target_time_s)
    previous = np.asarray(drive.drive_V, dtype=np.float64)[inputs.aligned.region]
    inverse, segment, details = nonlinear_drive(model, inputs, settings, perturb_velocity)
    change = np.zeros(previous.size)
    change[segment] = inverse - previous[segment]
    limits = limits or default_limits(model.machine.drive_full_scale)
    method = "nonlinear-velocity" if perturb_velocity else "nonlinear"
    details["velocity_fraction"] = settings.velocity_fraction if perturb_velocity else 0.0
    return blend(drive, change, inputs, settings, method, limits, clip, details)
