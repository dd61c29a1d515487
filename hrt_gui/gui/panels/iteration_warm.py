"""Warm start for a new specimen in the iteration panel: the dialog.

A new specimen of similar strength need not start from the constant drive: the last
converged drive, adapted to the expected breaking force by
:func:`hrt_gui.learning.model_based.warm_start.warm_start`, becomes the next drive. The dialog asks
for that force (kN) and the mode; the drive itself is made in the panel's worker by
:func:`hrt_gui.gui.panels.iteration_calls.warm_start_drive`, the force the dialog starts
from is :func:`hrt_gui.gui.panels.iteration_calls.reference_force_N`.
"""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QLabel,
    QVBoxLayout,
    QWidget,
)

#: (mode, label in the dialog, tooltip) of
#: :func:`hrt_gui.learning.model_based.warm_start.warm_start`.
MODES = (
    (
        "model",
        "through the identified model",
        "Forecast the converged test with the specimen scaled to the expected force and make"
        " one model-based update against that forecast (keeps what the model got wrong)",
    ),
    (
        "scale",
        "scale the drive change by the force ratio",
        "Inside the profiling window, multiply the converged drive's deviation from its"
        " steady value by expected / measured force",
    ),
)


class WarmStartDialog(QDialog):
    """Expected breaking force (kN) and mode of a warm start.

    Parameters
    ----------
    reference_N, reference_source
        Breaking force of the converged specimen (None if unknown) and where it comes
        from (:func:`~hrt_gui.gui.panels.iteration_calls.reference_force_N`); editable.
    default_N
        Initial value of the expected force.
    """

    def __init__(
        self,
        reference_N: float | None,
        default_N: float,
        parent: QWidget | None = None,
        reference_source: str = "",
    ) -> None:
        super().__init__(parent)
        self.setWindowTitle("Warm start for a new specimen")
        layout = QVBoxLayout(self)
        intro = QLabel(
            "The last converged drive, adapted to the expected breaking force of the new"
            " specimen, becomes the next drive (safety-checked; the drive changes only"
            " inside the profiling window)."
        )
        intro.setWordWrap(True)
        layout.addWidget(intro)
        form = QFormLayout()
        self.reference_spin = QDoubleSpinBox()
        self.reference_spin.setRange(1.0, 500.0)
        self.reference_spin.setDecimals(1)
        self.reference_spin.setSuffix(" kN")
        self.reference_spin.setValue((reference_N or default_N) / 1e3)
        self.reference_spin.setToolTip(
            "Breaking force of the specimen the drive converged for [kN]"
            + (f"; from {reference_source}" if reference_source else "")
            + ".\nA record's peak force includes the load cell's impact spike: correct it"
            " if you know the specimen's strength."
        )
        form.addRow("converged specimen", self.reference_spin)
        self.force_spin = QDoubleSpinBox()
        self.force_spin.setRange(1.0, 500.0)
        self.force_spin.setDecimals(1)
        self.force_spin.setSingleStep(5.0)
        self.force_spin.setSuffix(" kN")
        self.force_spin.setValue(default_N / 1e3)
        self.force_spin.setToolTip(
            "Expected breaking force of the new specimen [kN]; the drive is adapted by"
            " the ratio expected / converged specimen"
        )
        form.addRow("expected breaking force", self.force_spin)
        self.mode_combo = QComboBox()
        for i, (mode, label, tip) in enumerate(MODES):
            self.mode_combo.addItem(label, mode)
            self.mode_combo.setItemData(i, tip, Qt.ItemDataRole.ToolTipRole)
        self.mode_combo.setToolTip("\n".join(f"{label}: {tip}" for _m, label, tip in MODES))
        form.addRow("mode", self.mode_combo)
        self.virtual_check = QCheckBox("play it against a virtual specimen of this force")
        self.virtual_check.setChecked(True)
        self.virtual_check.setToolTip(
            "Also set the virtual machine's specimen [kN] to the expected force"
            " (only for runs on the virtual machine)"
        )
        form.addRow(self.virtual_check)
        layout.addLayout(form)
        buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel
        )
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        layout.addWidget(buttons)

    def values(self) -> tuple[float, str, bool, float]:
        """(expected force in N, mode, whether to set the virtual specimen, converged N)."""
        return (
            float(self.force_spin.value()) * 1e3,
            str(self.mode_combo.currentData()),
            bool(self.virtual_check.isChecked()),
            float(self.reference_spin.value()) * 1e3,
        )
