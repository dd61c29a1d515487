"""Project controller: per-window autosave and recovery, full disk, damaged projects."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtWidgets import QMessageBox

from hrt_gui.gui.main_window import MainWindow
from hrt_gui.gui.project_controller import recovery_folder
from hrt_gui.gui.recovery import RecoveryStore, owner_alive
from hrt_gui.io.project import Project, load_project, project_bytes, save_project
from tests.conftest import REPO_ROOT

pytestmark = pytest.mark.skipif(os.name != "posix", reason="flock and SIGKILL")
TIMEOUT_MS = 60_000
Buttons = QMessageBox.StandardButton

_OWNER = textwrap.dedent(
    """
    import sys, time
    from hrt_gui.gui.recovery import RecoveryStore
    from hrt_gui.io.project import Project, save_project
    store = RecoveryStore(sys.argv[1])
    save_project(store.path, Project(settings={"note": sys.argv[2]}))
    print(store.path, flush=True)
    time.sleep(600)
    """
)


def _owner_process(folder: Path, note: str) -> tuple[subprocess.Popen, Path]:
    """Another instance that autosaved ``note`` and is still running."""
    child = subprocess.Popen(
        [sys.executable, "-c", _OWNER, str(folder), note],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO_ROOT)},
    )
    return child, Path(child.stdout.readline().strip())


def _kill(child: subprocess.Popen) -> None:
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    child.stdout.close()


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


# ---------------------------------------------------------------- the store (Qt-free part)
def test_two_stores_in_one_process_have_their_own_locked_files(tmp_path) -> None:
    a, b = RecoveryStore(tmp_path), RecoveryStore(tmp_path)
    assert a.path != b.path and a.instance != b.instance
    save_project(a.path, Project(settings={"who": "a"}))
    save_project(b.path, Project(settings={"who": "b"}))
    # Both live: neither sees the other's autosave as recoverable.
    assert a.orphans() == [] and b.orphans() == []
    assert owner_alive(a.path) and owner_alive(b.path)
    a.abandon()  # a dies without cleaning up
    assert [o.path for o in b.orphans()] == [a.path]
    c = RecoveryStore(tmp_path)
    assert [o.path for o in c.orphans()] == [a.path]  # b's file is never offered
    b.close()  # a clean exit removes b's own file only
    assert not b.path.exists() and a.path.exists()
    assert load_project(c.adopt(c.orphans()[0])).settings == {"who": "a"}
    c.close()
    assert list(tmp_path.glob("recovery-*")) == []


def test_a_live_other_process_is_never_offered_a_killed_one_is(tmp_path) -> None:
    child, theirs = _owner_process(tmp_path, "other instance")
    try:
        mine = RecoveryStore(tmp_path)
        assert theirs.exists() and mine.orphans() == []
        with pytest.raises(RuntimeError, match="running window"):
            mine.discard(type("O", (), {"path": theirs})())
        assert theirs.exists()
    finally:
        _kill(child)
    orphans = mine.orphans()
    assert [o.path for o in orphans] == [theirs]
    assert load_project(theirs).settings == {"note": "other instance"}
    mine.discard(orphans[0])
    assert not theirs.exists() and not theirs.with_suffix(".lock").exists()
    mine.close()


def test_start_removes_temp_files_of_killed_autosaves(tmp_path) -> None:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    stale = tmp_path / f".recovery-1-1.h5.hrt-{child.pid}-0badc0de.tmp"
    stale.write_bytes(b"half an autosave")
    store = RecoveryStore(tmp_path)
    assert not stale.exists()
    store.close()


# -------------------------------------------------------------------------- the windows
def _window(qtbot) -> MainWindow:
    win = MainWindow()
    win.ask_before_close = False
    qtbot.addWidget(win)
    win.show()
    return win


def test_a_second_window_offers_only_dead_autosaves_and_no_keeps_them(
    window, qtbot, dialogs
) -> None:
    window.session.set_setting("note", "live work")
    window.projects.autosave()
    live = window.projects.store.path
    child, dead = _owner_process(recovery_folder(), "crashed work")
    _kill(child)
    other = _window(qtbot)
    dialogs.answer = Buttons.No
    assert not other.offer_recovery()
    offered = [text for kind, _title, text in dialogs if kind == "question"]
    assert len(offered) == 1 and str(dead) in offered[0] and str(live) not in offered[0]
    assert dead.exists() and live.exists()  # "No" deletes nothing
    dialogs.answer = Buttons.Yes
    assert other.offer_recovery()  # offered again, and now opened
    assert other.session.setting("note") == "crashed work"
    assert other.session.path is None and other.session.dirty
    assert live.exists()  # the live window's autosave was never touched
    other.close()
    assert live.exists()  # nor by the other window's clean exit
    assert load_project(live).settings["note"] == "live work"


def test_gui_save_on_a_full_disk_keeps_the_previous_file(window, tmp_path, dialogs, monkeypatch):
    path = tmp_path / "project.h5"
    assert window.projects.save_to(path)
    before = path.read_bytes()
    window.session.set_setting("note", "more work")
    assert window.session.dirty

    def full(fd, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with monkeypatch.context() as patch:
        patch.setattr(os, "write", full)
        assert not window.projects.save()
    assert any(
        kind == "warning" and "no space left" in text and str(path) in text
        for kind, _t, text in dialogs
    ), dialogs.texts()
    assert path.read_bytes() == before and window.session.dirty
    assert _leftovers(tmp_path) == []


def test_autosave_on_a_full_disk_is_a_status_message_not_a_crash(
    window, dialogs, monkeypatch
) -> None:
    window.session.set_setting("note", "first")
    window.projects.autosave()
    store = window.projects.store
    before = store.path.read_bytes()
    window.session.set_setting("note", "second")

    def full(fd, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with monkeypatch.context() as patch:
        patch.setattr(os, "write", full)
        window.projects.autosave()
    assert "autosave failed" in window.statusBar().currentMessage()
    assert "no space left" in window.statusBar().currentMessage()
    assert dialogs == []  # the operator is not interrupted
    assert store.path.read_bytes() == before and window.session.dirty
    assert _leftovers(store.folder) == []


def _damaged_project(tmp_path: Path) -> tuple[Path, Project]:
    from tests.io.conftest import make_model, make_record

    project = Project(
        model=make_model(),
        records={"a": ("test", make_record(n=64)), "b": ("role-of-b", make_record(n=80))},
        settings={"note": "x"},
    )
    data = bytearray(project_bytes(project))
    # Damage the header of record "b" (its 'role' attribute text sits in it).
    at = data.find(b"role-of-b")
    assert data.count(b"role-of-b") == 1
    assert at > 0
    data[at] ^= 0x01
    path = tmp_path / "damaged.h5"
    path.write_bytes(bytes(data))
    return path, project


def test_a_damaged_project_opens_its_intact_parts_read_only(window, qtbot, tmp_path, dialogs):
    path, project = _damaged_project(tmp_path)
    original = path.read_bytes()
    dialogs.answer = Buttons.Open
    with qtbot.waitSignal(window.project_loaded, timeout=TIMEOUT_MS):
        window.open_project(path, confirm=False)
    question = [text for kind, _t, text in dialogs if kind == "question"][-1]
    assert "/records/b" in question and "read-only" in question
    assert list(window.session.records) == ["a"]
    np.testing.assert_array_equal(
        window.session.records["a"][1].force_N, project.records["a"][1].force_N
    )
    assert window.session.path is None and window.projects.salvaged_from == path
    assert "read-only" in window.windowTitle()
    # Saving onto the damaged file asks first; "No" leaves it as it was.
    dialogs.answer = Buttons.No
    assert not window.projects.save_to(path)
    assert path.read_bytes() == original
    intact = tmp_path / "intact.h5"
    assert window.projects.save_to(intact)
    assert list(load_project(intact).records) == ["a"]
    assert path.read_bytes() == original


def test_a_damaged_project_declined_changes_nothing(window, qtbot, tmp_path, dialogs):
    path, _project = _damaged_project(tmp_path)
    before = list(window.session.records)
    dialogs.answer = Buttons.Cancel
    with qtbot.waitSignal(window.project_failed, timeout=TIMEOUT_MS):
        window.open_project(path, confirm=False)
    assert list(window.session.records) == before
