"""The export-folder watcher: each complete record reported once, partial ones never."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hrt_gui.errors import InputError
from hrt_gui.io.watch import FolderWatcher


def _touch(path: Path, text: str, mtime_ns: int) -> None:
    path.write_text(text, encoding="utf-8")
    os.utime(path, ns=(mtime_ns, mtime_ns))


def test_existing_files_are_taken_as_handled_and_new_ones_reported_once(tmp_path: Path) -> None:
    _touch(tmp_path / "old.csv", "x", 1)
    watcher = FolderWatcher(tmp_path, settle_polls=1)
    assert watcher.poll() == []
    _touch(tmp_path / "R1.csv", "a", 2)
    assert watcher.poll() == []  # first seen: not yet known to be complete
    assert watcher.poll() == [tmp_path / "R1.csv"]
    assert watcher.poll() == []  # never twice


def test_a_file_still_growing_is_not_reported(tmp_path: Path) -> None:
    watcher = FolderWatcher(tmp_path, settle_polls=2)
    watcher.poll()
    path = tmp_path / "R2.csv"
    for n in range(1, 5):
        _touch(path, "a" * n, n)  # the controller is still writing
        assert watcher.poll() == []
    assert watcher.poll() == []  # unchanged once
    assert watcher.poll() == [path]  # unchanged twice


def test_temporary_names_empty_files_and_other_types_are_ignored(tmp_path: Path) -> None:
    watcher = FolderWatcher(tmp_path, settle_polls=1)
    watcher.poll()
    for name in (".R3.csv", "R3.csv.tmp", "R3.part", "notes.pdf"):
        _touch(tmp_path / name, "a", 5)
    _touch(tmp_path / "empty.csv", "", 5)
    (tmp_path / "sub.csv").mkdir()
    assert watcher.poll() == [] and watcher.poll() == []
    # The controller renames its temporary file when done: now it is a record.
    os.replace(tmp_path / "R3.csv.tmp", tmp_path / "R3.csv")
    watcher.poll()
    assert watcher.poll() == [tmp_path / "R3.csv"]


def test_a_missing_folder_is_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="watch folder"):
        FolderWatcher(tmp_path / "nope")
