"""Panel 4: square-wave fitting (Section 4.3 step 4) — ζ₂₁ and the valve parameters.

"Use square-wave drive signals around different mean velocities to adjust ζ₂₁ and the
valve model parameters." Several records are overlaid (each simulated at its own mean
velocity, where ζ₂ = ζ₂₁|U| + ζ₂₀ is evaluated), with the fit figure of each. The valve
parameters and ζ₂₁ can be adjusted by hand with a live overlay, or fitted. The fit also
reads the valve's spool rate limit from the run-ups of the project's calibration runs
(:mod:`hrt_gui.identification.spool_rate`), as the command line's identification does.
"""

from __future__ import annotations

import math

from PySide6.QtWidgets import QFormLayout, QGroupBox, QPushButton, QWidget

from hrt_gui.errors import InputError
from hrt_gui.gui import backend
from hrt_gui.gui.commands import set_model
from hrt_gui.gui.crash import show_error
from hrt_gui.gui.panels.base import Panel
from hrt_gui.gui.panels.widgets import (
    ModelParameterSpin,
    RecordList,
    ResultBox,
    parameter_text,
)
from hrt_gui.gui.plots import OverlayPlot
from hrt_gui.gui.units import SYMBOLS

FIT_KEYS = ["zeta21", "omega1", "zeta1", "delay"]
SPOOL_RATE_KEY = "spool_rate_per_s"


def spool_rate_text(rate: float | None, sigma: float | None = None) -> str:
    """The spool rate limit as the result box writes it (``None``/``inf``: none seen)."""
    if rate is None or not math.isfinite(rate):
        return "no limit seen"
    spread = f" ± {sigma:.2g}" if sigma is not None and math.isfinite(sigma) else ""
    return f"{rate:.0f} /s{spread} (full stroke {1e3 / rate:.1f} ms)"


class SquareWavePanel(Panel):
    """Square-wave records, measured vs model overlays, ζ₂₁ and valve parameters."""

    name = "square-wave"
    title = "4 Square wave"
    role = "square_wave"

    def __init__(self, session, undo_stack, parent: QWidget | None = None) -> None:
        super().__init__(session, undo_stack, parent)
        layout = self.outer_layout()
        splitter, left_layout = self.split_layout()
        self.record_list = RecordList(checkable=True)
        self.record_list.setToolTip("Square-wave runs; checked ones are overlaid and fitted")
        self.record_list.itemChanged.connect(lambda _i: self.refresh_model_overlay())
        left_layout.addWidget(self.record_list, 1)
        adjust = QGroupBox("Hand adjustment")
        form = QFormLayout(adjust)
        self.spins = {key: ModelParameterSpin(session, undo_stack, key) for key in FIT_KEYS}
        for key, spin in self.spins.items():
            form.addRow(SYMBOLS[key], spin)
        left_layout.addWidget(adjust)
        self.fit_button = QPushButton("Fit ζ₂₁ and valve")
        self.fit_button.setToolTip(
            "Fit ζ₂₁, ω₁, ζ₁ and δ to the checked records, then the spool rate limit to the"
            " run-ups of the calibration runs (Ctrl+F)"
        )
        self.fit_button.clicked.connect(self.fit)
        left_layout.addWidget(self.fit_button)
        self.result_box = ResultBox("Fitted (± 1σ)", [*FIT_KEYS, SPOOL_RATE_KEY])
        self.result_box.labels[SPOOL_RATE_KEY].setToolTip(
            "largest rate of the normalised spool position (pilot-flow limit), read from the"
            " run-ups of the calibration runs [1/s]; the model-based method's forecast"
            " moves the spool at most this fast"
        )
        left_layout.addWidget(self.result_box)
        self.overlay = OverlayPlot("velocity", "m/s")
        splitter.addWidget(self.overlay)
        splitter.setStretchFactor(1, 3)
        splitter.setSizes([280, 920])
        layout.addWidget(splitter, 1)
        self.finish_layout(layout)
        session.fits_changed.connect(self._on_fit_changed)
        self.rebuild()

    def _on_fit_changed(self, step: str) -> None:
        if step == "square_wave":
            self.result_box.show_result(self.session.fits[step])
            self._show_spool_rate()
        elif step == "spool_rate":
            self._show_spool_rate()

    def _show_spool_rate(self) -> None:
        fit = backend.known_fit(self.session, "spool_rate")
        label = self.result_box.labels[SPOOL_RATE_KEY]
        if fit is None:
            label.setText("—")
            return
        label.setText(
            spool_rate_text(
                (fit.parameters or {}).get(SPOOL_RATE_KEY),
                (fit.uncertainties or {}).get(SPOOL_RATE_KEY),
            )
        )

    def records(self) -> dict[str, object]:
        return dict(self.session.records_by_role(self.role))

    def selected(self) -> list[tuple[str, object]]:
        records = self.records()
        return [(n, records[n]) for n in self.record_list.checked_names() if n in records]

    def rebuild(self) -> None:
        self.record_list.set_names(list(self.records()))
        self.result_box.show_result(backend.known_fit(self.session, "square_wave"))
        self._show_spool_rate()

    def update_overlay(self) -> None:
        model = self.session.model
        if model is None:
            self.overlay.set_overlays([])
            return
        overlays = [
            backend.step_overlay(self.role, name, model, record) for name, record in self.selected()
        ]
        self.overlay.update_models(overlays)

    def fit(self) -> None:
        """Fit in the worker; apply ζ₂₁ and the valve parameters to the model (undoable)."""
        selected = self.selected()
        model = self.session.model
        if not selected or model is None:
            show_error(
                self, "Nothing to fit", InputError("no square-wave records checked or no model")
            )
            return
        from hrt_gui.identification.plausibility import check_square_wave_record
        from hrt_gui.identification.spool_rate import fit_spool_rate
        from hrt_gui.identification.square_wave import fit_square_wave

        records = [r for _, r in selected]
        calibration = [r for _, r in self.session.records_by_role("calibration")]

        def work(progress, cancel):
            for name, record in selected:
                check_square_wave_record(record, model.machine, name)
            square = fit_square_wave(
                records, model, progress=lambda f, m: progress(0.9 * f, m), cancel=cancel
            )
            if not calibration:
                return square, None
            valve = {k: float(v) for k, v in square.parameters.items() if k in FIT_KEYS}
            rate = fit_spool_rate(
                calibration,
                model.with_updates(**valve),
                progress=lambda f, m: progress(0.9 + 0.1 * f, m),
                cancel=cancel,
            )
            return square, rate

        self.run_task(work, "Fitting the square-wave tests", self._apply)

    def _apply(self, fits) -> None:
        fit, rate = fits
        self.session.set_fit("square_wave", fit)
        if rate is not None:
            self.session.set_fit("spool_rate", rate)
        params = {k: float(v) for k, v in fit.parameters.items() if k in FIT_KEYS}
        if params and self.session.model is not None:
            model = backend.with_fit(self.session.model, "square_wave", fit, **params)
            if rate is not None:
                model = backend.with_fit(
                    model, "spool_rate", rate, spool_rate_per_s=rate.spool_rate_per_s
                )
            set_model(self.undo_stack, self.session, model, "fit square waves")
        limit = "" if rate is None else f"; spool rate {spool_rate_text(rate.spool_rate_per_s)}"
        self.status.setText(
            ", ".join(f"{SYMBOLS[k]} = {parameter_text(k, v)}" for k, v in params.items())
            + f"; fit {fit.fit_percent:.1f} %"
            + limit
        )
        self.refresh_model_overlay()
        self.fit_finished.emit(fit)
