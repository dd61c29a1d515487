"""Atomic file writes: temp file in the same folder, flush, fsync, rename.

A crash or a kill at any moment leaves either the old file or the new one, never a
truncated mixture: :func:`os.replace` is atomic on POSIX and Windows when source and
target are on the same file system, which is why the temp file lives beside the target.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

from hrt_gui.errors import InputError


@contextlib.contextmanager
def atomic_open(path: str | Path, *, overwrite: bool = True) -> Iterator[BinaryIO]:
    """Open a temporary binary file that replaces ``path`` when the block exits cleanly.

    Parameters
    ----------
    path
        Final destination.
    overwrite
        If false and ``path`` exists, refuse with :class:`InputError`.
    """
    path = Path(path)
    if not overwrite and path.exists():
        raise InputError("file exists (use --force to overwrite)", path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise InputError("folder does not exist", directory)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    _set_mode(tmp_name, path)
    try:
        with os.fdopen(fd, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp_name, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_name)
        raise
    _fsync_directory(directory)


def atomic_write_bytes(path: str | Path, data: bytes, *, overwrite: bool = True) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, overwrite=overwrite) as handle:
        handle.write(data)


def atomic_write_text(path: str | Path, text: str, *, overwrite: bool = True) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"), overwrite=overwrite)


def atomic_write_with(
    path: str | Path, writer: Callable[[Path], None], *, overwrite: bool = True
) -> None:
    """Let ``writer(tmp_path)`` create a file (e.g. with h5py), then move it into place."""
    path = Path(path)
    if not overwrite and path.exists():
        raise InputError("file exists (use --force to overwrite)", path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise InputError("folder does not exist", directory)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    os.close(fd)
    _set_mode(tmp_name, path)
    try:
        writer(Path(tmp_name))
        with open(tmp_name, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp_name, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_name)
        raise
    _fsync_directory(directory)


def _set_mode(tmp_name: str, path: Path) -> None:
    # mkstemp creates 0600 files; a replaced file keeps its mode, a new one gets the
    # mode an ordinary open() would give (0666 minus the umask), so a drive written here
    # is as readable for the controller's account as one copied by hand.
    try:
        mode = path.stat().st_mode & 0o7777
    except OSError:
        mode = 0o666 & ~_umask()
    with contextlib.suppress(OSError):
        os.chmod(tmp_name, mode)


def _umask() -> int:
    # Linux reports the umask without changing it; os.umask() must set it to read it,
    # which races with other threads creating files, so it is only the fallback.
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    umask = os.umask(0o022)
    os.umask(umask)
    return umask


def _fsync_directory(directory: Path) -> None:
    # The rename itself is durable only once the directory entry is on disk.
    if os.name != "posix":
        return
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
