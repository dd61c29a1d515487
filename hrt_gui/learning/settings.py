"""Settings and results of one learning iteration, and the profiling window.

:class:`IterationSettings` is the one source of the iteration defaults (method, window,
threshold, ``p``, filters): the CLI's options and the GUI's iteration panel take their
defaults from it.

The profiling window of the paper spans "from 10 ms before to 5 ms after the test"
(Section 2), where the test is the period in which the measured force exceeds 1 kN
(eq. 35). Outside it the new drive equals the previous one bit for bit; inside it the
change is faded in and out with a raised-cosine taper so that the drive has no step at
the window edges (the linear method's zeroing before ``L`` of eq. 28 would otherwise
leave one).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.learning.model_based.options import PLANTS
from hrt_gui.learning.safety.checks import DriveLimits, SafetyReport, window_mask
from hrt_gui.record import DriveSignal, FloatArray
from hrt_gui.signals.metrics import DEFAULT_FORCE_THRESHOLD_N, loading_window

#: The method of :class:`IterationSettings`, ``hrt iterate`` and the GUI unless one is
#: chosen: the model-based update, which has the lowest worst-case e_max over the Table 1
#: cases on the virtual machine (docs/beyond-the-paper.md); the paper's methods by name.
DEFAULT_METHOD = "model-based"
#: Which earlier run the default method learns from unless one is chosen
#: (:data:`hrt_gui.learning.base_run.POLICIES`): the GUI's iteration panel and
#: ``hrt bench machines`` both take it from here, so the bench measures what an operator
#: gets (docs/beyond-the-paper.md §6).
DEFAULT_LEARN_FROM = "latest"
#: Method names accepted by :func:`hrt_gui.learning.methods.iterate` (the registry,
#: :data:`hrt_gui.learning.methods.REGISTRY`, implements exactly these), the default first.
METHOD_NAMES = (
    "model-based",
    "linear",
    "nonlinear",
    "nonlinear-velocity",
    "nonlinear-then-linear",
)
#: Default slew limit as full scales per second: one full scale in 0.1 ms (100 kV/s on a
#: 10 V valve, half the ±full-scale range per sample at 10 kHz). It refuses drives that
#: jump like noise or a wrong file; the corrections of the methods stay below it (their
#: steepest part, at the impact, reaches 30–60 kV/s on the virtual machine). Operators
#: tighten it with ``--max-slew`` to what their valve amplifier accepts.
DEFAULT_SLEW_FULL_SCALES_PER_S = 10000.0


#: Cut-off of the velocity the error metric (eq. 35) is measured on: the paper's Figure 2
#: filter (4th-order zero-phase Butterworth, 500 Hz), Hz.
METRIC_VELOCITY_CUTOFF_HZ = 500.0
#: Velocity filter per method, Hz. The paper's inverse-model methods take the low end of
#: Section 4.2's "300–500 Hz, depending on the amount of noise": the inverse actuator and
#: valve models (eq. 26, 27) amplify what is left above ~250 Hz into drive spikes the valve
#: cannot follow (measured on the virtual machine, linear c1 = 1, worst e_max after three
#: iterations: 95 % of the initial run at 500 Hz, 54 % at 300 Hz; docs/learning.md). The
#: model-based method forecasts the metric's own velocity, so it filters like the metric.
DEFAULT_VELOCITY_CUTOFF_HZ: dict[str, float] = {
    "linear": 300.0,
    "nonlinear": 300.0,
    "nonlinear-velocity": 300.0,
    "nonlinear-then-linear": 300.0,
    "model-based": METRIC_VELOCITY_CUTOFF_HZ,
}


@dataclass(frozen=True)
class IterationSettings:
    """Everything that determines one iteration, stored with it in the history.

    Attributes
    ----------
    method
        One of :data:`METHOD_NAMES`; default :data:`DEFAULT_METHOD`.
    c1
        Load influence factor of eq. 19 for the linear method; ``None`` uses the model's
        ``c1_at(target velocity)``.
    window_before_s, window_after_s
        Profiling window around the test, s (paper: 10 ms before, 5 ms after).
    force_threshold_N
        Force above which a sample belongs to the test (eq. 35: 1 kN).
    p
        Pole of the zero-phase low-pass ``L`` (eq. 28).
    taper_s
        Length of the raised-cosine fade at each window edge, s.
    velocity_cutoff_Hz
        Cut-off of the zero-phase Butterworth that derives velocity from position, Hz;
        ``None`` (default) takes the method's own (:data:`DEFAULT_VELOCITY_CUTOFF_HZ`, see
        :attr:`velocity_filter_Hz`).
    velocity_fraction
        Fraction of the velocity error added to the demand by "nonlinear-velocity".
    nonlinear_iterations
        For "nonlinear-then-linear": drives with iteration index below this are
        improved with the nonlinear inverse, later ones with the linear method (the
        paper: two nonlinear iterations, then linear with c₁ = 0.5).
    smoothing_cutoff_Hz
        Cut-off for the demand motion and force derivatives of the nonlinear inverse
        (300 Hz, the low end of the paper's 300–500 Hz: eq. 33 needs Ḟ and Ü, "which may
        necessitate rather aggressive filtering", Section 5.1; at 1 kHz the impact and
        the fracture become drive spikes of ±100–250 V on the virtual machine).
    gain
        Learning gain of the linear method: the correction of Figure 4 is multiplied by
        it (1 = the paper's method; below 1 trades speed for robustness).
    calibrate_level
        Map the nonlinear inverse's drive through the identified calibration table
        (see :mod:`hrt_gui.learning.paper.nonlinear`).
    align
        "time": record and drive share a clock (record t = 0 is the drive's first
        sample, plus ``time_offset_s``); "drive": the offset is found by correlating the
        record's drive channel with the drive.
    time_offset_s
        Record time minus drive time, s (used with ``align="time"``).
    q_penalty_scale
        Factor on the model-based update's robustness-filter penalty λ_Q
        (:attr:`~hrt_gui.learning.model_based.options.ModelBasedOptions.q_penalty`). The
        iteration panel and ``hrt bench machines`` set it from the history by the ratio
        test of :mod:`hrt_gui.learning.model_based.agreement` (how well the forecasts of
        earlier shots came true), and so does ``hrt iterate --history``
        (:mod:`hrt_gui.learning.series`); 1 for an iteration from one record.
    forecast_plant
        The plant the model-based update forecasts with where its options leave it to
        ``"auto"``: ``"auto"``, ``"linear"`` or ``"nonlinear"``. The iteration panel and
        ``hrt bench machines`` set ``"linear"`` for the rest of a series once a shot showed
        that plant the better forecaster (:mod:`hrt_gui.learning.model_based.plant_choice`);
        ``hrt iterate --history`` does the same; ``"auto"`` for an iteration from one record.
    """

    method: str = DEFAULT_METHOD
    c1: float | None = None
    window_before_s: float = 0.010
    window_after_s: float = 0.005
    force_threshold_N: float = DEFAULT_FORCE_THRESHOLD_N
    p: float = 0.7
    taper_s: float = 0.001
    velocity_cutoff_Hz: float | None = None
    velocity_fraction: float = 0.5
    nonlinear_iterations: int = 2
    gain: float = 1.0
    smoothing_cutoff_Hz: float = 300.0
    calibrate_level: bool = True
    align: str = "time"
    time_offset_s: float = 0.0
    q_penalty_scale: float = 1.0
    forecast_plant: str = "auto"

    def __post_init__(self) -> None:
        if self.method not in METHOD_NAMES:
            raise InputError(
                f"unknown method {self.method!r} (choose from {', '.join(METHOD_NAMES)})",
                location="method",
            )
        if self.align not in ("time", "drive"):
            raise InputError(f"align must be 'time' or 'drive', got {self.align!r}")
        if self.forecast_plant not in PLANTS:
            raise InputError(
                f"must be one of {', '.join(PLANTS)}, got {self.forecast_plant!r}",
                location="forecast_plant",
            )
        numbers = {
            "window_before_s": self.window_before_s,
            "window_after_s": self.window_after_s,
            "force_threshold_N": self.force_threshold_N,
            "p": self.p,
            "taper_s": self.taper_s,
            "velocity_cutoff_Hz": self.velocity_filter_Hz,
            "velocity_fraction": self.velocity_fraction,
            "smoothing_cutoff_Hz": self.smoothing_cutoff_Hz,
            "time_offset_s": self.time_offset_s,
            "gain": self.gain,
            "q_penalty_scale": self.q_penalty_scale,
        }
        if self.c1 is not None:
            numbers["c1"] = self.c1
        for name, value in numbers.items():
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise InputError(f"must be a finite number, got {value!r}", location=name)
        for name in ("window_before_s", "window_after_s", "force_threshold_N", "taper_s"):
            if numbers[name] < 0:
                raise InputError(f"must not be negative, got {numbers[name]}", location=name)
        if self.c1 is not None and self.c1 < 0:
            raise InputError(f"must not be negative, got {self.c1}", location="c1")
        if not 0.0 <= self.p < 1.0:
            raise InputError(f"must satisfy 0 <= p < 1, got {self.p}", location="p")
        for name in ("velocity_cutoff_Hz", "smoothing_cutoff_Hz"):
            if numbers[name] <= 0:
                raise InputError(f"must be positive, got {numbers[name]}", location=name)
        if self.q_penalty_scale <= 0:
            raise InputError(
                f"must be positive, got {self.q_penalty_scale}", location="q_penalty_scale"
            )
        if not 0.0 < self.gain <= 2.0:
            raise InputError(f"must lie in (0, 2], got {self.gain}", location="gain")
        if self.nonlinear_iterations < 0:
            raise InputError("must not be negative", location="nonlinear_iterations")

    @property
    def velocity_filter_Hz(self) -> float:
        """The velocity filter cut-off in use: the setting, else the method's default, Hz."""
        if self.velocity_cutoff_Hz is not None:
            return self.velocity_cutoff_Hz
        return DEFAULT_VELOCITY_CUTOFF_HZ.get(self.method, METRIC_VELOCITY_CUTOFF_HZ)

    def for_method(self, method: str) -> IterationSettings:
        """These settings with the velocity filter resolved for ``method`` if left default.

        Each iteration function calls this on entry, so that, e.g., the model-based
        method called with settings whose ``method`` is still the default keeps its own
        filter.
        """
        if self.velocity_cutoff_Hz is not None:
            return self
        cutoff = DEFAULT_VELOCITY_CUTOFF_HZ.get(method, METRIC_VELOCITY_CUTOFF_HZ)
        return self.with_updates(velocity_cutoff_Hz=cutoff)

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary (JSON ready)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> IterationSettings:
        """Build from :meth:`to_dict` output, ignoring unknown keys (newer files)."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})

    def with_updates(self, **changes: Any) -> IterationSettings:
        """A copy with some fields replaced."""
        data = self.to_dict()
        data.update(changes)
        return IterationSettings(**data)


@dataclass
class IterationResult:
    """Outcome of one iteration.

    Attributes
    ----------
    drive
        The new drive (same time grid as the drive it improves), already checked.
    correction
        ``drive - previous`` (V), zero outside the window.
    window
        Profiling window ``(start_s, end_s)`` on the drive's clock.
    safety
        The safety report of the new drive.
    method
        The method actually applied (for "nonlinear-then-linear" either branch).
    metrics
        e_max/e_mean of the record the iteration learned from, on the drive's clock.
    predicted_velocity
        Model prediction of the next run's velocity, if the method gives one.
    details
        Method-specific numbers (c₁ used, time offset, samples in the window, ...).
    drive_record
        The :class:`~hrt_gui.learning.drive_record_check.DriveRecordCheck` of the drive
        and record learnt from (set by the entry points that make it).
    trial
        The :class:`~hrt_gui.learning.trial.Trial` the iteration learnt from (set by
        :func:`~hrt_gui.learning.methods.iterate`): hand it on instead of preparing the
        record again (the check before the shot takes it).
    """

    drive: DriveSignal
    correction: FloatArray
    window: tuple[float, float]
    safety: SafetyReport
    method: str
    metrics: dict[str, float] = field(default_factory=dict)
    predicted_velocity: FloatArray | None = None
    details: dict[str, Any] = field(default_factory=dict)
    drive_record: Any = None
    trial: Any = None


def profiling_window(
    time_s: FloatArray,
    force_N: FloatArray,
    settings: IterationSettings,
    source: str | None = None,
) -> tuple[float, float]:
    """The profiling window ``(start_s, end_s)``: the test widened by before/after.

    The test is the span from the first to the last sample whose force exceeds
    ``settings.force_threshold_N`` (eq. 35). The window is clipped to the record.

    Raises
    ------
    RecordContentError
        If the force never exceeds the threshold (no test to learn from).
    """
    first, last = loading_window(time_s, force_N, settings.force_threshold_N, source)
    start = max(float(time_s[0]), first - settings.window_before_s)
    end = min(float(time_s[-1]), last + settings.window_after_s)
    return start, end


def edge_taper(time_s: FloatArray, window: tuple[float, float], taper_s: float) -> FloatArray:
    """Weights in [0, 1]: 0 outside the window, raised-cosine fades of ``taper_s`` inside.

    The fade covers the first and last ``taper_s`` of the window; the weight of the
    sample just inside an edge is ``sin²(π/(2(k+1)))`` for a fade of ``k`` samples, so
    the change enters the window without a step. A window shorter than two fades gets
    a single raised-cosine bump.
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    mask = window_mask(time_s, window)
    weights = np.zeros(time_s.shape)
    inside = np.flatnonzero(mask)
    if inside.size == 0:
        return weights
    dt = (time_s[-1] - time_s[0]) / (time_s.size - 1)
    count = inside.size
    fade = min(max(1, round(taper_s / dt)), count // 2)
    weights[inside] = 1.0
    if fade >= 1:
        ramp = np.sin(0.5 * np.pi * np.arange(1, fade + 1) / (fade + 1)) ** 2
        weights[inside[:fade]] = ramp
        weights[inside[count - fade :]] = ramp[::-1]
    return weights


def default_limits(
    full_scale_V: float, user_limit_V: float | None = None, *, full_scale_confirmed: bool = False
) -> DriveLimits:
    """Limits used when the caller gives none: ±full scale and the default slew limit.

    ``full_scale_confirmed``: the operator confirmed a full scale above 10 V (see
    :class:`~hrt_gui.learning.safety.checks.DriveLimits`).
    """
    return DriveLimits(
        full_scale_V=full_scale_V,
        user_limit_V=user_limit_V,
        max_slew_V_s=DEFAULT_SLEW_FULL_SCALES_PER_S * full_scale_V,
        full_scale_confirmed=full_scale_confirmed,
    )
