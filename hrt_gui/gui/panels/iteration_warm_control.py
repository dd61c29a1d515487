"""The iteration panel's warm start for a new specimen: the controller's actions.

:class:`WarmStartActions` is part of
:class:`~hrt_gui.gui.panels.iteration_controller.IterationController` (its base): the
inputs the warm-start dialog starts from, the first drive for a specimen of another
breaking force computed in the panel's worker
(:func:`~hrt_gui.gui.panels.iteration_calls.warm_start_drive`, the check before the shot
for the expected specimen), and that drive made the pending one. No widget code.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.gui import backend
from hrt_gui.gui.panels.iteration_calls import (
    check_method,
    reference_force_N,
    shot_check,
    warm_start_drive,
)
from hrt_gui.gui.state import IterationRun

#: What a warm-start drive keeps of the warm start's details (saved with the run).
WARM_START_DETAILS = ("warm_start_mode", "force_ratio", "reference_force_N", "expected_force_N")


class WarmStartActions:
    """The warm-start actions of the iteration controller (module docstring).

    Uses the controller's ``state``, ``session``, ``view``, ``settings_or_report``,
    ``pair_refused``, ``set_value`` and ``_add_drive``.
    """

    state: Any
    session: Any
    view: Any

    def warm_start_inputs(self) -> tuple[float | None, str, float] | None:
        """``(reference force N or None, where it comes from, default expected force N)``.

        What the warm-start dialog starts from; None (after saying what is missing) when
        there is no measured run or no model.
        """
        run = self.state.latest_measured()
        if run is None or self.session.model is None:
            self.warm_start(1.0)  # explains what is missing
            return None
        reference, source = reference_force_N(run.record)
        default = float(self.state.values()["breaking_force_N"]) or (reference or 50e3)
        return reference, source, default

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
        run, model = self.state.base_run(), self.session.model
        if run is None or model is None:
            self.view.show_error(
                "Nothing to start from",
                InputError("identify a model and run (or import) a converged drive first"),
            )
            return
        pending = self.state.pending()
        if pending is not None and not self.view.confirm(
            "Replace the waiting drive?",
            f"Drive {pending.index} has not been played yet; the warm start replaces it.",
        ):
            return
        settings = self.settings_or_report()
        if settings is None or self.pair_refused("No warm start"):
            return
        target = self.state.target_velocity_m_s()
        # The convergence curves describe the update the next iterations will use.
        method = check_method(str(self.state.values()["method"]), "model-based")
        c1 = self.state.c1_setting()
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
                self.set_value("breaking_force_N", float(expected_force_N))

        self.view.run_task(work, "Warm start for a new specimen", done)

    def _apply_warm_start(
        self,
        run: IterationRun,
        model: Any,
        result: Any,
        predicted: Any,
        check: Any,
        method: str | None,
    ) -> None:
        if self.state.pending() is not None:
            self.session.truncate_iterations(len(self.session.iterations) - 1)
        details = result.details
        report = result.safety
        index = self._add_drive(
            run,
            model,
            result,
            "warm-start",
            predicted,
            report,
            check,
            check_method=method,
            warm_start={key: details[key] for key in WARM_START_DETAILS},
        )
        self.view.set_status(
            f"warm start drive {index} ({details['warm_start_mode']},"
            f" {details['expected_force_N'] / 1e3:g} kN = {details['force_ratio']:.2f} x"
            f" {details['reference_force_N'] / 1e3:.1f} kN): {report.summary()}"
        )
        if not report.ok:
            self.view.show_error("Warm-start drive is unsafe", InputError(report.summary()))
        self.view.finished(result)
