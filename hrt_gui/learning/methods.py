"""One entry point for all learning methods: :func:`iterate`, and the method registry.

Every method is an :class:`IterationMethod`: a name, a one-line description, its own
velocity-filter default and an ``iterate`` that computes the next drive. :data:`REGISTRY`
maps each name to its method; the CLI's ``--method`` choices, the GUI's method list and
:func:`iterate` all read it, so there is no dispatch on method names anywhere else.

======================== ==============================================================
method                   what it does
======================== ==============================================================
"model-based"            **The default** (:data:`~hrt_gui.learning.settings.DEFAULT_METHOD`;
                         beyond the paper, docs/beyond-the-paper.md): event-aligned,
                         regularised Gauss–Newton update through the identified model
                         coupled to the measured specimen, with a robustness filter
                         at 2·ω₁. It has the lowest worst-case e_max over the Table 1
                         cases on the virtual machine.
"linear"                 Section 4.2 / Figure 4: the velocity error through the linear
                         inverse model, added to the previous drive (c₁ of eq. 19).
"nonlinear"              Section 5.2: the nonlinear inverse model (eq. 29–34) driven by
                         the *demand* motion and the *measured* force gives a new drive
                         inside the profiling window.
"nonlinear-velocity"     As "nonlinear", with the demand velocity perturbed by a
                         fraction of the measured velocity error (Section 5.2).
"nonlinear-then-linear"  "nonlinear" while the drive's iteration index is below
                         ``settings.nonlinear_iterations`` (default 2), "linear" after
                         (Section 6: two nonlinear iterations, then linear c₁ = 0.5).
======================== ==============================================================

Before any method runs, :func:`~hrt_gui.learning.drive_record_check.check_drive_record`
makes sure the record was made with the drive (drive channel, metadata, coverage of the
profiling window); a pair that does not belong together is refused with
:class:`~hrt_gui.learning.drive_record_check.DriveRecordMismatch`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

from hrt_gui.errors import InputError
from hrt_gui.learning.drive_record_check import ensure_drive_record
from hrt_gui.learning.model_based.full_grid import prepare_full
from hrt_gui.learning.model_based.iteration import model_based_iteration
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.paper.linear import linear_iteration
from hrt_gui.learning.paper.nonlinear import nonlinear_iteration
from hrt_gui.learning.safety.checks import DriveLimits, no_safe_drive_reason
from hrt_gui.learning.settings import (
    DEFAULT_VELOCITY_CUTOFF_HZ,
    IterationResult,
    IterationSettings,
    default_limits,
)
from hrt_gui.learning.trial import Trial, prepare_trial
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record


class IterationMethod(Protocol):
    """What every learning method offers: the same call, its own defaults."""

    #: Name in settings, histories, ``--method`` and the GUI.
    name: str
    #: One line for help texts and tooltips.
    description: str

    @property
    def velocity_cutoff_Hz(self) -> float:
        """The method's velocity-filter cut-off when the settings leave it open, Hz."""
        ...

    @property
    def shot_check(self) -> bool:
        """Whether the update has a per-frequency learning operator ``L`` whose ``|1 − L·G|``
        the check before the shot (:mod:`~hrt_gui.learning.model_based.forecast`) evaluates."""
        ...

    def concrete(self, drive: DriveSignal, settings: IterationSettings) -> IterationMethod:
        """The method that really computes the next drive from ``drive`` (itself, or a phase)."""
        ...

    def prepare(
        self,
        model: PlantModel,
        drive: DriveSignal,
        record: Record,
        target_velocity_m_s: FloatArray | float,
        settings: IterationSettings,
        target_time_s: FloatArray | None = None,
    ) -> Trial:
        """The record prepared as this method reads it (:mod:`hrt_gui.learning.trial`)."""
        ...

    def iterate(
        self,
        model: PlantModel,
        drive: DriveSignal,
        record: Record,
        target_velocity_m_s: FloatArray | float,
        settings: IterationSettings,
        *,
        limits: DriveLimits | None = None,
        clip: bool = False,
        target_time_s: FloatArray | None = None,
        trial: Trial | None = None,
    ) -> IterationResult:
        """The next drive from the previous drive and the record measured with it.

        ``trial`` is the record as :meth:`prepare` returns it; prepared here if None.
        """
        ...


@dataclass(frozen=True)
class _Method:
    """Common part of the registered methods."""

    name: str
    description: str

    @property
    def velocity_cutoff_Hz(self) -> float:
        return DEFAULT_VELOCITY_CUTOFF_HZ[self.name]

    @property
    def shot_check(self) -> bool:
        return False

    def concrete(self, drive: DriveSignal, settings: IterationSettings) -> IterationMethod:
        return self

    def prepare(
        self,
        model: PlantModel,
        drive: DriveSignal,
        record: Record,
        target_velocity_m_s: FloatArray | float,
        settings: IterationSettings,
        target_time_s: FloatArray | None = None,
    ) -> Trial:
        concrete = self.concrete(drive, settings)
        if concrete is not self:  # a phase of a phased method prepares as it reads
            return concrete.prepare(
                model, drive, record, target_velocity_m_s, settings, target_time_s
            )
        # The paper's methods read the region around the test.
        return prepare_trial(
            drive, record, target_velocity_m_s, settings.for_method(self.name), target_time_s
        )

    def update(self, drive: DriveSignal, settings: IterationSettings) -> tuple[Any, dict]:
        """The iteration function that computes the next drive and its own keywords."""
        raise NotImplementedError

    def iterate(
        self,
        model: PlantModel,
        drive: DriveSignal,
        record: Record,
        target_velocity_m_s: FloatArray | float,
        settings: IterationSettings,
        *,
        limits: DriveLimits | None = None,
        clip: bool = False,
        target_time_s: FloatArray | None = None,
        trial: Trial | None = None,
    ) -> IterationResult:
        # One call for every method: the function and its own keywords come from update().
        function, own = self.update(drive, settings)
        return function(
            model,
            drive,
            record,
            target_velocity_m_s,
            settings,
            limits=limits,
            clip=clip,
            target_time_s=target_time_s,
            trial=trial,
            **own,
        )


@dataclass(frozen=True)
class LinearMethod(_Method):
    """The linear method of Section 4.2 (:func:`~.paper.linear.linear_iteration`)."""

    @property
    def shot_check(self) -> bool:
        return True

    def update(self, drive: DriveSignal, settings: IterationSettings) -> tuple[Any, dict]:
        return linear_iteration, {}


@dataclass(frozen=True)
class NonlinearMethod(_Method):
    """The nonlinear inverse of Section 5.2 (:func:`~.paper.nonlinear.nonlinear_iteration`)."""

    perturb_velocity: bool = False

    def update(self, drive: DriveSignal, settings: IterationSettings) -> tuple[Any, dict]:
        return nonlinear_iteration, {"perturb_velocity": self.perturb_velocity}


@dataclass(frozen=True)
class PhasedMethod(_Method):
    """``first`` while the drive's iteration index is below ``nonlinear_iterations``, then
    ``then``."""

    first: _Method
    then: _Method

    def concrete(self, drive: DriveSignal, settings: IterationSettings) -> IterationMethod:
        index = drive_iteration_index(drive)
        return self.first if index < settings.nonlinear_iterations else self.then

    def update(self, drive: DriveSignal, settings: IterationSettings) -> tuple[Any, dict]:
        phase = (
            self.first
            if drive_iteration_index(drive) < settings.nonlinear_iterations
            else self.then
        )
        return phase.update(drive, settings)


@dataclass(frozen=True)
class ModelBasedMethod(_Method):
    """The model-based update (:func:`~.model_based.iteration.model_based_iteration`).

    ``options`` are passed to every call (default :class:`ModelBasedOptions`).
    """

    options: ModelBasedOptions | None = None

    @property
    def shot_check(self) -> bool:
        return True

    def prepare(
        self,
        model: PlantModel,
        drive: DriveSignal,
        record: Record,
        target_velocity_m_s: FloatArray | float,
        settings: IterationSettings,
        target_time_s: FloatArray | None = None,
    ) -> Trial:
        # The whole grid, on the run-up clock: the update runs the model from rest.
        return prepare_full(
            model,
            drive,
            record,
            target_velocity_m_s,
            settings.for_method(self.name),
            target_time_s,
            event_alignment=(self.options or ModelBasedOptions()).event_alignment,
        )

    def update(self, drive: DriveSignal, settings: IterationSettings) -> tuple[Any, dict]:
        return model_based_iteration, {"options": self.options}


_LINEAR = LinearMethod("linear", "Section 4.2: velocity error through the linear inverse model")
_NONLINEAR = NonlinearMethod("nonlinear", "Section 5.2: nonlinear inverse of demand motion")

#: Name → method, the default first.
REGISTRY: dict[str, IterationMethod] = {
    m.name: m
    for m in (
        ModelBasedMethod(
            "model-based", "beyond the paper: regularised update through the coupled model"
        ),
        _LINEAR,
        _NONLINEAR,
        NonlinearMethod(
            "nonlinear-velocity",
            "Section 5.2: nonlinear inverse with the demand perturbed by the error",
            perturb_velocity=True,
        ),
        PhasedMethod(
            "nonlinear-then-linear",
            "Section 6: nonlinear for the first iterations, then linear",
            first=_NONLINEAR,
            then=_LINEAR,
        ),
    )
}
#: Method names, the default first (CLI choices, GUI list).
METHODS = tuple(REGISTRY)
#: Methods the check before the shot applies to (the nonlinear ones have no operator L).
CHECKED_METHODS = tuple(name for name, method in REGISTRY.items() if method.shot_check)


def get_method(name: str) -> IterationMethod:
    """The registered method called ``name``; :class:`InputError` naming the choices if none."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise InputError(
            f"unknown method {name!r} (choose from {', '.join(METHODS)})", location="method"
        ) from None


def drive_iteration_index(drive: DriveSignal) -> int:
    """The iteration index a drive carries in its metadata (0 for an initial drive)."""
    try:
        return max(0, int(drive.metadata.get("iteration", "0")))
    except ValueError:
        return 0


def resolve_method(method: str, drive: DriveSignal, settings: IterationSettings) -> str:
    """The name of the method that computes the next drive from ``drive``.

    "model-based" (the default), "linear", "nonlinear" and "nonlinear-velocity" are
    themselves; "nonlinear-then-linear" is "nonlinear" or "linear" by the drive's
    iteration index (:func:`drive_iteration_index`).
    """
    return get_method(method).concrete(drive, settings).name


def prepare_for(
    method: str,
    model: PlantModel,
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings | None = None,
    target_time_s: FloatArray | None = None,
) -> Trial:
    """The record prepared as ``method`` reads it for the next drive from ``drive``.

    The one preparation of a trial: pass it to :func:`iterate` and to the check before
    the shot (:func:`~hrt_gui.learning.model_based.forecast.check_before_shot`, for the
    model-based method) so neither derives it again.
    """
    settings = (settings or IterationSettings()).with_updates(method=method)
    chosen = get_method(method).concrete(drive, settings)
    return chosen.prepare(model, drive, record, target_velocity_m_s, settings, target_time_s)


def iterate(
    method: str,
    model: PlantModel,
    drive: DriveSignal,
    record: Record,
    target_velocity_m_s: FloatArray | float,
    settings: IterationSettings | None = None,
    *,
    limits: DriveLimits | None = None,
    clip: bool = False,
    target_time_s: FloatArray | None = None,
    trial: Trial | None = None,
) -> IterationResult:
    """Compute the next drive from the previous drive and the test measured with it.

    Parameters
    ----------
    method
        One of :data:`METHODS` (see the module docstring; the default of
        :class:`IterationSettings` is :data:`~hrt_gui.learning.settings.DEFAULT_METHOD`).
    model
        Identified plant model (never the virtual machine's truth).
    drive
        The drive the record was measured with.
    record
        The test record (any source: rate, length and start are aligned).
    target_velocity_m_s
        Constant target (m/s), an array on the drive's grid, or a profile with
        ``target_time_s``.
    settings
        Window, c₁, filters, alignment; default :class:`IterationSettings`.
    limits
        Drive limits for the safety check (default ±full scale, default slew limit).
    clip
        Clip an unsafe drive instead of only reporting it in ``result.safety``.
    trial
        The record as the method prepares it (:func:`prepare_for`); prepared here, once,
        if None, and handed to the method.

    Returns
    -------
    IterationResult
        ``result.drive`` has the time grid of ``drive``; it is safe to play only if
        ``result.safety.ok`` (the writing functions refuse it otherwise).
        When it is not safe (only when ``drive`` itself fails the checks: the methods
        project onto the safe set), ``result.details["no_safe_drive"]`` says why and
        what to play instead. ``result.drive_record`` is the check that the record
        belongs to ``drive`` (its warnings, if any, are for the caller to show).

    Raises
    ------
    DriveRecordMismatch
        The record was not made with ``drive`` (nothing is computed).
    """
    settings = (settings or IterationSettings()).with_updates(method=method)
    chosen = get_method(method).concrete(drive, settings)
    full_scale = None if limits is None else limits.full_scale_V
    consistency = ensure_drive_record(drive, record, settings, full_scale_V=full_scale)
    if trial is None:
        trial = chosen.prepare(model, drive, record, target_velocity_m_s, settings, target_time_s)
    result = chosen.iterate(
        model,
        drive,
        record,
        target_velocity_m_s,
        settings,
        limits=limits,
        clip=clip,
        target_time_s=target_time_s,
        trial=trial,
    )
    result.details["requested_method"] = method
    if not result.safety.ok:
        # Never a bare refusal: the reason, and what to play instead.
        result.details["no_safe_drive"] = no_safe_drive_reason(
            drive, limits or default_limits(model.machine.drive_full_scale), result.safety
        )
    result.drive_record = consistency
    result.trial = trial
    return result
