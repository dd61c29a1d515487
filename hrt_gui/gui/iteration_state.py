"""What the iteration panel shows, as a plain object (no Qt): settings, history, check.

The iteration panel (:mod:`hrt_gui.gui.panels.iteration`) is composed of small widgets
and an :class:`~hrt_gui.gui.panels.iteration_controller.IterationController`; both read
the panel's state from one :class:`IterationState`, which wraps the session's iteration
history and the panel's settings (``session.setting("iteration")``, defaults filled in)
and answers every question about them that the panel asks: which run is pending, which
one the next drive learns from (:mod:`hrt_gui.learning.base_run`: the latest, or the best
so far), the profiling window (the paper's 10 ms before / 5 ms after the loading), what
the check before the shot of the pending drive shows, the line under the buttons.

It keeps the one piece of state the session does not: :attr:`IterationState.shot`, the
newest check before the shot (a result object that is not saved in the project file).
The session is duck-typed (``iterations``, ``model``, ``setting(key)``), so this module
imports no Qt and is tested with a plain stand-in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.gui import backend
from hrt_gui.gui.panels.iteration_method import c1_in_use
from hrt_gui.io.runs import CHANGE_RESIDUAL_SETTING, run_forecast
from hrt_gui.learning.base_run import base_run_index, trust_scale
from hrt_gui.learning.model_based.agreement import ForecastOutcome
from hrt_gui.learning.model_based.change_agreement import (
    change_agreement,
    change_penalty_factor,
    series_penalty_scale,
)
from hrt_gui.learning.settings import DEFAULT_LEARN_FROM, IterationSettings

if TYPE_CHECKING:
    from hrt_gui.gui.state import IterationRun

SETTINGS_KEY = "iteration"
#: The learning defaults are the API's (one source for CLI, GUI and API).
_LEARNING = IterationSettings()
DEFAULTS: dict[str, Any] = {
    "target_velocity_m_s": 5.0,
    "breaking_force_N": 50e3,
    "duration_s": 0.075,
    "rate_Hz": 10e3,
    "method": _LEARNING.method,
    "c1": 1.0,
    "use_model_c1": False,
    "p": _LEARNING.p,
    "window_before_s": _LEARNING.window_before_s,
    "window_after_s": _LEARNING.window_after_s,
    # Which run to learn from (hrt_gui.learning.base_run); one default with the benchmark.
    "learn_from": DEFAULT_LEARN_FROM,
}


def _headline_e_max(run: IterationRun) -> float:
    """e_max over the test (hit → break), else eq. 35 as written, m/s."""
    test = float(run.e_max_to_fracture_m_s)
    return test if np.isfinite(test) else float(run.e_max_m_s)


class IterationSession(Protocol):
    """What :class:`IterationState` reads of the session (:class:`~hrt_gui.gui.state.Session`)."""

    @property
    def iterations(self) -> list[IterationRun]: ...

    @property
    def model(self) -> Any: ...

    def setting(self, key: str) -> Any: ...


@dataclass
class CheckView:
    """How the check before the shot of the pending drive is shown.

    Attributes
    ----------
    check
        The check result (a ``ShotCheck``) when one was made for the pending drive.
    lines
        The stored text of a check (from the project file) when no result is at hand.
    stale
        The model changed after the check was made.
    note
        What the banner says when there is no check.
    forecast
        ``(time_s, velocity_m_s)`` of the check's forecast of the next run when it is a
        curve of its own (the model-based update's prediction *is* the forecast: None then).
    """

    check: Any = None
    lines: list[str] | None = None
    stale: bool = False
    note: str = ""
    forecast: tuple[np.ndarray, np.ndarray] | None = None


class IterationState:
    """The iteration panel's settings and history lookups (Qt-free).

    Parameters
    ----------
    session
        The session whose iteration history and settings this state reads.

    Attributes
    ----------
    shot
        ``(drive, model, ShotCheck or None)`` of the newest check before the shot; it is
        shown while that drive object is the pending one, marked stale once the session's
        model is another.
    """

    def __init__(self, session: IterationSession) -> None:
        self.session = session
        self.shot: tuple[Any, Any, Any] | None = None

    # -- settings ------------------------------------------------------------------------
    def values(self) -> dict[str, Any]:
        """The panel's settings (defaults filled in)."""
        return {**DEFAULTS, **(self.session.setting(SETTINGS_KEY) or {})}

    def target_velocity_m_s(self) -> float:
        """The constant target velocity, m/s."""
        return float(self.values()["target_velocity_m_s"])

    def c1_setting(self) -> float | None:
        """c₁ of the settings (eq. 19), None when the model's c₁(U) is to be used."""
        v = self.values()
        return None if v["use_model_c1"] else float(v["c1"])

    def c1_in_use(self) -> tuple[float | None, str]:
        """The c₁ of eq. 19 the chosen method uses for the next drive, and its source."""
        v = self.values()
        return c1_in_use(str(v["method"]), self.session.model, v)

    def learning_values(self) -> dict[str, Any]:
        """The settings :func:`hrt_gui.gui.backend.iteration_settings` takes."""
        v = self.values()
        return {
            "method": v["method"],
            "c1": self.c1_setting(),
            "p": float(v["p"]),
            "window_before_s": float(v["window_before_s"]),
            "window_after_s": float(v["window_after_s"]),
        }

    # -- history -------------------------------------------------------------------------
    @property
    def runs(self) -> list[IterationRun]:
        """The iteration history, oldest first."""
        return self.session.iterations

    def latest_measured(self) -> IterationRun | None:
        """The newest run that has a record."""
        runs = [r for r in self.runs if r.record is not None]
        return runs[-1] if runs else None

    def _errors_and_parents(self) -> tuple[list[float | None], list[int | None]]:
        runs = self.runs
        # "Worse" and "best" by the headline figure, the test from hit to break; eq. 35 as
        # written only for a record whose break was not found.
        errors = [None if r.record is None else _headline_e_max(r) for r in runs]
        parents = [r.settings.get("learned_from") for r in runs]
        # Runs are listed in index order; parents name runs by index.
        position = {r.index: k for k, r in enumerate(runs)}
        return errors, [None if q is None else position.get(int(q)) for q in parents]

    def base_run(self) -> IterationRun | None:
        """The measured run the next drive learns from (the ``learn from`` setting)."""
        runs = self.runs
        errors, parents = self._errors_and_parents()
        policy = str(self.values()["learn_from"])
        try:
            return runs[base_run_index(errors, policy, parents)]
        except InputError:  # no run with a test yet: the newest one explains what is missing
            return self.latest_measured()

    def base_trust_scale(self, run: IterationRun) -> float:
        """Factor on the next change learnt from ``run``: below 1 only for ``"trust"``."""
        if str(self.values()["learn_from"]) != "trust":
            return 1.0
        errors, parents = self._errors_and_parents()
        position = [r.index for r in self.runs].index(run.index)
        return trust_scale(errors, parents, position)

    def q_penalty_scale(self, base: IterationRun | None = None) -> float:
        """Factor on the model-based update's λ_Q from how the forecasts came true.

        Every measured run whose drive carries the forecast it was computed with
        (``forecast_e_max_test_m_s`` in its settings) and whose parent is measured
        gives one outcome of :func:`hrt_gui.learning.model_based.agreement.penalty_scale`.
        For an update learnt from ``base``, the factor of
        :meth:`change_penalty_factor` multiplies it (at most
        :data:`~hrt_gui.learning.model_based.agreement.SCALE_LIMIT`).
        """
        runs = self.runs
        by_index = {r.index: r for r in runs}
        outcomes = []
        for run in runs:
            forecast = run_forecast(run)
            parent = by_index.get(run.settings.get("learned_from"))  # type: ignore[arg-type]
            if forecast is None or run.record is None or parent is None or parent.record is None:
                continue
            outcomes.append(
                ForecastOutcome(
                    float(parent.e_max_to_fracture_m_s),
                    forecast,
                    float(run.e_max_to_fracture_m_s),
                )
            )
        return series_penalty_scale(outcomes, None if base is None else self._residual(base))

    def change_residual(self, run: IterationRun) -> float | None:
        """How ``run``'s update foresaw the change its shot measured (None: cannot tell).

        Needs the run's record, its model-based forecast (the velocity the update
        forecast, ``forecast_velocity_m_s``, with ``forecast_e_max_test_m_s`` in its
        settings) and its parent's record
        (:func:`hrt_gui.learning.model_based.change_agreement.change_agreement`).
        """
        parent = {r.index: r for r in self.runs}.get(run.settings.get("learned_from"))  # type: ignore[arg-type]
        forecast = run.forecast_velocity_m_s
        if run.record is None or parent is None or parent.record is None or forecast is None:
            return None
        if run_forecast(run) is None:
            return None
        if np.shape(forecast) != np.shape(run.drive.time_s):
            return None
        agreement = change_agreement(parent.record, run.record, run.drive.time_s, forecast)
        residual = agreement.relative_residual
        return float(residual) if np.isfinite(residual) else None

    def change_penalty_factor(self, base: IterationRun) -> float:
        """Factor on λ_Q for an update learnt from ``base``: 4 when its change was
        foreseen worse than none (:mod:`hrt_gui.learning.model_based.change_agreement`)."""
        return change_penalty_factor(self._residual(base))

    @staticmethod
    def _residual(run: IterationRun) -> float | None:
        """The change residual ``run`` keeps in its settings, if it is a number."""
        residual = run.settings.get(CHANGE_RESIDUAL_SETTING)
        if isinstance(residual, bool) or not isinstance(residual, int | float):
            return None
        return float(residual)

    def forecast_plant(self, run: IterationRun) -> str:
        """The forecast plant ``run``'s lineage has fixed ("linear"), else "auto".

        A drive computed after a shot showed the linear plant the better forecaster
        carries ``forecast_plant`` in its settings
        (:mod:`hrt_gui.learning.model_based.plant_choice`); the choice holds for the
        drives learnt from it, as ``hrt iterate --history`` reads it
        (:mod:`hrt_gui.learning.series`).
        """
        by_index = {r.index: r for r in self.runs}
        seen: set[int] = set()
        current: IterationRun | None = run
        while current is not None and current.index not in seen:
            if current.settings.get("forecast_plant") == "linear":
                return "linear"
            seen.add(current.index)
            current = by_index.get(current.settings.get("learned_from"))  # type: ignore[arg-type]
        return "auto"

    def forecast_pair(self, run: IterationRun) -> tuple[IterationRun, float] | None:
        """``run``'s parent and the forecast made for ``run``'s drive, if both are known.

        What :func:`~hrt_gui.learning.model_based.plant_choice.plant_after_shot` needs
        to ask how well each plant foresaw ``run``.
        """
        forecast = run_forecast(run)
        parent = {r.index: r for r in self.runs}.get(run.settings.get("learned_from"))  # type: ignore[arg-type]
        if forecast is None or run.record is None or parent is None or parent.record is None:
            return None
        return parent, forecast

    def source_run(self, pending: IterationRun | None) -> IterationRun | None:
        """The run a pending drive was learnt from (else :meth:`base_run`)."""
        parent = None if pending is None else pending.settings.get("learned_from")
        found = [r for r in self.runs if parent is not None and r.index == parent]
        return found[0] if found else self.base_run()

    def next_index(self) -> int:
        """Index of a drive appended to the history now."""
        runs = self.runs
        return runs[-1].index + 1 if runs else 0

    def pending(self) -> IterationRun | None:
        """The newest run if its drive has not been played yet."""
        runs = self.runs
        return runs[-1] if runs and runs[-1].record is None else None

    def velocities(self) -> list[np.ndarray | None]:
        """Measured velocity of each run (None for a drive not played yet)."""
        return [
            None if r.record is None else backend.measured_velocity(r.record) for r in self.runs
        ]

    # -- profiling window ----------------------------------------------------------------
    def _loading_span(self) -> tuple[float, float] | None:
        run = self.base_run()
        return None if run is None else backend.loading_span(run.record)

    def window(self) -> tuple[float, float] | None:
        """Profiling window on the record learnt from: the loading widened by before/after."""
        span = self._loading_span()
        if span is None:
            return None
        v = self.values()
        return span[0] - float(v["window_before_s"]), span[1] + float(v["window_after_s"])

    def window_values(self, t0: float, t1: float) -> dict[str, Any] | None:
        """The settings with the window ``t0``…``t1`` (s); None without a loading to refer to."""
        span = self._loading_span()
        if span is None:
            return None
        values = self.values()
        values["window_before_s"] = max(0.0, span[0] - t0)
        values["window_after_s"] = max(0.0, t1 - span[1])
        return values

    # -- what the panel shows ------------------------------------------------------------
    def pending_summary(self) -> str:
        """The safety report and the facts of the check of the pending drive ("" if none)."""
        pending = self.pending()
        if pending is None:
            return ""
        lines = [f"newest drive {pending.index}: {pending.settings.get('safety', 'not checked')}"]
        # The facts of the check here; its warnings stand out in the banner.
        check = [
            line
            for line in pending.settings.get("check_before_shot") or []
            if not line.startswith("WARNING")
        ]
        if check:
            lines += ["check before the shot:", *check]
        return "\n".join(lines)

    def check_view(self) -> CheckView:
        """How the check before the shot of the pending drive is shown."""
        pending = self.pending()
        shot = self.shot if pending is not None else None
        if shot is not None and shot[0] is not pending.drive:
            shot = None  # made for another drive (or a project opened from file)
        check = None if shot is None else shot[2]
        if pending is None:
            view = CheckView(note="no drive waiting to be played")
        elif check is not None:
            view = CheckView(check=check, stale=shot[1] is not self.session.model)
        elif shot is not None:
            view = CheckView(note=f"no per-frequency check for the {pending.method} method")
        elif pending.index == 0:
            view = CheckView(note="initial drive: nothing measured to check with")
        else:
            view = CheckView(lines=pending.settings.get("check_before_shot"))
        forecast = None if check is None else check.forecast_velocity_m_s
        predicted = None if pending is None else pending.predicted_velocity_m_s
        # The model-based update's own prediction *is* the check's forecast: one curve.
        if not (
            forecast is None
            or np.shape(forecast) != np.shape(pending.drive.time_s)
            or (predicted is not None and np.array_equal(forecast, predicted))
        ):
            view.forecast = (pending.drive.time_s, forecast)
        return view

    def prediction(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(time_s, velocity_m_s)`` the model predicts for the pending drive, if any."""
        pending = self.pending()
        if pending is None or pending.predicted_velocity_m_s is None:
            return None
        return pending.drive.time_s, pending.predicted_velocity_m_s
