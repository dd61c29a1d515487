"""Drive safety: the checks every drive passes before it is written or played.

A drive computed by a learning method is played to a machine that can move at 20 m/s
under 100 kN, so nothing is written unless :func:`check_drive` finds it safe:

1. every sample is finite;
2. every sample lies within ±full scale and within the user's limit, if any;
3. the slew rate ``|Δdrive| / Δt`` stays within the limit, if any;
4. outside the profiling window the drive is *bit-identical* to the previous drive (the
   paper, Section 2: "outside of this window the signal is left unchanged");
5. the change ``new - previous`` does not jump at the window edges (the change enters
   and leaves the window smoothly). The window is clipped to the drive, and the edges are
   checked also where it covers the start or the end of the drive: there the change
   steps from the previous drive's value at t = 0 (the machine at rest) or the value it
   holds after the last sample.

The full scale is the machine's (model or machine file), bounded by
:data:`~hrt_gui.io.model_file.MAX_PLAUSIBLE_FULL_SCALE_V` unless the operator confirms a
larger one (:class:`DriveLimits` ``full_scale_confirmed``); never a drive file's metadata.

These checks judge a drive in volts. What reaches the disk is judged by the writing gate
:func:`hrt_gui.learning.safety.gate.write_checked_drive`, which runs them again on the drive
decoded from the encoded bytes (after int16 quantisation, float32 rounding, mV units).

A drive that fails is refused with the reasons (:class:`~hrt_gui.errors.UnsafeDriveError`,
exit status 2 in the CLI). Only when the user asks is it clipped (:func:`clip_drive`),
and the clipped drive is checked again: only a drive whose previous drive is itself
unsafe stays unsafe after clipping, and is still refused. The learning methods project
their drives onto the same safe set themselves (:mod:`hrt_gui.learning.safety.projection`).

The profiling window is given as ``(start_s, end_s)``; a sample at time ``t`` belongs to it
when ``start_s <= t <= end_s`` (:func:`window_mask`), everywhere in the package.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hrt_gui.errors import InputError, UnsafeDriveError
from hrt_gui.io.model_file import MAX_PLAUSIBLE_FULL_SCALE_V
from hrt_gui.learning.safety.projection import project_drive
from hrt_gui.learning.safety.projection import window_indices as _window_indices
from hrt_gui.record import DriveSignal, FloatArray

#: Default largest change of the drive difference at a window edge, as a fraction of full
#: scale. The methods taper their change into the window (1 ms raised cosine), which gives
#: edge steps of a few millivolts for changes of a volt or so (a 5-9 V change stepped by
#: 0.1-0.19 V; the projection of :mod:`hrt_gui.learning.safety.projection` then fades it from
#: zero); 1 % of full scale (0.1 V on a 10 V valve) is far below a step that would jolt
#: the valve.
DEFAULT_EDGE_STEP_FRACTION = 0.01

#: Relative tolerance when comparing the time axes of a new and a previous drive.
TIME_AXIS_RTOL = 1e-9
#: Relative tolerance of the slew check, so that a drive rate-limited to exactly the
#: limit (by :func:`clip_drive`) is not refused for a rounding error in the last digit.
SLEW_RTOL = 1e-9
#: Relative tolerance of the amplitude check: an int16 file's full scale is
#: ``INT_FULL_SCALE`` counts of a scale written with ten significant digits, so a sample at
#: exactly full scale decodes within 5e-10 of it.
AMPLITUDE_RTOL = 1e-9


@dataclass(frozen=True)
class DriveLimits:
    """The limits a drive must respect.

    Parameters
    ----------
    full_scale_V
        Drive full scale of the valve amplifier (the drive must stay within ±full scale).
    user_limit_V
        An optional tighter amplitude limit set by the operator, V.
    max_slew_V_s
        Optional largest slew rate ``|Δdrive|/Δt``, V/s.
    max_edge_step_V
        Largest allowed jump of ``new - previous`` at each profiling-window edge, V;
        ``None`` means :data:`DEFAULT_EDGE_STEP_FRACTION` of full scale.
    full_scale_confirmed
        The operator confirmed a full scale above
        :data:`~hrt_gui.io.model_file.MAX_PLAUSIBLE_FULL_SCALE_V` (CLI
        ``--confirm-full-scale``); without it such limits are refused.

    Raises
    ------
    InputError
        A limit that is not a positive number, or an unconfirmed implausible full scale.
    """

    full_scale_V: float
    user_limit_V: float | None = None
    max_slew_V_s: float | None = None
    max_edge_step_V: float | None = None
    full_scale_confirmed: bool = False

    def __post_init__(self) -> None:
        for name in ("full_scale_V", "user_limit_V", "max_slew_V_s", "max_edge_step_V"):
            value = getattr(self, name)
            if value is None and name != "full_scale_V":
                continue
            if value is None or not math.isfinite(value) or value <= 0:
                raise InputError(f"must be a positive number, got {value}", location=name)
        if self.full_scale_V > MAX_PLAUSIBLE_FULL_SCALE_V and not self.full_scale_confirmed:
            raise InputError(
                f"drive full scale {self.full_scale_V:g} V is above the plausible"
                f" {MAX_PLAUSIBLE_FULL_SCALE_V:g} V; confirm it (--confirm-full-scale"
                f" {self.full_scale_V:g}) if the valve amplifier really takes it",
                location="full_scale_V",
            )

    @property
    def amplitude_V(self) -> float:
        """The amplitude limit in force: the smaller of full scale and the user limit."""
        if self.user_limit_V is None:
            return float(self.full_scale_V)
        return float(min(self.full_scale_V, self.user_limit_V))

    @property
    def edge_step_V(self) -> float:
        """The edge-step limit in force, V."""
        if self.max_edge_step_V is None:
            return DEFAULT_EDGE_STEP_FRACTION * float(self.full_scale_V)
        return float(self.max_edge_step_V)

    def to_dict(self) -> dict[str, float | None]:
        """Plain dictionary (JSON ready)."""
        return {
            "full_scale_V": self.full_scale_V,
            "user_limit_V": self.user_limit_V,
            "max_slew_V_s": self.max_slew_V_s,
            "max_edge_step_V": self.max_edge_step_V,
            "full_scale_confirmed": self.full_scale_confirmed,
        }


@dataclass
class SafetyReport:
    """Outcome of :func:`check_drive` (and of :func:`clip_drive`).

    Attributes
    ----------
    ok
        True when no problem was found.
    problems
        One sentence per failed check, naming the first offending sample.
    clipped
        What clipping changed (empty unless the drive was clipped).
    projected
        What the learning method's projection onto the safe set changed in its update
        (:mod:`hrt_gui.learning.safety.projection`; empty when the update was safe as computed).
    max_abs_V, max_slew_V_s, max_edge_step_V
        The measured extremes (for the operator's information).
    """

    ok: bool
    problems: list[str] = field(default_factory=list)
    clipped: list[str] = field(default_factory=list)
    projected: list[str] = field(default_factory=list)
    max_abs_V: float = 0.0
    max_slew_V_s: float = 0.0
    max_edge_step_V: float = 0.0

    def summary(self) -> str:
        """One line: "safe" or the problems joined by "; ", plus what was limited or clipped."""
        text = "safe" if self.ok else "; ".join(self.problems)
        if self.projected:
            text += " (limits applied in the update: " + "; ".join(self.projected) + ")"
        if self.clipped:
            text += " (clipped: " + "; ".join(self.clipped) + ")"
        return text

    def raise_if_unsafe(self, source: str | None = None) -> None:
        """Raise :class:`~hrt_gui.errors.UnsafeDriveError` with the reasons if not ok."""
        if not self.ok:
            raise UnsafeDriveError("unsafe drive refused: " + "; ".join(self.problems), source)


def window_mask(time_s: FloatArray, window: tuple[float, float] | None) -> FloatArray:
    """Boolean mask of the samples inside the profiling window (ends included).

    ``None`` means no window: every sample may change (a mask of all ``True``).
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    if window is None:
        return np.ones(time_s.shape, dtype=bool)
    start, end = window
    return (time_s >= start) & (time_s <= end)


def _same_grid(new: DriveSignal, previous: DriveSignal) -> str | None:
    if new.n_samples != previous.n_samples:
        return (
            f"drive has {new.n_samples} samples, the previous drive {previous.n_samples}"
            " (an iterated drive keeps the length of the drive it improves)"
        )
    if new.time_s is previous.time_s:
        return None
    scale = max(1.0, abs(float(previous.time_s[0])), abs(float(previous.time_s[-1])))
    if float(np.max(np.abs(new.time_s - previous.time_s))) > TIME_AXIS_RTOL * scale:
        return "drive time axis differs from the previous drive's (same rate and start required)"
    return None


def check_drive(
    new: DriveSignal,
    previous: DriveSignal | None,
    window: tuple[float, float] | None,
    limits: DriveLimits,
) -> SafetyReport:
    """Check a drive before it is written (see the module docstring for the five checks).

    Parameters
    ----------
    new
        The drive to be written.
    previous
        The drive it improves, or ``None`` for a first drive (checks 4–5 are skipped).
    window
        Profiling window ``(start_s, end_s)``; ``None`` allows a change everywhere.
    limits
        Amplitude, slew and edge-step limits.

    Returns
    -------
    SafetyReport
        ``ok`` and the list of problems; never raises for an unsafe drive.
    """
    drive = np.asarray(new.drive_V, dtype=np.float64)
    problems: list[str] = []
    report = SafetyReport(ok=True)
    finite = np.isfinite(drive)
    if not np.all(finite):
        index = int(np.flatnonzero(~finite)[0])
        problems.append(f"drive is not finite at sample {index}")
        report.ok = False
        report.problems = problems
        return report
    magnitude = np.abs(drive)
    report.max_abs_V = float(magnitude.max(initial=0.0))
    amplitude = limits.amplitude_V
    over = magnitude > amplitude * (1 + AMPLITUDE_RTOL)
    if np.any(over):
        index = int(np.flatnonzero(over)[0])
        which = "full scale" if amplitude == limits.full_scale_V else "the user limit"
        problems.append(
            f"drive exceeds {which} ±{amplitude:g} V: {drive[index]:.6g} V at"
            f" t = {new.time_s[index]:.6g} s (sample {index}, {int(over.sum())} samples over,"
            f" peak {report.max_abs_V:.6g} V)"
        )
    if drive.size > 1:
        slew = np.abs(np.diff(drive)) / new.dt_s
        report.max_slew_V_s = float(slew.max())
        slew_limit = None if limits.max_slew_V_s is None else limits.max_slew_V_s * (1 + SLEW_RTOL)
        if slew_limit is not None and report.max_slew_V_s > slew_limit:
            index = int(np.argmax(slew > slew_limit))
            problems.append(
                f"slew rate {slew[index]:.4g} V/s exceeds the limit {limits.max_slew_V_s:g} V/s"
                f" at t = {new.time_s[index + 1]:.6g} s (sample {index + 1};"
                f" peak {report.max_slew_V_s:.4g} V/s)"
            )
    if previous is not None:
        grid_problem = _same_grid(new, previous)
        if grid_problem is not None:
            problems.append(grid_problem)
        else:
            old = np.asarray(previous.drive_V, dtype=np.float64)
            first, last = _window_indices(previous.time_s, window)
            # Outside = before ``first`` and after ``last`` (the time axis is sorted, so
            # this equals ~window_mask without building full-length masks).
            changed_before = np.flatnonzero(drive[:first] != old[:first])
            changed_after = np.flatnonzero(drive[last + 1 :] != old[last + 1 :]) + last + 1
            n_changed = changed_before.size + changed_after.size
            if n_changed:
                index = int(changed_before[0] if changed_before.size else changed_after[0])
                problems.append(
                    f"drive differs from the previous drive outside the profiling window"
                    f" at t = {new.time_s[index]:.6g} s (sample {index},"
                    f" {n_changed} samples changed)"
                )
            if window is not None and last >= first:
                # A jump into the window: the change at the first inside sample relative to
                # zero change just before it. Where the window covers the start (or the
                # end) of the drive there is no sample outside it, but the machine still
                # goes from rest into sample 0 (and holds the last sample), so the edge is
                # checked all the same.
                step, index = max(
                    (abs(drive[first] - old[first]), first),
                    (abs(drive[last] - old[last]), last),
                )
                report.max_edge_step_V = float(step)
                if step > limits.edge_step_V:
                    problems.append(
                        f"drive change steps by {step:.4g} V at the profiling-window edge"
                        f" t = {new.time_s[index]:.6g} s (limit {limits.edge_step_V:g} V)"
                    )
    report.problems = problems
    report.ok = not problems
    return report


def no_safe_drive_reason(
    previous: DriveSignal, limits: DriveLimits, report: SafetyReport | None = None
) -> str:
    """Why no safe drive can follow ``previous``, and what to do instead.

    The learning methods project their drives onto the safe set
    (:mod:`hrt_gui.learning.safety.projection`), so their drive fails only when the drive it
    improves fails the checks itself: every next drive must equal it outside the window.
    """
    own = check_drive(previous, None, None, limits)
    problems = own.problems if not own.ok else (report.problems if report is not None else [])
    why = "; ".join(problems) or "it cannot be held within the limits"
    return (
        f"no safe drive can follow {previous.source or 'the drive'}: it fails the checks itself"
        f" ({why}); every next drive must equal it outside the profiling window, so replay"
        " the best safe drive so far, or make this one safe first (--clip)"
    )


def clip_drive(
    new: DriveSignal,
    previous: DriveSignal | None,
    window: tuple[float, float] | None,
    limits: DriveLimits,
) -> tuple[DriveSignal, SafetyReport]:
    """Make a drive safe where that is possible, and say what was changed.

    The drive is projected onto the safe set
    (:func:`~hrt_gui.learning.safety.projection.project_drive`):
    outside the window the previous drive is restored exactly; non-finite samples become
    the previous drive's (or 0 V without one); a change that steps at a window edge is
    faded in and out; the amplitude is clipped to the limit; the slew rate is limited
    inside the window with the samples outside it held. The result is checked again with
    :func:`check_drive`; its report lists what was clipped. For a previous drive that is
    itself safe, every drive comes out safe.

    Returns
    -------
    (DriveSignal, SafetyReport)
        The clipped drive and its report; ``report.ok`` may still be false (for instance
        when the previous drive itself is unsafe), in which case the drive must not be
        written.
    """
    base = None
    if previous is not None and _same_grid(new, previous) is None:
        base = np.asarray(previous.drive_V, dtype=np.float64)
    drive, clipped = project_drive(new.drive_V, base, new.time_s, window, limits)
    result = DriveSignal(new.time_s.copy(), drive, dict(new.metadata), new.source)
    report = check_drive(result, previous, window, limits)
    report.clipped = clipped
    return result, report


def ensure_safe(
    new: DriveSignal,
    previous: DriveSignal | None,
    window: tuple[float, float] | None,
    limits: DriveLimits,
    *,
    clip: bool = False,
    source: str | None = None,
) -> tuple[DriveSignal, SafetyReport]:
    """Return a safe drive (in volts) or raise.

    This judges the drive as computed; a drive bound for a file goes through
    :func:`hrt_gui.learning.safety.gate.write_checked_drive`, which also judges the bytes.

    Parameters
    ----------
    clip
        If false (default) an unsafe drive is refused; if true it is clipped first
        (:func:`clip_drive`) and refused only if it is still unsafe afterwards.

    Raises
    ------
    UnsafeDriveError
        With the reasons, if the (clipped) drive fails :func:`check_drive`.
    """
    report = check_drive(new, previous, window, limits)
    if report.ok:
        return new, report
    if not clip:
        report.raise_if_unsafe(source)
    clipped, clip_report = clip_drive(new, previous, window, limits)
    clip_report.raise_if_unsafe(source)
    return clipped, clip_report
