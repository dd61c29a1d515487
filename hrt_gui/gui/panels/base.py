"""What every panel shares: session, undo stack, one task runner, live-update plumbing.

A panel listens to the session's events. A model change redraws the model overlay at
once when the panel is visible and marks it stale otherwise (it redraws when shown), so
a parameter edit costs only the simulation of what is on screen.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QUndoStack
from PySide6.QtWidgets import QLabel, QSplitter, QVBoxLayout, QWidget

from hrt_gui.gui.crash import show_error
from hrt_gui.gui.state import Session
from hrt_gui.gui.workers import TaskBar, TaskRunner
from hrt_gui.tasks import CancelToken, ProgressCallback


class Panel(QWidget):
    """Base of the identification and iteration panels.

    Class attributes
    ----------------
    name
        Short name used by ``--panel`` and QSettings (``"calibration"``).
    title
        Tab title.
    role
        Record role a dropped record file gets while this panel is shown.

    Signals
    -------
    fit_finished(object)
        The panel's fit result arrived and was applied (tests wait on it).
    overlay_updated()
        The model overlay was redrawn.
    """

    name = "panel"
    title = "Panel"
    role = "specimen"
    fit_finished = Signal(object)
    overlay_updated = Signal()

    def __init__(self, session: Session, undo_stack: QUndoStack, parent: QWidget | None = None):
        super().__init__(parent)
        self.session = session
        self.undo_stack = undo_stack
        self.runner = TaskRunner(self)
        self.task_bar = TaskBar(self.runner)
        self.status = QLabel("")
        self.status.setWordWrap(True)
        self._stale = True
        self._updating = False
        session.replaced.connect(self._on_replaced)
        session.model_changed.connect(self._on_model_changed)
        session.records_changed.connect(self._on_records_changed)

    def outer_layout(self) -> QVBoxLayout:
        """A vertical layout with the task bar and status line at the bottom."""
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        return layout

    def split_layout(self) -> tuple[QSplitter, QVBoxLayout]:
        """A horizontal splitter whose left column (returned layout) holds the record list."""
        splitter = QSplitter(Qt.Orientation.Horizontal)
        left = QWidget()
        left_layout = QVBoxLayout(left)
        left_layout.setContentsMargins(0, 0, 0, 0)
        splitter.addWidget(left)
        return splitter, left_layout

    def finish_layout(self, layout: QVBoxLayout) -> None:
        """Append the status line and the task bar."""
        layout.addWidget(self.status)
        layout.addWidget(self.task_bar)

    # -- event plumbing ------------------------------------------------------------------
    def _on_replaced(self) -> None:
        self.runner.cancel()
        self.rebuild()
        self._refresh_if_visible()

    def _on_records_changed(self) -> None:
        self.rebuild()
        self._refresh_if_visible()

    def _on_model_changed(self, model: Any) -> None:
        self._refresh_if_visible()

    def _refresh_if_visible(self) -> None:
        if self.isVisible():
            self.refresh_model_overlay()
        else:
            self._stale = True

    def showEvent(self, event: Any) -> None:
        super().showEvent(event)
        if self._stale:
            self.refresh_model_overlay()

    def refresh_model_overlay(self) -> None:
        """Recompute and draw the model overlay (guarded so errors show, not crash)."""
        self._stale = False
        if self.session.model is None:
            return
        try:
            self.update_overlay()
        except Exception as exc:  # a bad parameter combination must not kill the panel
            self.status.setText(f"model overlay unavailable: {exc}")
            return
        self.overlay_updated.emit()

    # -- for subclasses ------------------------------------------------------------------
    def rebuild(self) -> None:
        """Re-read the session's records and settings into the widgets."""

    def update_overlay(self) -> None:
        """Redraw the model curves for the current model (must be quick)."""

    def run_task(
        self,
        fn: Callable[[ProgressCallback, CancelToken], Any],
        description: str,
        on_result: Callable[[Any], None],
    ) -> int:
        """Run ``fn`` in this panel's worker; errors open a dialog."""
        self.status.setText(description + " …")
        return self.runner.start(
            fn,
            description,
            on_result=on_result,
            on_error=lambda exc: self._task_failed(description, exc),
        )

    def _task_failed(self, description: str, exc: BaseException) -> None:
        self.status.setText(f"{description} failed: {exc}")
        show_error(self, f"{description} failed", exc)
