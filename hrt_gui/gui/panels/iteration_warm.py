"""Warm start for a new specimen in the iteration panel (issue 8).

A new specimen of similar strength need not start from the constant drive: the last
converged drive, adapted to the expected breaking force by
:func:`hrt_gui.learning.model_based.warm_start.warm_start`, becomes the next drive. The dialog asks
for that force (kN) and the mode; :func:`warm_start_drive` and
:func:`reference_force_N` are the Qt-free calls the panel makes (in its worker for the
former). They sit here rather than in :mod:`hrt_gui.gui.backend` only because that module
has another owner at the moment.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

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

if TYPE_CHECKING:
    from hrt_gui.learning.settings import IterationResult
    from hrt_gui.model.plant_model import PlantModel
    from hrt_gui.record import DriveSignal, Record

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


def reference_force_N(record: Record, threshold_N: float = 1000.0) -> tuple[float | None, str]:
    """Breaking force of the converged specimen, N, and where the value comes from.

    A run on the virtual machine records the specimen force the operator set for it
    (metadata ``breaking_force_N``, the nominal strength an operator also knows of a real
    specimen); otherwise the record's peak specimen force without the load cell's ringing
    (:func:`hrt_gui.learning.model_based.warm_start.reference_force`, what ``hrt warm-start``
    takes by default). The dialog lets the operator correct it.
    """
    from hrt_gui.errors import InputError
    from hrt_gui.learning.model_based.warm_start import reference_force

    nominal = record.metadata.get("breaking_force_N")
    try:
        value = float(nominal) if nominal is not None else math.nan
    except ValueError:
        value = math.nan
    if math.isfinite(value) and value > 0:
        return value, "the specimen force set for that run"
    try:
        return reference_force(record, threshold_N), "the peak specimen force of its record"
    except InputError:
        return None, "no test in the record"


def warm_start_drive(
    model: PlantModel,
    converged_drive: DriveSignal,
    converged_record: Record,
    target_velocity_m_s: float,
    expected_force_N: float,
    settings: Any,
    mode: str,
    reference_force_N: float | None = None,
) -> IterationResult:
    """The checked first drive for a specimen of ``expected_force_N`` (default limits).

    ``reference_force_N`` is the converged specimen's breaking force (default: the peak
    force of ``converged_record``).

    Raises
    ------
    InputError
        For a non-positive force, an unknown mode or a record without a test.
    """
    from hrt_gui.learning.model_based.warm_start import warm_start
    from hrt_gui.learning.settings import default_limits

    return warm_start(
        model,
        converged_drive,
        converged_record,
        target_velocity_m_s,
        expected_force_N,
        settings,
        reference_force_N=reference_force_N,
        mode=mode,
        limits=default_limits(model.machine.drive_full_scale),
    )


class WarmStartDialog(QDialog):
    """Expected breaking force (kN) and mode of a warm start.

    Parameters
    ----------
    reference_N, reference_source
        Breaking force of the converged specimen (None if unknown) and where it comes
        from (:func:`reference_force_N`); editable.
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
