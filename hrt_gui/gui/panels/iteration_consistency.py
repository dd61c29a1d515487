"""The iteration panel's drive ↔ record check: a banner that blocks learning and export.

Before the panel learns from a run (*Compute next drive*, the warm start) the run's record
must have been made with the run's drive
(:func:`hrt_gui.learning.drive_record_check.check_drive_record`). An imported record of
another test is the usual way this goes wrong. The panel's controller keeps the check of
the run the panel learns from
(:meth:`~hrt_gui.gui.panels.iteration_controller.IterationController.check_pair`) and the
panel shows it in a :class:`DriveRecordBanner`: red when
the pair is refused — then *Compute next drive*, the warm start and *Export drive* are
refused until another run is learnt from (a new initial drive, another "learn from"
choice) — amber when the check could not be made (no drive channel), hidden when the
pair matches.
"""

from __future__ import annotations

import html
from typing import TYPE_CHECKING

from PySide6.QtWidgets import QStyle, QWidget

from hrt_gui.gui.panels.banner import Banner

if TYPE_CHECKING:  # the learning package is imported lazily (see backend's docstring)
    from hrt_gui.learning.drive_record_check import DriveRecordCheck

#: (background, text, border) per state; fixed light colours with dark text read the
#: same on light and dark themes.
PAIR_STYLES = {
    "refused": ("#f8d7da", "#842029", "#f1aeb5"),
    "warning": ("#fff3cd", "#664d03", "#e0a800"),
}


class DriveRecordBanner(Banner):
    """One line that says a record does not belong to its drive.

    Attributes
    ----------
    state
        "empty" (nothing checked), "ok", "warning" or "refused".
    text_label
        The message (rich text).
    """

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(
            "driveRecordBanner",
            "Whether the record learnt from was made with its drive: its drive channel,\n"
            "aligned in time, must match the drive within a few converter steps",
            parent,
        )
        self.state = "empty"
        self.set_check(None)

    def set_check(self, check: DriveRecordCheck | None) -> None:
        """Show a check (hidden when there is none or the pair matches)."""
        self.state = "empty" if check is None else check.status
        colours = PAIR_STYLES.get(self.state)
        if check is None or colours is None:
            self.text_label.setText("")
            self.show_style(None)
            self.setVisible(False)
            return
        icon = (
            QStyle.StandardPixmap.SP_MessageBoxCritical
            if check.refused
            else QStyle.StandardPixmap.SP_MessageBoxWarning
        )
        self.show_style(colours, icon)
        head = (
            "<b>Record does not belong to its drive</b> — learning and export are blocked"
            " until another run is learnt from"
            if check.refused
            else "<b>Drive ↔ record check</b>"
        )
        self.text_label.setText(f"{head}<br>{html.escape(check.message())}")
        self.setVisible(True)
