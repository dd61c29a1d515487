"""Crash hook and error dialogs: log, tell the operator, keep running.

An exception escaping a Qt slot would otherwise print a traceback nobody reads (or end
the process). :func:`install_crash_hook` replaces :data:`sys.excepthook` with one that
writes the traceback to the log file and shows it in a dialog; the event loop goes on.
Errors the user caused (:class:`~hrt_gui.errors.InputError`) get a one-line message
without a traceback, as on the command line.
"""

from __future__ import annotations

import logging
import sys
import traceback
from pathlib import Path
from types import TracebackType

from PySide6.QtCore import QStandardPaths
from PySide6.QtWidgets import QApplication, QMessageBox, QWidget

from hrt_gui.errors import Cancelled, InputError

log = logging.getLogger("hrt_gui.gui")

_showing = False
#: False in batch use (``--screenshot``): errors go to the log and stderr, no dialog
#: waits for a click that never comes.
interactive = True


def set_interactive(value: bool) -> None:
    """Show dialogs (True) or only log and print errors (False)."""
    global interactive
    interactive = bool(value)


def log_path() -> Path:
    """Where the application writes its log (``hrt-gui.log`` in the app data folder)."""
    base = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppLocalDataLocation)
    folder = Path(base or Path.home() / ".hrt-gui")
    folder.mkdir(parents=True, exist_ok=True)
    return folder / "hrt-gui.log"


def configure_logging() -> Path:
    """Send the package's log records to the log file; returns its path."""
    path = log_path()
    handler = logging.FileHandler(path, encoding="utf-8")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger("hrt_gui")
    if not any(
        isinstance(h, logging.FileHandler) and Path(h.baseFilename) == path for h in root.handlers
    ):
        root.addHandler(handler)
    else:
        handler.close()
    root.setLevel(logging.INFO)
    return path


def show_error(parent: QWidget | None, title: str, exc: BaseException) -> None:
    """Tell the operator about a failure: one line for input errors, details otherwise."""
    if isinstance(exc, Cancelled):
        return
    if not interactive:
        log.error("%s: %s", title, exc, exc_info=not isinstance(exc, InputError))
        print(f"hrt-gui: {title}: {exc}", file=sys.stderr)
        return
    if isinstance(exc, InputError):
        log.info("%s: %s", title, exc)
        QMessageBox.warning(parent, title, str(exc))
        return
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    log.error("%s\n%s", title, text)
    box = QMessageBox(
        QMessageBox.Icon.Critical, title, f"{type(exc).__name__}: {exc}", parent=parent
    )
    box.setDetailedText(text)
    box.exec()


def _hook(exc_type: type[BaseException], exc: BaseException, tb: TracebackType | None) -> None:
    global _showing
    if issubclass(exc_type, KeyboardInterrupt):
        QApplication.quit()
        return
    text = "".join(traceback.format_exception(exc_type, exc, tb))
    log.critical("unhandled exception\n%s", text)
    print(text, file=sys.stderr)
    if _showing or not interactive or QApplication.instance() is None:
        return
    _showing = True  # an error inside the dialog must not open another one
    try:
        box = QMessageBox(
            QMessageBox.Icon.Critical,
            "Unexpected error",
            f"{exc_type.__name__}: {exc}\n\nThe application keeps running; the details are"
            f" in the log file {log_path()}.",
        )
        box.setDetailedText(text)
        box.exec()
    finally:
        _showing = False


def install_crash_hook() -> None:
    """Log unhandled exceptions and show them in a dialog instead of dying."""
    sys.excepthook = _hook


def inform(parent: QWidget | None, title: str, text: str) -> None:
    """An information message (logged only in batch use)."""
    log.info("%s: %s", title, text)
    if interactive:
        QMessageBox.information(parent, title, text)
