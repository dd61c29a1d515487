"""Project files of one window: new, open, save, save-as, recent files, autosave, recovery.

The window owns the menus and connects them to this controller's slots; the controller
owns everything that touches project files, through an explicit interface:

* :meth:`ProjectController.new_project`, :meth:`open_project`, :meth:`open_dialog`,
  :meth:`open_demo`, :meth:`load_demo` replace the session's content (after
  :meth:`confirm_discard`); :attr:`loaded` / :attr:`failed` report the outcome.
* :meth:`save`, :meth:`save_as`, :meth:`save_to` write the project atomically
  (:mod:`hrt_gui.io.atomic`): a full disk or an unwritable folder is one clear error
  dialog, the previous file stays intact and the work stays unsaved (dirty).
* :meth:`autosave` writes to this window's own autosave file of a
  :class:`~hrt_gui.gui.recovery.RecoveryStore`; :meth:`offer_recovery` offers only the
  autosaves of windows that are dead, and "No" keeps them for later.
* :meth:`shutdown` is the clean exit: this window's autosave and lock go, nobody else's.

A damaged project file is never opened as if it were complete: if some parts cannot be
read, the operator is told which, may open the intact rest, and that copy is
*read-only*: saving it asks for a new file name and asks again before replacing the
damaged original (:attr:`salvaged_from`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from PySide6.QtCore import QObject, QSettings, QStandardPaths, QTimer, Signal
from PySide6.QtGui import QUndoStack
from PySide6.QtWidgets import QFileDialog, QMessageBox, QWidget

from hrt_gui.errors import InputError
from hrt_gui.gui import project_bridge
from hrt_gui.gui.crash import inform, show_error
from hrt_gui.gui.demo import build_demo
from hrt_gui.gui.recovery import Orphan, RecoveryStore
from hrt_gui.gui.state import Session
from hrt_gui.gui.workers import TaskRunner
from hrt_gui.model.parameters import load_reference_machine

log = logging.getLogger(__name__)

PROJECT_FILTER = "hrt_gui project (*.h5 *.hdf5);;All files (*)"
MAX_RECENT = 8
AUTOSAVE_MS = 60_000
_Buttons = QMessageBox.StandardButton


def recovery_folder() -> Path:
    """The folder of the autosave files (the application's local data folder)."""
    base = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppLocalDataLocation)
    folder = Path(base or Path.home() / ".hrt-gui")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def open_or_salvage(path: Path) -> tuple[dict[str, Any], list[str]]:
    """Load a project; if it is damaged, what of it is intact and what is not.

    Runs in a worker. An empty list of problems means the project loaded completely.

    Raises
    ------
    InputError
        The original loading error, if nothing at all can be salvaged.
    """
    try:
        return project_bridge.load_project_parts(path), []
    except InputError as error:
        try:
            parts, problems = project_bridge.salvage_project_parts(path)
        except InputError:
            raise error from None
        return parts, problems or [str(error)]


class ProjectController(QObject):
    """Opens, saves, autosaves and recovers the project of one window.

    Parameters
    ----------
    window
        Parent of the dialogs.
    session, undo_stack
        The window's project state and its undo history (cleared on load).
    runner
        Runs loading in the background.
    status
        ``status(text, milliseconds)`` shows a transient message (the status bar).

    Signals
    -------
    loaded(str)
        A project (or ``"new"``/``"demo"``) was loaded; the argument names it.
    failed(object)
        Opening failed or was declined (the error was shown).
    recent_changed()
        The recent-files list changed.
    """

    loaded = Signal(str)
    failed = Signal(object)
    recent_changed = Signal()

    def __init__(
        self,
        window: QWidget,
        session: Session,
        undo_stack: QUndoStack,
        runner: TaskRunner,
        status: Callable[[str, int], None],
    ) -> None:
        super().__init__(window)
        self.window = window
        self.session = session
        self.undo_stack = undo_stack
        self.runner = runner
        self.status = status
        #: Ask before discarding unsaved changes (off in tests and batch use).
        self.ask_before_close = True
        #: False for batch use (screenshots): no autosave, no recovery files touched.
        self.use_recovery = True
        #: The damaged file the current content was salvaged from (read-only), if any.
        self.salvaged_from: Path | None = None
        self._store: RecoveryStore | None = None
        self._timer = QTimer(self)
        self._timer.setInterval(AUTOSAVE_MS)
        self._timer.timeout.connect(self.autosave)
        self._timer.start()

    # -- recovery store ------------------------------------------------------------------
    @property
    def store(self) -> RecoveryStore:
        """This window's autosave store (created, and locked, on first use)."""
        if self._store is None:
            self._store = RecoveryStore(recovery_folder())
        return self._store

    def autosave(self) -> None:
        """Write unsaved changes to this window's autosave (never over the project)."""
        if not self.session.dirty or not self.use_recovery:
            return
        try:
            project_bridge.save_session(self.session, self.store.path)
        except Exception as exc:  # autosave must never interrupt the operator
            log.warning("autosave failed: %s", exc)
            self.status(f"autosave failed: {exc}", 15000)

    def offer_recovery(self) -> bool:
        """Offer the autosaves of windows that did not close cleanly; True if one opened.

        Only autosaves whose owner is dead are offered (a running window's never).
        "No" keeps the file for the next start; only "Discard" deletes it.
        """
        if not self.use_recovery:
            return False
        for orphan in self.store.orphans():
            when = time.strftime("%Y-%m-%d %H:%M", time.localtime(orphan.modified_s))
            answer = QMessageBox.question(
                self.window,
                "Recover unsaved work?",
                "A window of hrt-gui did not close cleanly; it autosaved its work at"
                f" {when}.\nOpen that autosave? (No keeps it for later; Discard deletes"
                f" it.)\n{orphan.path}",
                _Buttons.Yes | _Buttons.No | _Buttons.Discard,
                _Buttons.Yes,
            )
            if answer == _Buttons.Discard:
                self.store.discard(orphan)
                continue
            if answer != _Buttons.Yes:
                continue
            if self._recover(orphan):
                return True
        return False

    def _recover(self, orphan: Orphan) -> bool:
        try:
            parts, problems = open_or_salvage(orphan.path)
        except Exception as exc:
            show_error(self.window, "Recovery failed (the autosave is kept)", exc)
            return False
        # Ours from now on: the next autosave replaces it, a clean exit removes it.
        path = self.store.adopt(orphan)
        if problems:
            inform(self.window, "Recovered in part", _problem_text(path, problems))
        self._replace(parts, path, recovered=True)
        return True

    # -- opening -------------------------------------------------------------------------
    def confirm_discard(self) -> bool:
        """Ask before unsaved changes are lost; True to go on."""
        if not self.session.dirty or not self.ask_before_close:
            return True
        answer = QMessageBox.question(
            self.window,
            "Unsaved changes",
            "The project has unsaved changes. Save them first?",
            _Buttons.Save | _Buttons.Discard | _Buttons.Cancel,
        )
        if answer == _Buttons.Save:
            return self.save()
        return answer == _Buttons.Discard

    def new_project(self) -> None:
        """An empty project on the reference machine with the physical-estimate model."""
        if not self.confirm_discard():
            return
        from hrt_gui.gui.backend import initial_model

        machine = load_reference_machine()
        self.session.replace(machine, {}, initial_model(machine))
        self.salvaged_from = None
        self.undo_stack.clear()
        self.loaded.emit("new")

    def open_demo(self) -> None:
        """Build the demo project in the background and open it."""
        if not self.confirm_discard():
            return
        self.runner.start(
            lambda progress, cancel: build_demo(progress, cancel),
            "Opening the demo project",
            on_result=self.load_demo,
            on_error=lambda exc: self._open_failed("Demo project", exc),
        )

    def load_demo(self, demo: Any) -> None:
        """Show a built :class:`~hrt_gui.gui.demo.DemoProject`."""
        self.session.replace(demo.machine, demo.records, demo.model, settings=demo.settings)
        self.salvaged_from = None
        self.undo_stack.clear()
        self.status(f"demo project: records {demo.source}", 8000)
        self.loaded.emit("demo")

    def open_dialog(self) -> None:
        """Ask for a project file and open it."""
        if not self.confirm_discard():
            return
        path, _ = QFileDialog.getOpenFileName(self.window, "Open project", "", PROJECT_FILTER)
        if path:
            self.open_project(Path(path), confirm=False)

    def open_project(self, path: Path, confirm: bool = True) -> None:
        """Load a project file in the background; a damaged one offers its intact parts."""
        if confirm and not self.confirm_discard():
            return
        path = Path(path)
        self.runner.start(
            lambda progress, cancel: open_or_salvage(path),
            f"Opening {path.name}",
            on_result=lambda found: self._opened(found, path),
            on_error=lambda exc: self._open_failed(f"Cannot open {path.name}", exc),
        )

    def _opened(self, found: tuple[dict[str, Any], list[str]], path: Path) -> None:
        parts, problems = found
        if not problems:
            self._replace(parts, path)
            return
        answer = QMessageBox.question(
            self.window,
            f"{path.name} is damaged",
            _problem_text(path, problems)
            + "\n\nOpen the parts that are intact? They open read-only: saving asks for a"
            " new file and never replaces the damaged one without asking.",
            _Buttons.Open | _Buttons.Cancel,
            _Buttons.Cancel,
        )
        if answer != _Buttons.Open:
            self.failed.emit(InputError("damaged; not opened", path))
            return
        parts = {**parts, "path": None}
        self._replace(parts, path, salvaged=True)

    def _replace(
        self, parts: dict[str, Any], path: Path, recovered: bool = False, salvaged: bool = False
    ) -> None:
        self.session.replace(**parts)
        self.salvaged_from = path if salvaged else None
        if recovered or salvaged:
            self.session.path = None
            self.session.set_dirty(True)
        else:
            self.add_recent(path)
        self.undo_stack.clear()
        self.loaded.emit(str(path))

    def _open_failed(self, title: str, exc: BaseException) -> None:
        show_error(self.window, title, exc)
        self.failed.emit(exc)

    # -- saving --------------------------------------------------------------------------
    def save(self) -> bool:
        """Save to the project's file (asks for one if it has none, or is read-only)."""
        if self.session.path is None:
            return self.save_as()
        return self.save_to(self.session.path)

    def save_as(self) -> bool:
        """Ask for a file name and save there."""
        suggestion = "project.h5"
        if self.salvaged_from is not None:
            suggestion = str(self.salvaged_from.with_name(f"{self.salvaged_from.stem}-intact.h5"))
        path, _ = QFileDialog.getSaveFileName(
            self.window, "Save project", suggestion, PROJECT_FILTER
        )
        return bool(path) and self.save_to(Path(path))

    def save_to(self, path: Path) -> bool:
        """Write the project to ``path`` atomically; False (and a dialog) on failure."""
        path = Path(path)
        if self.salvaged_from is not None and _same_file(path, self.salvaged_from):
            answer = QMessageBox.question(
                self.window,
                "Replace the damaged file?",
                f"{path} is the damaged file this project was salvaged from. Replacing it"
                " loses the parts that could not be read for good. Replace it?",
                _Buttons.Yes | _Buttons.No,
                _Buttons.No,
            )
            if answer != _Buttons.Yes:
                return False
        try:
            project_bridge.save_session(self.session, path)
        except (InputError, OSError, ImportError) as exc:
            show_error(self.window, "Project not saved", exc)
            return False
        self.session.path = path
        self.salvaged_from = None
        self.session.set_dirty(False)
        self.add_recent(path)
        self.status(f"saved {path}", 5000)
        if self.use_recovery and self._store is not None:
            self._store.clear()
        return True

    # -- recent files --------------------------------------------------------------------
    def recent_files(self) -> list[str]:
        """Recently opened or saved projects, newest first."""
        value = QSettings().value("recent_files", [])
        if isinstance(value, str):
            value = [value]
        return [str(v) for v in (value or [])]

    def add_recent(self, path: Path) -> None:
        """Put ``path`` first in the recent-files list."""
        files = [str(path)] + [f for f in self.recent_files() if f != str(path)]
        QSettings().setValue("recent_files", files[:MAX_RECENT])
        self.recent_changed.emit()

    # -- exit ----------------------------------------------------------------------------
    def shutdown(self) -> None:
        """A clean exit: stop autosaving, remove this window's autosave and lock."""
        self._timer.stop()
        if self._store is not None:
            self._store.close()
        self._store = None


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and a.samefile(b))
    except OSError:
        return False


def _problem_text(path: Path, problems: list[str]) -> str:
    shown = "\n".join(f"• {p}" for p in problems[:8])
    more = f"\n… and {len(problems) - 8} more" if len(problems) > 8 else ""
    return f"These parts of {path} could not be read:\n{shown}{more}"
