"""Panel 5: c₁ tuning with specimen tests (Section 4.3 step 5, eq. 18–19).

"Perform some tests with different strength specimen for fine-tuning and adjusting load
influence factor c₁." The slider and spin box set c₁; the model velocity under the
measured force (Figure 3 with r(c₁F)) follows at once over the measured velocity. The
overlay uses the control's c₁ for every record so the effect of the control is always
visible; the fit also stores c₁ per test velocity (``c1_by_velocity``), which learning
interpolates.
"""

from __future__ import annotations

import pyqtgraph as pg
from PySide6.QtCore import QSignalBlocker, Qt
from PySide6.QtWidgets import (
    QFormLayout,
    QGroupBox,
    QLabel,
    QPushButton,
    QSlider,
    QVBoxLayout,
    QWidget,
)

from hrt_gui.errors import InputError
from hrt_gui.gui import backend
from hrt_gui.gui.commands import set_model, set_model_parameter
from hrt_gui.gui.crash import show_error
from hrt_gui.gui.panels.base import Panel
from hrt_gui.gui.panels.widgets import ModelParameterSpin, RecordList, ResultBox
from hrt_gui.gui.plots import PALETTE, OverlayPlot, configure_plot
from hrt_gui.gui.zoom_span import union, zoom_to_test_s

_SLIDER_STEPS = 200  # c₁ from 0 to 2 in steps of 0.01


class C1Panel(Panel):
    """Specimen records, the c₁ control with a live overlay, and the c₁ fit."""

    name = "c1"
    title = "5 c₁ tuning"
    role = "specimen"

    def __init__(self, session, undo_stack, parent: QWidget | None = None) -> None:
        super().__init__(session, undo_stack, parent)
        layout = self.outer_layout()
        splitter, left_layout = self.split_layout()
        self.record_list = RecordList(checkable=True)
        self.record_list.setToolTip("Specimen tests; checked ones are overlaid and fitted")
        self.record_list.itemChanged.connect(lambda _i: self.refresh_model_overlay())
        left_layout.addWidget(self.record_list, 1)
        control = QGroupBox("Load influence factor c₁ (eq. 19)")
        form = QFormLayout(control)
        self.slider = QSlider(Qt.Orientation.Horizontal)
        self.slider.setRange(0, _SLIDER_STEPS)
        self.slider.setToolTip("c₁ = 0: force not seen by the actuator; 1: all of it (eq. 19)")
        self.slider.valueChanged.connect(self._on_slider)
        self.spin = ModelParameterSpin(session, undo_stack, "c1")
        form.addRow(self.slider)
        form.addRow("c₁", self.spin)
        self.by_velocity = QLabel("")
        self.by_velocity.setWordWrap(True)  # one line per few velocities: a narrow column
        self.by_velocity.setToolTip("c₁ fitted per test velocity (m/s)")
        form.addRow("per velocity", self.by_velocity)
        left_layout.addWidget(control)
        self.fit_button = QPushButton("Fit c₁")
        self.fit_button.setToolTip("Fit c₁ to the checked specimen tests (Ctrl+F)")
        self.fit_button.clicked.connect(self.fit)
        left_layout.addWidget(self.fit_button)
        self.result_box = ResultBox("Fitted (± 1σ)", ["c1"])
        left_layout.addWidget(self.result_box)
        right = QWidget()
        right_layout = QVBoxLayout(right)
        right_layout.setContentsMargins(0, 0, 0, 0)
        self.overlay = OverlayPlot("velocity", "m/s")
        right_layout.addWidget(self.overlay, 3)
        self.force_widget = pg.PlotWidget()
        self.force_plot: pg.PlotItem = self.force_widget.getPlotItem()
        configure_plot(self.force_plot, "force", "N")
        self.force_plot.setXLink(self.overlay.signal_plot)
        self.force_widget.setToolTip("Measured force; colours as in the velocity plot above")
        right_layout.addWidget(self.force_widget, 1)
        splitter.addWidget(right)
        splitter.setStretchFactor(1, 3)
        splitter.setSizes([300, 900])
        layout.addWidget(splitter, 1)
        self.finish_layout(layout)
        self.force_curves: list[pg.PlotDataItem] = []
        session.fits_changed.connect(
            lambda step: step == "c1" and self.result_box.show_result(session.fits[step])
        )
        self.rebuild()

    def records(self) -> dict[str, object]:
        return dict(self.session.records_by_role(self.role))

    def selected(self) -> list[tuple[str, object]]:
        records = self.records()
        return [(n, records[n]) for n in self.record_list.checked_names() if n in records]

    def rebuild(self) -> None:
        self.record_list.set_names(list(self.records()))
        self.result_box.show_result(backend.known_fit(self.session, "c1"))
        for curve in self.force_curves:
            self.force_plot.removeItem(curve)
        self.force_curves = []

    def update_overlay(self) -> None:
        model = self.session.model
        if model is None:
            return
        with QSignalBlocker(self.slider):
            self.slider.setValue(round(model.c1 / 2.0 * _SLIDER_STEPS))
        by_v = model.c1_by_velocity
        self.by_velocity.setText(
            ", ".join(f"{u:g} m/s: {c:.3g}" for u, c in sorted(by_v.items())) or "—"
        )
        selected = self.selected()
        overlays = [
            backend.step_overlay(self.role, name, model, record) for name, record in selected
        ]
        self.overlay.set_test_span(
            union([zoom_to_test_s(record.time_s, record.force_N) for _n, record in selected])
        )
        self.overlay.update_models(overlays)
        if len(self.force_curves) != len(selected):
            for curve in self.force_curves:
                self.force_plot.removeItem(curve)
            self.force_curves = [
                self.force_plot.plot(name=name, pen=pg.mkPen(PALETTE[i % len(PALETTE)]))
                for i, (name, _) in enumerate(selected)
            ]
            for curve, (_name, record) in zip(self.force_curves, selected, strict=True):
                curve.setData(record.time_s, record.force_N)
                # Named for the CSV export, but no legend entry: the colours are the
                # velocity plot's, whose legend names them; a second legend of every
                # record would take the force plot's height on a small screen.
                self.force_plot.legend.removeItem(curve)

    def _on_slider(self, value: int) -> None:
        if self.session.model is not None:
            set_model_parameter(self.undo_stack, self.session, "c1", 2.0 * value / _SLIDER_STEPS)

    def fit(self) -> None:
        """Fit c₁ in the worker; apply c₁ and c₁ per velocity to the model (undoable)."""
        selected = self.selected()
        model = self.session.model
        if not selected or model is None:
            show_error(
                self, "Nothing to fit", InputError("no specimen records checked or no model")
            )
            return
        from hrt_gui.identification.plausibility import check_specimen_record
        from hrt_gui.identification.specimen import fit_c1

        records = [r for _, r in selected]
        targets = [backend.operating_velocity(r) for r in records]

        def work(progress, cancel):
            for name, record in selected:
                check_specimen_record(record, model.machine, name)
            return fit_c1(records, model, targets, progress=progress, cancel=cancel)

        self.run_task(work, "Fitting c₁", self._apply)

    def _apply(self, fit) -> None:
        self.session.set_fit("c1", fit)
        model = self.session.model
        if model is not None:
            c1 = float(fit.parameters.get("c1", getattr(fit, "c1", model.c1)))
            by_v = dict(getattr(fit, "c1_by_velocity", {}) or {})
            set_model(
                self.undo_stack,
                self.session,
                backend.with_fit(
                    model,
                    "specimen",
                    fit,
                    c1=c1,
                    c1_by_velocity={float(k): float(v) for k, v in by_v.items()},
                ),
                "fit c₁",
            )
        self.status.setText(f"c₁ = {self.session.model.c1:.3g}, fit {fit.fit_percent:.1f} %")
        self.refresh_model_overlay()
        self.fit_finished.emit(fit)
