"""Fixtures of the GUI tests: isolated QSettings, non-blocking dialogs, leak checks, demo data."""

from __future__ import annotations

import gc
import os

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import pytest
from PySide6.QtCore import QCoreApplication, QSettings, QStandardPaths, QThreadPool
from PySide6.QtWidgets import QApplication, QMessageBox


@pytest.fixture(autouse=True)
def isolated_settings(tmp_path, qapp, monkeypatch):
    """QSettings and the app-data folder (log, autosave) point into a temporary folder.

    Per test, not Qt's shared ``~/.qttest``: two test runs on one machine (a developer's
    and a CI clone) otherwise share the autosave file and delete each other's.
    """
    QCoreApplication.setOrganizationName("hrt_gui_tests")
    QCoreApplication.setApplicationName("hrt-gui-tests")
    QStandardPaths.setTestModeEnabled(False)
    for variable in ("XDG_DATA_HOME", "XDG_CONFIG_HOME", "XDG_CACHE_HOME", "XDG_STATE_HOME"):
        monkeypatch.setenv(variable, str(tmp_path / "xdg" / variable.lower()))
    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    QSettings.setPath(
        QSettings.Format.IniFormat, QSettings.Scope.UserScope, str(tmp_path / "settings")
    )
    QSettings().clear()
    yield tmp_path / "settings"
    QSettings().clear()


class DialogLog(list):
    """The message boxes a test opened: (kind, title, text)."""

    answer = QMessageBox.StandardButton.Yes

    def texts(self) -> str:
        return "\n".join(f"{kind}: {title}: {text}" for kind, title, text in self)


@pytest.fixture(autouse=True)
def dialogs(monkeypatch):
    """Message boxes are recorded instead of blocking the test."""
    log = DialogLog()

    def static(kind):
        def show(parent, title, text, *args, **kwargs):
            log.append((kind, title, text))
            return log.answer if kind == "question" else QMessageBox.StandardButton.Ok

        return show

    for kind in ("warning", "critical", "information", "question"):
        monkeypatch.setattr(QMessageBox, kind, staticmethod(static(kind)))
    monkeypatch.setattr(QMessageBox, "about", staticmethod(static("about")))

    def exec_(box):
        log.append(("exec", box.windowTitle() or box.text(), box.text()))
        return QMessageBox.StandardButton.Ok

    monkeypatch.setattr(QMessageBox, "exec", exec_)
    return log


def _visible_top_levels() -> dict[int, str]:
    """``{id: class name}`` of the visible top-level widgets.

    Python's garbage collector must not run while Qt's list is walked: collecting a
    Python-owned top-level widget would delete it under a pointer the list still holds
    (seen as a rare segfault in this fixture). So collect first, then walk with gc off.
    """
    gc.collect()
    QApplication.processEvents()
    gc.disable()
    try:
        return {id(w): type(w).__name__ for w in QApplication.topLevelWidgets() if w.isVisible()}
    finally:
        gc.enable()


@pytest.fixture(autouse=True)
def no_leaks(qapp):
    """Fail a test that leaves worker threads running or windows open."""
    before = set(_visible_top_levels())
    yield
    pool = QThreadPool.globalInstance()
    assert pool.waitForDone(20000), "a worker task did not finish"
    assert pool.activeThreadCount() == 0
    leaked = [name for key, name in _visible_top_levels().items() if key not in before]
    assert leaked == [], f"windows left open: {leaked}"


@pytest.fixture(scope="session")
def demo_project():
    """The demo project, built once (records simulated or read from sample_data/)."""
    from hrt_gui.gui.demo import build_demo

    return build_demo()


@pytest.fixture
def window(qtbot, demo_project):
    """A main window showing the demo project."""
    from hrt_gui.gui.main_window import MainWindow

    win = MainWindow()
    win.ask_before_close = False
    qtbot.addWidget(win)
    win.resize(1200, 800)
    win.show()
    win.load_demo(demo_project)
    yield win
    win.cancel_all()
    QThreadPool.globalInstance().waitForDone(20000)
    QApplication.processEvents()
    win.close()
