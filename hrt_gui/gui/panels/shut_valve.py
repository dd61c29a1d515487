"""Panel 3: shut-valve oscillation (Section 4.3 step 3) — ω₂ and ζ₂₀.

"Accelerate the piston and shut the valve when the cylinder is in mid-position. The
resulting oscillations can be used to adjust ω₂ and ζ₂₀." The record is shown with the
detected shut instant (a draggable line; the next fit uses it), the model's oscillation
over the measurement from that instant on, and the fitted values with uncertainty. The
two spin boxes adjust ω₂ and ζ₂₀ by hand and the overlay follows at once.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QSignalBlocker
from PySide6.QtWidgets import (
    QFormLayout,
    QGroupBox,
    QPushButton,
    QWidget,
)

from hrt_gui.errors import InputError
from hrt_gui.gui import backend
from hrt_gui.gui.commands import set_model, set_setting
from hrt_gui.gui.crash import show_error
from hrt_gui.gui.panels.base import Panel
from hrt_gui.gui.panels.widgets import (
    ModelParameterSpin,
    RecordList,
    ResultBox,
    parameter_text,
)
from hrt_gui.gui.plots import OverlayPlot

SHUT_KEY = "shut_times"


class ShutValvePanel(Panel):
    """Shut-valve record, shut instant, fitted oscillation, ω₂ / ζ₂₀ by fit or by hand."""

    name = "shut-valve"
    title = "3 Shut valve"
    role = "shut_valve"

    def __init__(self, session, undo_stack, parent: QWidget | None = None) -> None:
        super().__init__(session, undo_stack, parent)
        layout = self.outer_layout()
        splitter, left_layout = self.split_layout()
        self.record_list = RecordList()
        self.record_list.currentRowChanged.connect(lambda _r: self.refresh_model_overlay())
        left_layout.addWidget(self.record_list, 1)
        adjust = QGroupBox("Hand adjustment")
        form = QFormLayout(adjust)
        self.omega2_spin = ModelParameterSpin(session, undo_stack, "omega2")
        self.zeta20_spin = ModelParameterSpin(session, undo_stack, "zeta20")
        form.addRow("ω₂", self.omega2_spin)
        form.addRow("ζ₂₀", self.zeta20_spin)
        left_layout.addWidget(adjust)
        self.fit_button = QPushButton("Fit ω₂ and ζ₂₀")
        self.fit_button.setToolTip("Fit the oscillation after the shut instant (Ctrl+F)")
        self.fit_button.clicked.connect(self.fit)
        left_layout.addWidget(self.fit_button)
        self.result_box = ResultBox("Fitted (± 1σ)", ["omega2", "zeta20"])
        left_layout.addWidget(self.result_box)
        self.overlay = OverlayPlot("velocity", "m/s")
        self.shut_line = pg.InfiniteLine(
            angle=90,
            movable=True,
            pen=pg.mkPen("#2ca02c", width=2),
            label="shut",
            labelOpts={"position": 0.9},
        )
        self.shut_line.setToolTip("Shut instant: drag it to fit from another instant")
        self.shut_line.sigPositionChangeFinished.connect(self._on_line_moved)
        self.shut_line.setVisible(False)
        self.overlay.signal_plot.addItem(self.shut_line)
        self.full_curve = self.overlay.signal_plot.plot(
            pen=pg.mkPen((128, 128, 128, 160), width=1), name="whole record"
        )
        self._detected: dict[str, float | None] = {}
        splitter.addWidget(self.overlay)
        splitter.setStretchFactor(1, 3)
        splitter.setSizes([280, 920])
        layout.addWidget(splitter, 1)
        self.finish_layout(layout)
        session.settings_changed.connect(
            lambda key: key == SHUT_KEY and self.isVisible() and self.refresh_model_overlay()
        )
        session.fits_changed.connect(
            lambda step: step == "shut_valve" and self.result_box.show_result(session.fits[step])
        )
        self.rebuild()

    def records(self) -> dict[str, object]:
        return dict(self.session.records_by_role(self.role))

    def rebuild(self) -> None:
        self._detected = {}
        self.record_list.set_names(list(self.records()))
        self.result_box.show_result(backend.known_fit(self.session, "shut_valve"))

    def shut_time(self, name: str) -> float | None:
        """The shut instant used for a record: the dragged or fitted one, else None."""
        value = (self.session.setting(SHUT_KEY) or {}).get(name)
        return None if value is None else float(value)

    def update_overlay(self) -> None:
        name = self.record_list.current_name()
        record = self.records().get(name) if name else None
        model = self.session.model
        if record is None or model is None:
            self.overlay.set_overlay(None)
            self.full_curve.setData([], [])
            self.shut_line.setVisible(False)
            return
        self.full_curve.setData(record.time_s, backend.measured_velocity(record))
        shut = self.shut_time(name)
        if shut is None:
            if name not in self._detected:
                self._detected[name] = backend.detect_shut_time(record, model)
            shut = self._detected[name]
        fit = self.session.fits.get("shut_valve")
        window = None
        if fit is not None and shut is not None and abs(fit.shut_time_s - shut) < record.dt_s:
            window = tuple(fit.fit_window_s)
        overlay = backend.shut_valve_overlay(name, record, model, shut, window)
        self.overlay.set_overlays([] if overlay is None else [overlay])
        self.shut_line.setVisible(shut is not None)
        if shut is not None:
            with QSignalBlocker(self.shut_line):
                self.shut_line.setValue(shut)

    def _on_line_moved(self) -> None:
        name = self.record_list.current_name()
        if name is None:
            return
        times = dict(self.session.setting(SHUT_KEY) or {})
        times[name] = float(self.shut_line.value())
        set_setting(self.undo_stack, self.session, SHUT_KEY, times, "move shut instant")

    def fit(self) -> None:
        """Fit ω₂ and ζ₂₀ in the worker; apply them to the model (undoable)."""
        name = self.record_list.current_name()
        record = self.records().get(name) if name else None
        model = self.session.model
        if record is None or model is None:
            show_error(self, "Nothing to fit", InputError("no shut-valve record or no model"))
            return
        from hrt_gui.identification.plausibility import check_shut_valve_record
        from hrt_gui.identification.shut_valve import fit_shut_valve

        shut = self.shut_time(name)

        def work(progress, cancel):
            check_shut_valve_record(record, model.machine, name, shut_time_given=shut is not None)
            kwargs = {"shut_time_s": shut}
            try:
                return fit_shut_valve(record, model, progress=progress, cancel=cancel, **kwargs)
            except TypeError:  # a fitter without progress/cancel arguments
                return fit_shut_valve(record, model, **kwargs)

        self.run_task(
            work, "Fitting the shut-valve oscillation", lambda fit: self._apply(name, fit)
        )

    def _apply(self, name: str, fit) -> None:
        self.session.set_fit("shut_valve", fit)
        params = {k: float(v) for k, v in fit.parameters.items() if k in ("omega2", "zeta20")}
        self.undo_stack.beginMacro("fit shut-valve oscillation")
        shut = getattr(fit, "shut_time_s", None)
        if shut is not None and np.isfinite(shut):
            times = dict(self.session.setting(SHUT_KEY) or {})
            times[name] = float(shut)
            set_setting(self.undo_stack, self.session, SHUT_KEY, times, "shut instant")
        if params and self.session.model is not None:
            set_model(
                self.undo_stack,
                self.session,
                backend.with_fit(self.session.model, "shut_valve", fit, **params),
                "fit ω₂, ζ₂₀",
            )
        self.undo_stack.endMacro()
        self.status.setText(
            "ω₂ = {}, ζ₂₀ = {}, fit {:.1f} %".format(
                parameter_text("omega2", params.get("omega2", float("nan"))),
                parameter_text("zeta20", params.get("zeta20", float("nan"))),
                fit.fit_percent,
            )
        )
        self.refresh_model_overlay()
        self.fit_finished.emit(fit)
