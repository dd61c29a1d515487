"""The iteration panel's controller: every action of the operator's loop, no widget code.

:class:`IterationController` turns the panel's buttons into calls of the core through
:mod:`hrt_gui.gui.backend` and :mod:`~hrt_gui.gui.panels.iteration_calls`, run in the
panel's worker, and writes what comes back into the session's iteration history (which
redraws the panel through the session's ``iterations_changed``):

* :meth:`~IterationController.make_initial_drive` — the constant drive of the calibration
  table (Section 4.3, step 1), refused or doubted by the plausibility checks
  (:mod:`hrt_gui.learning.plausibility`), as the next drive is;
* :meth:`~IterationController.run_on_virtual_machine`,
  :meth:`~IterationController.attach_record` — a run and its errors of eq. 35 (Table 1);
* :meth:`~IterationController.fit` — the next drive of the chosen method (eq. 26–28 or
  the nonlinear inverse of eq. 29–34) with the model's prediction and the check before
  the shot;
* :meth:`~IterationController.export` — the drive through the safety check;
* :meth:`~IterationController.check_pending`, :meth:`~IterationController.warm_start` —
  the check before the shot redone, and the first drive for a new specimen;
* :meth:`~IterationController.check_pair` — the drive ↔ record check of the run learnt
  from, which blocks learning and export.

It talks to the panel only through :class:`IterationView` (messages, questions, the
status line, the worker, the finished signal, the plausibility doubts and the pair
check's banner), and reads the
history and settings through :class:`~hrt_gui.gui.iteration_state.IterationState`. The
iteration history is not on the undo stack (a run cannot be un-run); the settings are.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.gui import backend
from hrt_gui.gui.commands import set_setting
from hrt_gui.gui.iteration_state import SETTINGS_KEY, IterationState
from hrt_gui.gui.panels.iteration_calls import check_method, pair_check, shot_check
from hrt_gui.gui.panels.iteration_warm_control import WarmStartActions
from hrt_gui.gui.state import IterationRun
from hrt_gui.io.runs import CHANGE_RESIDUAL_SETTING, FORECAST_SETTING
from hrt_gui.learning.model_based.change_agreement import caution_summary
from hrt_gui.learning.settings import METRIC_VELOCITY_CUTOFF_HZ
from hrt_gui.signals.metrics import metric_label
from hrt_gui.tasks import CancelToken, ProgressCallback

#: The one reported e_max: eq. 35 on the 500 Hz velocity, as ``hrt metrics`` prints it.
METRIC = metric_label(METRIC_VELOCITY_CUTOFF_HZ)

#: Work for the panel's worker: ``fn(progress, cancel) -> result``.
Work = Callable[[ProgressCallback, CancelToken], Any]

#: Settings the drive ↔ record check depends on.
PAIR_SETTING_NAMES = (
    "align",
    "time_offset_s",
    "force_threshold_N",
    "window_before_s",
    "window_after_s",
)


class IterationView(Protocol):
    """What :class:`IterationController` asks of the panel that shows it."""

    def show_error(self, title: str, exc: BaseException) -> None:
        """Show an error dialog."""

    def inform(self, title: str, text: str) -> None:
        """Show an information dialog."""

    def confirm(self, title: str, text: str) -> bool:
        """Ask a yes/no question; True for yes."""

    def set_status(self, text: str) -> None:
        """Show ``text`` in the status line."""

    def run_task(self, fn: Work, description: str, on_result: Callable[[Any], None]) -> int:
        """Run ``fn`` in the panel's worker; ``on_result`` gets its result."""

    def finished(self, result: Any) -> None:
        """An action's result was applied (the panel's ``fit_finished``)."""

    def show_doubts(self, doubts: list[str]) -> None:
        """Show the plausibility warnings of the model in use (none: hide them)."""

    def show_pair_check(self, check: Any, blocked: bool) -> None:
        """Show the drive ↔ record check of the run learnt from."""


class IterationController(WarmStartActions):
    """The actions of the iteration panel (see the module docstring).

    Parameters
    ----------
    session, undo_stack
        The session whose history the actions extend, and the stack setting edits go on.
    state
        The panel's :class:`~hrt_gui.gui.iteration_state.IterationState`.
    view
        The panel (:class:`IterationView`).

    Attributes
    ----------
    pair
        The drive ↔ record check shown (None when the run learnt from has no record).
    """

    def __init__(self, session: Any, undo_stack: Any, state: IterationState, view: IterationView):
        self.session = session
        self.undo_stack = undo_stack
        self.state = state
        self.view = view
        self.pair: Any = None
        self._pair_key: tuple[Any, ...] | None = None

    # -- settings ------------------------------------------------------------------------
    def set_value(self, key: str, value: Any) -> None:
        """Set one setting (undoable); an unchanged value is not pushed."""
        values = self.state.values()
        if values.get(key) == value or (
            isinstance(value, float)
            and math.isclose(values.get(key, math.nan), value, rel_tol=1e-12)
        ):
            return
        values[key] = value
        set_setting(self.undo_stack, self.session, SETTINGS_KEY, values, f"set iteration {key}")

    def set_window(self, t0: float, t1: float) -> None:
        """Set the profiling window drawn or dragged on the velocity plot (s)."""
        values = self.state.window_values(t0, t1)
        if values is None:
            self.view.set_status("the profiling window needs a run with loading (force > 1 kN)")
            return
        set_setting(self.undo_stack, self.session, SETTINGS_KEY, values, "move profiling window")

    def learning_settings(self) -> Any:
        """:class:`~hrt_gui.learning.settings.IterationSettings` from the panel's settings."""
        return backend.iteration_settings(self.state.learning_values())

    def settings_or_report(self) -> Any:
        """:meth:`learning_settings`, or None after showing why they are invalid."""
        try:
            return self.learning_settings()
        except InputError as exc:
            self.view.show_error("Invalid settings", exc)
            return None

    # -- drive <-> record ----------------------------------------------------------------
    @property
    def pair_blocked(self) -> bool:
        """True while the record learnt from is refused as not made with its drive."""
        return self.pair is not None and self.pair.refused

    def check_pair(self) -> Any:
        """Check (and show) that the record learnt from was made with its drive.

        The check is cached per (drive, record) object pair and the settings it reads.
        """
        model = self.session.model
        try:
            settings = self.learning_settings()
        except InputError:
            settings = None  # invalid settings are reported when they are used
        full_scale = None if model is None else model.machine.drive_full_scale
        run = self.state.base_run()
        if run is None or run.record is None:
            self.pair, self._pair_key = None, None
        else:
            values = tuple(getattr(settings, n, None) for n in PAIR_SETTING_NAMES)
            key = (run.drive, run.record, values, full_scale)
            old = self._pair_key
            same = old is not None and key[0] is old[0] and key[1] is old[1]
            if not same or key[2:] != old[2:] or self.pair is None:
                self.pair = pair_check(run.drive, run.record, settings, full_scale, str(run.index))
                self._pair_key = key
        self.view.show_pair_check(self.pair, self.pair_blocked)
        return self.pair

    def pair_refused(self, title: str) -> bool:
        """True (after saying why) when the record learnt from does not belong to its drive."""
        self.check_pair()
        if not self.pair_blocked:
            return False
        from hrt_gui.learning.drive_record_check import DriveRecordMismatch

        error = DriveRecordMismatch(self.pair)
        self.view.set_status(f"{title}: {error}")
        self.view.show_error(title, error)
        return True

    # -- prediction ----------------------------------------------------------------------
    def refresh_prediction(self) -> bool:
        """Recompute the model's prediction of the pending drive (after a model edit).

        Returns False when there is nothing to predict from. The check before the shot is
        not redone here (it takes a worker task, which would cancel a running one); it is
        marked stale until :meth:`check_pending`.
        """
        pending = self.state.pending()
        measured = self.state.source_run(pending)
        if pending is None or measured is None or self.session.model is None or pending.index == 0:
            return False
        pending.predicted_velocity_m_s = backend.predicted_velocity(
            self.session.model,
            pending.drive,
            measured.record,
            self.state.target_velocity_m_s(),
            self.state.c1_setting(),
        )
        return True

    # -- the loop ------------------------------------------------------------------------
    def make_initial_drive(self) -> None:
        """Start a new history with the constant drive of the calibration table."""
        model = self.session.model
        if model is None:
            self.view.show_error("No model", InputError("identify or load a model first"))
            return
        v = self.state.values()
        try:
            doubts = backend.initial_drive_checks(
                model, float(v["target_velocity_m_s"]), float(v["duration_s"])
            )
            drive = backend.initial_drive(
                model, float(v["target_velocity_m_s"]), float(v["duration_s"]), float(v["rate_Hz"])
            )
        except InputError as exc:
            self.view.show_error("No initial drive", exc)
            return
        if self.session.iterations and not self.view.confirm(
            "Start a new iteration history?",
            f"The {len(self.session.iterations)} runs of the current history are removed"
            " from the project (save it first to keep them).",
        ):
            return
        self.session.truncate_iterations(0)
        self.session.add_iteration(
            IterationRun(0, drive, method="initial", settings={"safety": "initial drive"})
        )
        self.view.set_status(
            f"initial drive {float(drive.drive_V[0]):.3f} V for {v['target_velocity_m_s']:g} m/s"
        )
        self.view.show_doubts(doubts)

    def run_on_virtual_machine(self) -> None:
        """Play the pending drive on the virtual machine in the worker."""
        pending = self.state.pending()
        if pending is None:
            self.view.show_error(
                "Nothing to run",
                InputError("make an initial drive or compute the next one first"),
            )
            return
        force = float(self.state.values()["breaking_force_N"])
        first = self.session.iterations[0].settings.get("slack_m")
        slack = None if first is None or pending.index == 0 else float(first)

        def work(progress, cancel):
            progress(0.1, "simulating the test")
            return backend.run_virtual_test(pending.drive, force, seed=pending.index, slack_m=slack)

        def done(out: tuple[Any, float | None]) -> None:
            record, slack_used = out
            if slack_used is not None:
                pending.settings["slack_m"] = float(slack_used)
            self.attach_record(record)

        self.view.run_task(work, "Running on the virtual machine", done)

    def attach_record(self, record: Any) -> None:
        """The pending drive was played: store its record and errors (eq. 35)."""
        pending = self.state.pending()
        if pending is None:
            self.view.show_error(
                "No pending drive", InputError("there is no drive waiting for a record")
            )
            return
        e_max, e_mean, test_max, test_mean = backend.errors(
            record, self.state.target_velocity_m_s()
        )
        pending.record, pending.e_max_m_s, pending.e_mean_m_s = record, e_max, e_mean
        pending.e_max_to_fracture_m_s, pending.e_mean_to_fracture_m_s = test_max, test_mean
        residual = self.state.change_residual(pending)
        if residual is not None:
            # Kept with the run: the next update learnt from it reads it (and after a reload).
            pending.settings[CHANGE_RESIDUAL_SETTING] = residual
        self.session.update_iteration(len(self.session.iterations) - 1, pending)
        self.view.set_status(
            f"run {pending.index}: e_max {METRIC} {e_max:.3f} m/s, e_mean {e_mean:.3f} m/s"
        )
        self.view.finished(pending)

    def import_record(self, path: Path, options: Any = None) -> None:
        """Attach a measured record file to the pending drive.

        ``options`` (:class:`~hrt_gui.io.import_options.ImportOptions`) say how to read
        it; ``None`` auto-detects.
        """
        from hrt_gui.gui.demo import read_any_record
        from hrt_gui.io.import_options import read_imported

        try:
            record = (
                read_any_record(Path(path)) if options is None else read_imported(path, options)
            )
        except InputError as exc:
            self.view.show_error("Cannot read the record", exc)
            return
        self.attach_record(record)

    def fit(self) -> None:
        """Compute the next drive in the worker, with the predicted response."""
        run, model = self.state.base_run(), self.session.model
        if run is None or model is None or self.state.pending() is not None:
            self.view.show_error(
                "Nothing to learn from",
                InputError("run the newest drive (or import its record) before computing the next"),
            )
            return
        settings = self.settings_or_report()
        if settings is None or self.pair_refused("Next drive not computed"):
            return
        target = self.state.target_velocity_m_s()
        try:
            self.view.show_doubts(backend.learning_checks(model, target))
        except InputError as exc:
            self.view.show_error("Next drive not computed", exc)
            return
        method = str(self.state.values()["method"])
        c1 = self.state.c1_setting()
        full_scale = model.machine.drive_full_scale
        scale = self.state.base_trust_scale(run)
        settings = settings.with_updates(
            q_penalty_scale=self.state.q_penalty_scale(run),
            forecast_plant=self.state.forecast_plant(run),
        )
        pair = self.state.forecast_pair(run) if method == "model-based" else None
        drive = run.drive.__class__(
            run.drive.time_s, run.drive.drive_V, {**run.drive.metadata, "iteration": str(run.index)}
        )

        def work(progress, cancel):
            from hrt_gui.learning.model_based.plant_choice import plant_after_shot

            step_settings = settings
            if pair is not None and settings.forecast_plant == "auto":
                progress(0.05, "which plant foresaw the last shot")
                parent, forecast = pair
                plant, _ = plant_after_shot(
                    model,
                    parent.drive,
                    parent.record,
                    drive,
                    run.record,
                    forecast,
                    target,
                    settings,
                )
                step_settings = settings.with_updates(forecast_plant=plant)
                cancel.check()
            progress(0.1, f"{method} iteration")
            result = backend.iterate(
                method, model, drive, run.record, target, step_settings, trust_scale=scale
            )
            cancel.check()
            progress(0.8, "predicting the next run")
            predicted = result.predicted_velocity
            if predicted is None or np.shape(predicted) != np.shape(result.drive.time_s):
                predicted = backend.predicted_velocity(model, result.drive, run.record, target, c1)
            report = result.safety or backend.check_drive(
                result.drive, run.drive, result.window, full_scale
            )
            cancel.check()
            progress(0.9, "check before the shot")
            check = shot_check(
                model,
                drive,
                run.record,
                result.drive,
                target,
                settings,
                str(result.method),
                trial=result.trial,
                break_split=bool(result.details.get("break_split", False)),
            )
            return result, predicted, report, check

        self.view.run_task(
            work, "Computing the next drive", lambda out: self._apply(run, model, *out)
        )

    def _apply(
        self, run: IterationRun, model: Any, result: Any, predicted: Any, report: Any, check: Any
    ) -> None:
        if not report.ok:
            # Only a drive that is itself unsafe leaves nothing safe to follow it.
            reason = result.details.get("no_safe_drive", report.summary())
            self.view.show_error("No safe next drive", InputError(reason))
            return
        # The forecast is kept with the drive: the ratio test of the next update reads it
        # (agreement.py); a change shrunk by the trust policy no longer has one.
        forecast = result.details.get("forecast_e_max_test_m_s")
        extra: dict[str, Any] = {}
        if (
            "trust_scale" not in result.details
            and isinstance(forecast, float)
            and np.isfinite(forecast)
        ):
            extra[FORECAST_SETTING] = forecast
        if "q_penalty_scale" in result.details:
            extra["q_penalty_scale"] = float(result.details["q_penalty_scale"])
        plant = result.details.get("forecast_plant", "auto")
        if plant != "auto":
            extra["forecast_plant"] = plant
        index = self._add_drive(
            run, model, result, str(result.method), predicted, report, check, **extra
        )
        if FORECAST_SETTING in extra:
            # The update's own forecast, kept apart from the prediction shown (which a
            # model edit redoes): the run's change is rated against it.
            self.session.iterations[-1].forecast_velocity_m_s = np.asarray(predicted)
        caution = ""
        scale = extra.get("q_penalty_scale", 1.0)
        factor = self.state.change_penalty_factor(run)
        if scale != 1.0 or factor != 1.0:
            # Say why the update is more (or less) cautious than the first one was, also
            # when the two reasons cancel.
            rated = ""
            if factor != 1.0:
                rated = f"run {run.index}'s change foreseen worse than none × {factor:g}"
            caution = "; " + caution_summary(scale, "earlier forecasts", rated)
        if plant != "auto":
            caution += f"; forecast with the {plant} plant (it foresaw an earlier shot better)"
        self.view.set_status(
            f"drive {index} ({result.method}, learnt from run {run.index}) ready:"
            f" {report.summary()}{caution}{stall_note(result.details)}"
        )
        self.view.finished(result)

    def _add_drive(
        self,
        run: IterationRun,
        model: Any,
        result: Any,
        method: str,
        predicted: Any,
        report: Any,
        check: Any,
        **extra: Any,
    ) -> int:
        """Append ``result.drive``, learnt from ``run``, as the pending drive; its index.

        It keeps its safety report, profiling window and check before the shot (whose
        result object is shown while the drive is pending); ``extra`` adds to its settings.
        """
        index = self.state.next_index()
        result.drive.metadata["iteration"] = str(index)
        self.state.shot = (result.drive, model, check)
        settings = {
            "learned_from": run.index,
            "safety": report.summary(),
            "window_s": list(map(float, result.window)),
            "check_before_shot": [] if check is None else check.summary_lines(),
            **extra,
        }
        self.session.add_iteration(
            IterationRun(
                index,
                result.drive,
                method=method,
                predicted_velocity_m_s=np.asarray(predicted),
                settings=settings,
            )
        )
        return index

    def export(self, path: Path) -> tuple[Any, Any] | None:
        """Check and write the newest drive; shows the safety summary (or the refusal)."""
        runs = self.session.iterations
        if not runs or self.session.model is None:
            return None
        if self.pair_refused("Drive not exported"):
            return None
        newest = runs[-1]
        parent = self.state.source_run(newest) if "learned_from" in newest.settings else None
        previous = parent.drive if parent is not None else runs[-2].drive if len(runs) > 1 else None
        window = tuple(newest.settings["window_s"]) if "window_s" in newest.settings else None
        try:
            written, report = backend.export_drive(
                path, newest.drive, previous, window, self.session.model.machine.drive_full_scale
            )
        except InputError as exc:  # UnsafeDriveError included: nothing was written
            self.view.show_error("Drive not exported", exc)
            return None
        self.view.inform("Drive exported", f"{path}\n\nsafety check: {report.summary()}")
        self.view.set_status(f"exported drive {newest.index} to {path}: {report.summary()}")
        return written, report

    # -- check before the shot -----------------------------------------------------------
    def check_pending(self) -> None:
        """Redo the check before the shot of the pending drive in the worker.

        After a model edit, or for a project opened from file (whose check results are
        not saved, only their text).
        """
        pending, model = self.state.pending(), self.session.model
        measured = self.state.source_run(pending)
        if pending is None or measured is None or model is None or pending.index == 0:
            self.view.show_error(
                "Nothing to check",
                InputError("compute a next drive (or a warm start) after a measured run first"),
            )
            return
        settings = self.settings_or_report()
        if settings is None:
            return
        target = self.state.target_velocity_m_s()
        method = pending.settings.get("check_method", check_method(pending.method))
        scale = float((pending.settings.get("warm_start") or {}).get("force_ratio", 1.0))

        def work(progress, cancel):
            progress(0.1, "check before the shot")
            return shot_check(
                model,
                measured.drive,
                measured.record,
                pending.drive,
                target,
                settings,
                method,
                specimen_scale=scale,
            )

        def done(check: Any) -> None:
            runs = self.session.iterations
            if not runs or runs[-1] is not pending:
                return  # the history moved on while the check ran
            self.state.shot = (pending.drive, model, check)
            if check is not None:
                pending.settings["check_before_shot"] = check.summary_lines()
            self.session.update_iteration(len(runs) - 1, pending)
            self.view.set_status(
                "check before the shot: "
                + ("no per-frequency check" if check is None else check_summary(check))
            )
            self.view.finished(check)

        self.view.run_task(work, "Checking the next drive", done)


def check_summary(check: Any) -> str:
    """One line on a check before the shot (for the status line)."""
    if check.ok:
        return f"no warning (converges up to {check.trusted_up_to_Hz:.0f} Hz)"
    return f"{len(check.warnings)} warning(s): {check.warnings[0]}"


def stall_note(details: dict[str, Any]) -> str:
    """What the status line adds when the update's least squares took no step."""
    state = details.get("stall_minimax")
    if state == "used":
        return "; no step of the least squares, solved again towards the test's largest error"
    if state in ("no gain", "not tried"):
        return "; no change found: the drive repeats the last one"
    return ""
