"""Autosave files of each window and instance, locked by their owner (Qt-free).

Every window owns one autosave ``recovery-<pid>-<n>.h5`` (``n`` counts the windows of
one process) and holds an exclusive :func:`fcntl.flock` on its companion
``recovery-<pid>-<n>.lock`` for as long as it lives. The kernel drops the lock when the
owner dies, however it dies (crash, SIGKILL, power cut), so "the lock can be taken"
means exactly "the owner is gone". Another instance therefore only ever offers the
autosaves of dead owners as crash recovery, never a live window's work, and nothing here
deletes another owner's file unless that owner is dead and the operator said so.

``flock`` locks belong to an open file description, not to a process, so two windows of
one process exclude each other too. Where ``fcntl`` is missing (Windows) the owner's
PID, read from the file name, decides instead.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
from dataclasses import dataclass
from pathlib import Path

from hrt_gui.io.atomic import clean_stale_temp_files

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

#: ``recovery-<pid>-<n>.h5``: the autosave of window ``n`` of process ``pid``.
AUTOSAVE_PATTERN = re.compile(r"^recovery-(?P<pid>\d+)-(?P<n>\d+)\.h5$")
_WINDOWS = itertools.count(1)


@dataclass(frozen=True)
class Orphan:
    """An autosave whose owner is dead: what crash recovery may offer.

    Attributes
    ----------
    path
        The autosave file.
    modified_s
        Its modification time (seconds since the epoch).
    """

    path: Path
    modified_s: float


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def _lock_of(autosave: Path) -> Path:
    return autosave.with_suffix(".lock")


def owner_alive(autosave: Path) -> bool:
    """Whether the window that owns ``autosave`` still runs (its lock is held)."""
    match = AUTOSAVE_PATTERN.match(autosave.name)
    if match is None:
        return False
    if fcntl is None:  # pragma: no cover - Windows
        return _pid_alive(int(match["pid"]))
    try:
        fd = os.open(_lock_of(autosave), os.O_RDWR)
    except FileNotFoundError:
        # An owner takes its lock before its first autosave and removes the lock after
        # the autosave, so a lock-less autosave belongs to nobody alive, unless the
        # owner is between the two steps: its PID then still lives.
        return _pid_alive(int(match["pid"])) and int(match["pid"]) != os.getpid()
    except OSError:
        return True  # cannot tell: treat as alive (never take another's work)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)  # also releases the probe's lock
    return False


class RecoveryStore:
    """The autosave of one window, and the orphaned autosaves of dead windows.

    Parameters
    ----------
    folder
        Where autosaves live (the application's data folder).
    instance
        The owner's id (default: ``<pid>-<n>``, unique per window of this process).

    The store takes its lock when created and keeps it until :meth:`close`.
    """

    def __init__(self, folder: str | Path, instance: str | None = None) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.instance = instance or f"{os.getpid()}-{next(_WINDOWS)}"
        self.path = self.folder / f"recovery-{self.instance}.h5"
        if not AUTOSAVE_PATTERN.match(self.path.name):
            raise ValueError(f"instance id {self.instance!r} is not '<pid>-<n>'")
        self._lock_fd: int | None = None
        self._lock()
        clean_stale_temp_files(self.folder)  # saves killed mid-write leave those
        self._remove_dead_locks()

    def _lock(self) -> None:
        if fcntl is None:  # pragma: no cover - Windows
            return
        fd = os.open(_lock_of(self.path), os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise RuntimeError(f"autosave {self.path} is locked by another window") from None
        self._lock_fd = fd

    def _remove_dead_locks(self) -> None:
        # A dead owner whose autosave was already gone leaves only its lock file.
        for lock in self.folder.glob("recovery-*.lock"):
            autosave = lock.with_suffix(".h5")
            if not autosave.exists() and autosave != self.path and not owner_alive(autosave):
                with contextlib.suppress(OSError):
                    lock.unlink()

    @property
    def alive(self) -> bool:
        """Whether this store still holds its lock (until :meth:`close`)."""
        return self._lock_fd is not None

    def orphans(self) -> list[Orphan]:
        """Autosaves of dead owners, newest first (never this store's or a live one's)."""
        found = []
        for path in self.folder.glob("recovery-*.h5"):
            if path == self.path or not AUTOSAVE_PATTERN.match(path.name):
                continue
            if owner_alive(path):
                continue
            with contextlib.suppress(OSError):
                found.append(Orphan(path, path.stat().st_mtime))
        return sorted(found, key=lambda o: o.modified_s, reverse=True)

    def adopt(self, orphan: Orphan) -> Path:
        """Make a dead owner's autosave this window's own (it is then autosaved over)."""
        if owner_alive(orphan.path):
            raise RuntimeError(f"{orphan.path} belongs to a running window")
        os.replace(orphan.path, self.path)
        with contextlib.suppress(OSError):
            _lock_of(orphan.path).unlink()
        return self.path

    def discard(self, orphan: Orphan) -> None:
        """Delete a dead owner's autosave (only on the operator's explicit word)."""
        if owner_alive(orphan.path):
            raise RuntimeError(f"{orphan.path} belongs to a running window")
        for path in (orphan.path, _lock_of(orphan.path)):
            with contextlib.suppress(FileNotFoundError):
                path.unlink()

    def clear(self) -> None:
        """Delete this window's autosave (its work was saved)."""
        self.path.unlink(missing_ok=True)

    def close(self) -> None:
        """A clean exit: the autosave goes, then the lock."""
        self.clear()
        if self._lock_fd is not None:
            with contextlib.suppress(OSError):
                _lock_of(self.path).unlink()
            os.close(self._lock_fd)
            self._lock_fd = None

    def abandon(self) -> None:
        """Release the lock but keep the autosave, as a crash would (for tests)."""
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None
