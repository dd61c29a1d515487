"""The iteration panel's issue-8 actions: the check before the shot and the warm start.

:class:`NextShotActions` is a mixin of :class:`~hrt_gui.gui.panels.iteration.IterationPanel`
(kept apart so that the panel file stays readable). It uses the panel's session, worker
(``run_task``), plots and settings, and adds:

* :meth:`~NextShotActions.check_pending` — the model's check of the pending drive, redone
  in the worker (after a model edit, or for a project opened from file);
* :meth:`~NextShotActions.warm_start` — the first drive for a new specimen from the last
  converged one, safety-checked and checked before the shot, which becomes the pending
  drive to run or export;
* :meth:`~NextShotActions.check_pair` and :meth:`~NextShotActions.pair_refused` — the drive
  ↔ record check of the run learnt from
  (:mod:`~hrt_gui.gui.panels.iteration_consistency`), which blocks learning and export.

The iteration history is not on the undo stack (a run cannot be un-run), so the warm start
is not undoable either, like "Compute next drive"; the settings it changes are.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from PySide6.QtWidgets import QDialog, QMessageBox

from hrt_gui.errors import InputError
from hrt_gui.gui import backend
from hrt_gui.gui.crash import show_error
from hrt_gui.gui.panels.iteration_check import check_method, shot_check
from hrt_gui.gui.panels.iteration_warm import WarmStartDialog, reference_force_N, warm_start_drive
from hrt_gui.gui.state import IterationRun


class NextShotActions:
    """Check before the shot and warm start (mixin of the iteration panel).

    Attributes
    ----------
    shot
        ``(drive, model, ShotCheck or None)`` of the newest check; it is shown while that
        drive object is the pending one, marked stale once the session's model is another.
    """

    shot: tuple[Any, Any, Any] | None = None

    # -- check before the shot ---------------------------------------------------------
    def _show_check(self, pending: IterationRun | None) -> None:
        """The check before the shot of the pending drive: banner, curves and forecast."""
        shot = self.shot if pending is not None else None
        if shot is not None and shot[0] is not pending.drive:
            shot = None  # made for another drive (or a project opened from file)
        check = None if shot is None else shot[2]
        if pending is None:
            self.plots.set_shot_check(None, note="no drive waiting to be played")
        elif check is not None:
            self.plots.set_shot_check(check, stale=shot[1] is not self.session.model)
        elif shot is not None:
            self.plots.set_shot_check(
                None, note=f"no per-frequency check for the {pending.method} method"
            )
        elif pending.index == 0:
            self.plots.set_shot_check(None, note="initial drive: nothing measured to check with")
        else:
            self.plots.set_shot_check(None, lines=pending.settings.get("check_before_shot"))
        forecast = None if check is None else check.forecast_velocity_m_s
        predicted = None if pending is None else pending.predicted_velocity_m_s
        # The model-based update's own prediction *is* the check's forecast: one curve.
        if (
            forecast is None
            or np.shape(forecast) != np.shape(pending.drive.time_s)
            or (predicted is not None and np.array_equal(forecast, predicted))
        ):
            self.plots.set_forecast(None, None)
        else:
            self.plots.set_forecast(pending.drive.time_s, forecast)

    def check_pending(self) -> None:
        """Redo the check before the shot of the pending drive in the worker."""
        pending, model = self.pending(), self.session.model
        measured = self.source_run(pending)
        if pending is None or measured is None or model is None or pending.index == 0:
            show_error(
                self,
                "Nothing to check",
                InputError("compute a next drive (or a warm start) after a measured run first"),
            )
            return
        settings = self.settings_or_report()
        if settings is None:
            return
        target = float(self.values()["target_velocity_m_s"])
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
            self.shot = (pending.drive, model, check)
            if check is not None:
                pending.settings["check_before_shot"] = check.summary_lines()
            self.session.update_iteration(len(runs) - 1, pending)
            self.status.setText(
                "check before the shot: "
                + ("no per-frequency check" if check is None else self._check_summary(check))
            )
            self.fit_finished.emit(check)

        self.run_task(work, "Checking the next drive", done)

    @staticmethod
    def _check_summary(check: Any) -> str:
        if check.ok:
            return f"no warning (converges up to {check.trusted_up_to_Hz:.0f} Hz)"
        return f"{len(check.warnings)} warning(s): {check.warnings[0]}"

    # -- drive <-> record ----------------------------------------------------------------
    def check_pair(self) -> Any:
        """Check (and show) that the record learnt from was made with its drive."""
        model = self.session.model
        try:
            settings = self.learning_settings()
        except InputError:
            settings = None  # invalid settings are reported when they are used
        check = self.pair_guard.update(
            self.base_run(), settings, None if model is None else model.machine.drive_full_scale
        )
        self.export_button.setEnabled(not self.pair_guard.blocked)
        self.export_button.setToolTip(
            "Blocked: the record learnt from was not made with its drive"
            if self.pair_guard.blocked
            else "Safety-check and write the newest drive (CSV, RPC III .drv/.rsp)"
        )
        return check

    def pair_refused(self, title: str) -> bool:
        """True (after saying why) when the record learnt from does not belong to its drive."""
        self.check_pair()
        if not self.pair_guard.blocked:
            return False
        from hrt_gui.learning.drive_record_check import DriveRecordMismatch

        error = DriveRecordMismatch(self.pair_guard.check)
        self.status.setText(f"{title}: {error}")
        show_error(self, title, error)
        return True

    # -- warm start --------------------------------------------------------------------
    def warm_start_dialog(self) -> None:
        """Ask for the expected breaking force and mode, then :meth:`warm_start`."""
        run = self.latest_measured()
        if run is None or self.session.model is None:
            self.warm_start(1.0)  # explains what is missing
            return
        reference, source = reference_force_N(run.record)
        default = float(self.values()["breaking_force_N"]) or (reference or 50e3)
        dialog = WarmStartDialog(reference, default, self, source)
        accepted = dialog.exec() == QDialog.DialogCode.Accepted
        values = dialog.values()
        dialog.deleteLater()
        if accepted:
            self.warm_start(*values)

    def warm_start(
        self,
        expected_force_N: float,
        mode: str = "model",
        set_virtual_specimen: bool = True,
        reference_force_N: float | None = None,
    ) -> None:
        """The first drive for a specimen of ``expected_force_N`` (N), in the worker.

        It is computed from the run the panel learns from (by default the latest: the
        converged drive and its record; ``reference_force_N`` is that specimen's breaking
        force, default the record's peak force), replaces a drive still waiting to be
        played (after confirmation) and becomes the pending drive, with its safety report
        and its check before the shot.
        """
        run, model = self.base_run(), self.session.model
        if run is None or model is None:
            show_error(
                self,
                "Nothing to start from",
                InputError("identify a model and run (or import) a converged drive first"),
            )
            return
        pending = self.pending()
        if pending is not None and (
            QMessageBox.question(
                self,
                "Replace the waiting drive?",
                f"Drive {pending.index} has not been played yet; the warm start replaces it.",
            )
            != QMessageBox.StandardButton.Yes
        ):
            return
        settings = self.settings_or_report()
        if settings is None or self.pair_refused("No warm start"):
            return
        v = self.values()
        target = float(v["target_velocity_m_s"])
        # The convergence curves describe the update the next iterations will use.
        method = check_method(str(v["method"]), "model-based")
        c1 = self.c1_setting()
        drive = run.drive

        def work(progress, cancel):
            progress(0.1, f"warm start ({mode})")
            result = warm_start_drive(
                model,
                drive,
                run.record,
                target,
                expected_force_N,
                settings,
                mode,
                reference_force_N,
            )
            cancel.check()
            progress(0.7, "check before the shot")
            check = shot_check(
                model,
                drive,
                run.record,
                result.drive,
                target,
                settings,
                method,
                specimen_scale=float(result.details["force_ratio"]),
            )
            predicted = result.predicted_velocity
            if predicted is None or np.shape(predicted) != np.shape(result.drive.time_s):
                predicted = (
                    check.forecast_velocity_m_s
                    if check is not None
                    else backend.predicted_velocity(model, result.drive, run.record, target, c1)
                )
            return result, predicted, check

        def done(out: tuple[Any, Any, Any]) -> None:
            result, predicted, check = out
            self._apply_warm_start(run, model, result, predicted, check, method)
            if set_virtual_specimen:
                self._set("breaking_force_N", float(expected_force_N))

        self.run_task(work, "Warm start for a new specimen", done)

    def _apply_warm_start(
        self,
        run: IterationRun,
        model: Any,
        result: Any,
        predicted: Any,
        check: Any,
        method: str | None,
    ) -> None:
        if self.pending() is not None:
            self.session.truncate_iterations(len(self.session.iterations) - 1)
        details = result.details
        new_drive = result.drive
        index = self.next_index()
        new_drive.metadata["iteration"] = str(index)
        self.shot = (new_drive, model, check)
        report = result.safety
        self.session.add_iteration(
            IterationRun(
                index,
                new_drive,
                method="warm-start",
                predicted_velocity_m_s=np.asarray(predicted),
                settings={
                    "learned_from": run.index,
                    "safety": report.summary(),
                    "window_s": list(map(float, result.window)),
                    "check_before_shot": [] if check is None else check.summary_lines(),
                    "check_method": method,
                    "warm_start": {
                        key: details[key]
                        for key in (
                            "warm_start_mode",
                            "force_ratio",
                            "reference_force_N",
                            "expected_force_N",
                        )
                    },
                },
            )
        )
        text = (
            f"warm start drive {index} ({details['warm_start_mode']},"
            f" {details['expected_force_N'] / 1e3:g} kN = {details['force_ratio']:.2f} x"
            f" {details['reference_force_N'] / 1e3:.1f} kN): {report.summary()}"
        )
        self.status.setText(text)
        if not report.ok:
            show_error(self, "Warm-start drive is unsafe", InputError(report.summary()))
        self.fit_finished.emit(result)
