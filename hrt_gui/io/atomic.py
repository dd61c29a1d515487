"""Atomic file writes: temp file in the same folder, write, fsync, rename.

A crash or a kill at any moment leaves either the old file or the new one, never a
truncated mixture: :func:`os.replace` is atomic on POSIX and Windows when source and
target are on the same file system, which is why the temp file lives beside the target.

Rules every writer here follows:

* **Regular files only.** A target that is a directory, FIFO, socket or device node is
  refused even with ``overwrite`` (``--force``): replacing ``/dev/sda`` or a pipe some
  other program reads from is never what an operator meant.
* **Symbolic links are replaced, not followed.** A link (live or dangling) counts as an
  existing file, so it needs ``overwrite``; the rename then replaces the *link itself*
  with a regular file and leaves whatever it pointed to untouched. Writing through the
  link instead could put the temp file on another file system, where the rename is no
  longer atomic.
* **A failed write changes nothing.** Any :class:`OSError` (no space, quota, read-only
  file system, permission) becomes one :class:`~hrt_gui.errors.WriteError` naming the
  file and the cause; the temp file is removed and the previous file is left as it was.
* **Temp files are recognisable.** They are named ``.<name>.hrt-<pid>-<token>.tmp``
  (the name shortened so the whole stays within the folder's name limit). One left by a
  killed process (its PID no longer lives) is removed by :func:`clean_stale_temp_files`,
  which every write into a folder runs first.

HDF5 content is built in memory and written here as bytes (``hrt_gui.io.hdf5``): libhdf5
writing to a full disk can crash the process, a ``write()`` of bytes cannot.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import stat
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

from hrt_gui.errors import InputError, WriteError

#: Temp files: ``.<name>.hrt-<pid>-<token>.tmp``; the PID tells a live writer's file from
#: one a killed process left behind.
TEMP_PATTERN = re.compile(r"^\..*\.hrt-(?P<pid>\d+)-[0-9a-f]{8}\.tmp$", re.DOTALL)
_NAME_MAX_FALLBACK = 255
_CAUSES = {
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "disk quota exceeded",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.ENAMETOOLONG: "file name too long",
    errno.EIO: "input/output error",
}


def write_error(exc: OSError, path: str | Path) -> WriteError:
    """The one-line error for a failed write of ``path`` (the old file is unchanged)."""
    cause = _CAUSES.get(exc.errno or 0, exc.strerror or type(exc).__name__)
    return WriteError(f"cannot write file ({cause}); any previous file is unchanged", path)


def check_target(path: str | Path, *, overwrite: bool) -> None:
    """Refuse a target that is not a regular file, or exists when ``overwrite`` is false.

    Raises
    ------
    InputError
        For a directory, FIFO, socket or device node (whatever ``overwrite`` says), for
        an existing file or link (live or dangling) without ``overwrite``, and for a
        missing folder.
    """
    path = Path(path)
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise write_error(exc, path) from None
    if info is not None:
        kind = _kind(info.st_mode)
        if kind is not None:
            raise InputError(f"is a {kind}, not a regular file; refusing to replace it", path)
        if not overwrite:
            what = "a symbolic link" if stat.S_ISLNK(info.st_mode) else "file"
            raise InputError(f"{what} exists (use --force to overwrite)", path)
    directory = _directory(path)
    if not directory.is_dir():
        raise InputError("folder does not exist", directory)


def _kind(mode: int) -> str | None:
    if stat.S_ISREG(mode) or stat.S_ISLNK(mode):
        return None
    if stat.S_ISDIR(mode):
        return "folder"
    if stat.S_ISFIFO(mode):
        return "FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "device node"
    return "special file"


def _directory(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def _name_max(directory: Path) -> int:
    try:
        return int(os.pathconf(directory, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return _NAME_MAX_FALLBACK


def temp_name(path: Path, pid: int | None = None) -> str:
    """A fresh temp-file name beside ``path`` that fits the folder's name limit."""
    pid = os.getpid() if pid is None else pid
    tail = f".hrt-{pid}-{secrets.token_hex(4)}.tmp"
    budget = _name_max(_directory(path)) - len(tail.encode()) - 1
    name = path.name.encode("utf-8", "surrogateescape")[: max(budget, 1)]
    # A cut inside a multi-byte character would leave an undecodable name.
    return "." + name.decode("utf-8", "ignore") + tail


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process: alive, not ours to judge
    except OSError:
        return True
    return True


def clean_stale_temp_files(directory: str | Path) -> list[Path]:
    """Remove temp files of this module whose writing process no longer lives.

    Files of live processes (including this one) are kept: they may be mid-write.
    Returns the removed paths; a folder that cannot be listed removes nothing.
    """
    removed: list[Path] = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    for entry in entries:
        match = TEMP_PATTERN.match(entry.name)
        if match is None or _pid_alive(int(match["pid"])):
            continue
        with contextlib.suppress(OSError):
            if entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
            elif entry.is_dir(follow_symlinks=False):  # a killed atomic_folder
                import shutil

                shutil.rmtree(entry.path)
                removed.append(Path(entry.path))
    return removed


def _create_temp(path: Path) -> tuple[int, str]:
    directory = _directory(path)
    for _ in range(100):
        tmp = str(directory / temp_name(path))
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600), tmp
        except FileExistsError:
            continue
        except OSError as exc:
            raise write_error(exc, path) from None
    raise WriteError("cannot create a temporary file beside it", path)


def _write_all(fd: int, data: bytes | memoryview) -> None:
    view = memoryview(data)
    while view:
        written = os.write(fd, view[: 1 << 24])
        view = view[written:]


def atomic_write_bytes(path: str | Path, data: bytes, *, overwrite: bool = True) -> None:
    """Write ``data`` to ``path`` atomically.

    Raises
    ------
    InputError
        If the target is not a regular file, exists without ``overwrite``, or its folder
        is missing (:func:`check_target`).
    WriteError
        If writing fails (full disk, quota, read-only, permission); nothing is left behind.
    """
    path = Path(path)
    check_target(path, overwrite=overwrite)
    directory = _directory(path)
    clean_stale_temp_files(directory)
    fd, tmp = _create_temp(path)
    try:
        try:
            _set_mode(tmp, path)
            _write_all(fd, data)
            os.fsync(fd)
        finally:
            os.close(fd)
        check_target(path, overwrite=overwrite)  # nothing special appeared meanwhile
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise write_error(exc, path) from None
        raise
    _fsync_directory(directory)


def atomic_write_text(path: str | Path, text: str, *, overwrite: bool = True) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, text.encode("utf-8"), overwrite=overwrite)


@contextlib.contextmanager
def atomic_open(path: str | Path, *, overwrite: bool = True) -> Iterator[BinaryIO]:
    """A binary buffer whose content replaces ``path`` when the block exits cleanly.

    The content is collected in memory and written by :func:`atomic_write_bytes`, so a
    failure inside the block writes nothing at all.
    """
    import io

    check_target(path, overwrite=overwrite)
    buffer = io.BytesIO()
    yield buffer
    atomic_write_bytes(path, buffer.getvalue(), overwrite=overwrite)


def atomic_write_with(
    path: str | Path, writer: Callable[[Path], None], *, overwrite: bool = True
) -> None:
    """Let ``writer(tmp_path)`` create a file, then move it into place.

    For libraries that insist on a path. Prefer building bytes in memory and calling
    :func:`atomic_write_bytes` (libhdf5 on a full disk may crash instead of raising).
    """
    path = Path(path)
    check_target(path, overwrite=overwrite)
    directory = _directory(path)
    clean_stale_temp_files(directory)
    fd, tmp = _create_temp(path)
    os.close(fd)
    try:
        _set_mode(tmp, path)
        writer(Path(tmp))
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        check_target(path, overwrite=overwrite)
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise write_error(exc, path) from None
        raise
    _fsync_directory(directory)


def _set_mode(tmp_name: str, path: Path) -> None:
    # The temp file is created 0600; a replaced file keeps its mode, a new one gets the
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


@contextlib.contextmanager
def atomic_folder(path: str | Path, *, overwrite: bool = False) -> Iterator[Path]:
    """Build a folder of output files that appears complete or not at all.

    The caller writes its files into the yielded temporary folder (a hidden sibling named
    like a temp file, so :func:`clean_stale_temp_files` recognises a killed writer's); on
    success it is renamed into place. An existing target folder is replaced only with
    ``overwrite`` (the CLI's ``--force``): it is moved aside, the new folder renamed in,
    and the old one removed, so a failure at any point leaves either the old folder or
    the new one. On an exception the temporary folder is removed and the target is as it
    was.

    Raises
    ------
    InputError
        The target is a file, or a non-empty folder without ``overwrite``.
    WriteError
        The folder could not be created or renamed (one line naming it).
    """
    import shutil

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError("must be a folder for several output files", path)
    if path.is_dir() and any(path.iterdir()) and not overwrite:
        raise InputError("folder is not empty (use --force to overwrite)", path)
    parent = _directory(path)
    clean_stale_temp_files(parent)
    temp = parent / temp_name(path)
    try:
        os.mkdir(temp)
    except OSError as exc:
        raise write_error(exc, path) from None
    try:
        yield temp
        if path.is_dir():
            aside = parent / temp_name(path)
            os.rename(path, aside)
            try:
                os.rename(temp, path)
            except OSError:
                os.rename(aside, path)  # put the old folder back
                raise
            shutil.rmtree(aside, ignore_errors=True)
        else:
            os.rename(temp, path)
        _fsync_directory(parent)
    except OSError as exc:
        shutil.rmtree(temp, ignore_errors=True)
        raise write_error(exc, path) from None
    except BaseException:
        shutil.rmtree(temp, ignore_errors=True)
        raise
