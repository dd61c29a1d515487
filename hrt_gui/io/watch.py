"""Watching a controller's export folder for new records.

A controller writes its record of a shot into an export folder, often slowly (a 50 kHz
record of several channels takes a moment) and sometimes under a temporary name that
is renamed at the end. :class:`FolderWatcher` polls the folder and reports a file once,
when it is *complete*: its size (non-zero) and modification time have not changed for
``settle_polls`` polls after the one that first saw it. Polling rather than inotify
keeps it portable (network shares, Windows) and testable without threads; the caller
chooses the interval (the CLI loops with a sleep, the GUI with a QTimer).
"""

from __future__ import annotations

import fnmatch
import os
from dataclasses import dataclass, field
from pathlib import Path

from hrt_gui.errors import InputError

#: Record files the watcher looks at (case-insensitive).
RECORD_PATTERNS = ("*.csv", "*.txt", "*.h5", "*.hdf5", "*.rsp", "*.tim", "*.tdms")
#: Names a writer uses while a file is incomplete; never reported.
PARTIAL_PATTERNS = (".*", "~*", "*.tmp", "*.part", "*.partial", "*.crdownload", "*.lock")


@dataclass
class FolderWatcher:
    """Report each new, completely written record file of a folder once.

    Parameters
    ----------
    folder
        The controller's export folder.
    patterns
        File-name patterns of records (default :data:`RECORD_PATTERNS`).
    settle_polls
        Number of polls after the one that first saw a file at which its size and
        modification time must be unchanged before it counts as complete (at least 1).
    ignore_existing
        Files present at the first poll are taken as already handled (the records of
        earlier shots), so only what appears afterwards is reported.
    """

    folder: Path
    patterns: tuple[str, ...] = RECORD_PATTERNS
    settle_polls: int = 2
    ignore_existing: bool = True
    _seen: set[str] = field(default_factory=set, init=False, repr=False)
    _pending: dict[str, tuple[tuple[int, int], int]] = field(
        default_factory=dict, init=False, repr=False
    )
    _started: bool = field(default=False, init=False, repr=False)

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)
        if self.settle_polls < 1:
            raise InputError(
                f"must be at least 1, got {self.settle_polls}", location="settle_polls"
            )
        if not self.folder.is_dir():
            raise InputError("watch folder does not exist or is not a folder", self.folder)

    def _wanted(self, name: str) -> bool:
        lower = name.lower()
        if any(fnmatch.fnmatch(lower, p) for p in PARTIAL_PATTERNS):
            return False
        return any(fnmatch.fnmatch(lower, p) for p in self.patterns)

    def _scan(self) -> dict[str, tuple[int, int]]:
        found: dict[str, tuple[int, int]] = {}
        try:
            entries = list(os.scandir(self.folder))
        except OSError as exc:
            raise InputError(f"cannot read the watch folder: {exc.strerror}", self.folder) from None
        for entry in entries:
            if not self._wanted(entry.name):
                continue
            try:
                if not entry.is_file():
                    continue
                stat = entry.stat()
            except OSError:
                continue  # vanished between listing and stat: a rename in progress
            found[entry.name] = (stat.st_size, stat.st_mtime_ns)
        return found

    def poll(self) -> list[Path]:
        """Look once; return the files that became complete since the last poll, sorted."""
        found = self._scan()
        if not self._started:
            self._started = True
            if self.ignore_existing:
                self._seen.update(found)
                return []
        ready: list[Path] = []
        for name, signature in found.items():
            if name in self._seen:
                continue
            previous = self._pending.get(name)
            stable = previous[1] + 1 if previous is not None and previous[0] == signature else 0
            if signature[0] > 0 and stable >= self.settle_polls:
                self._seen.add(name)
                self._pending.pop(name, None)
                ready.append(self.folder / name)
            else:
                self._pending[name] = (signature, stable)
        for name in set(self._pending) - set(found):
            del self._pending[name]  # renamed away (a temporary name) or deleted
        return sorted(ready)

    def mark_seen(self, path: str | Path) -> None:
        """Treat ``path`` as handled (e.g. a record imported by hand)."""
        self._seen.add(Path(path).name)
