"""Atomic writes: regular files only, clear errors on a full disk, nothing left behind."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrt_gui.cli import main as hrt
from hrt_gui.errors import InputError, WriteError
from hrt_gui.io.atomic import (
    TEMP_PATTERN,
    atomic_write_bytes,
    atomic_write_text,
    clean_stale_temp_files,
    temp_name,
)
from hrt_gui.io.csv_records import write_record_csv
from hrt_gui.io.hdf5 import read_record_h5, write_record_h5
from hrt_gui.io.project import Project, load_project, save_project
from hrt_gui.record import Record
from tests.conftest import REPO_ROOT
from tests.io.conftest import make_model, make_record

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX file types and errno")


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


@pytest.fixture
def full_disk(monkeypatch):
    """Every ``os.write`` fails as on a full disk (after the first ``allow`` bytes)."""

    def install(code: int = errno.ENOSPC, allow: int = 0) -> None:
        budget = [allow]

        def write(fd: int, data) -> int:
            if budget[0] <= 0:
                raise OSError(code, os.strerror(code))
            n = min(len(data), budget[0])
            budget[0] -= n
            return real(fd, bytes(data[:n]))

        monkeypatch.setattr(os, "write", write)

    real = os.write
    return install


@pytest.mark.parametrize(
    ("code", "words"),
    [
        (errno.ENOSPC, "no space left"),
        (errno.EDQUOT, "quota"),
        (errno.EROFS, "read-only"),
        (errno.EACCES, "permission denied"),
    ],
)
def test_a_failed_write_is_one_clear_error_and_changes_nothing(
    tmp_path, full_disk, code, words
) -> None:
    path = tmp_path / "drive.csv"
    path.write_text("previous\n")
    full_disk(code, allow=3)  # a partial write first, then the failure
    with pytest.raises(WriteError) as caught:
        atomic_write_text(path, "new content\n" * 1000)
    message = str(caught.value)
    assert words in message and str(path) in message and "\n" not in message
    assert path.read_text() == "previous\n"
    assert _leftovers(tmp_path) == []


def test_a_full_disk_while_saving_a_project_keeps_the_previous_project(tmp_path, full_disk) -> None:
    path = tmp_path / "p.h5"
    save_project(path, Project(model=make_model(), settings={"version": 1}))
    full_disk(allow=4096)
    with pytest.raises(WriteError, match="no space left"):
        save_project(path, Project(records={"r": ("test", make_record())}, settings={"v": 2}))
    assert load_project(path).settings == {"version": 1}
    assert _leftovers(tmp_path) == []


def test_cli_convert_to_hdf5_and_csv_on_a_full_disk(tmp_path, full_disk, capsys) -> None:
    source = tmp_path / "R0.csv"
    write_record_csv(source, make_record())
    for name in ("R.h5", "R.csv"):
        out = tmp_path / name
        out.write_bytes(b"previous")
        full_disk()
        code = hrt(["convert", str(source), "-o", str(out), "--force"])
        err = capsys.readouterr().err
        assert code == 1, err  # the environment failed, not the arguments
        assert err.count("\n") == 1 and "no space left" in err and "Traceback" not in err
        assert out.read_bytes() == b"previous"
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("kind", ["fifo", "folder", "device"])
def test_only_regular_files_are_replaced_even_with_force(tmp_path, kind) -> None:
    if kind == "fifo":
        target = tmp_path / "pipe"
        os.mkfifo(target)
    elif kind == "folder":
        target = tmp_path / "folder"
        target.mkdir()
    else:
        target = Path("/dev/null")
    before = os.lstat(target).st_mode
    with pytest.raises(InputError, match="not a regular file"):
        atomic_write_bytes(target, b"x", overwrite=True)
    assert os.lstat(target).st_mode == before
    assert _leftovers(tmp_path) == []


def test_cli_force_refuses_a_fifo(tmp_path, capsys) -> None:
    source = tmp_path / "R0.csv"
    write_record_csv(source, make_record())
    os.mkfifo(tmp_path / "out.csv")
    assert hrt(["convert", str(source), "-o", str(tmp_path / "out.csv"), "--force"]) == 2
    assert "FIFO" in capsys.readouterr().err


def test_a_dangling_symlink_needs_force_and_is_replaced_by_a_file(tmp_path) -> None:
    link = tmp_path / "out.h5"
    link.symlink_to(tmp_path / "nowhere" / "target.h5")
    with pytest.raises(InputError, match="symbolic link exists"):
        write_record_h5(link, make_record(), overwrite=False)
    write_record_h5(link, make_record(), overwrite=True)
    # The link itself became the file; what it pointed to was not created.
    assert not link.is_symlink() and link.is_file()
    assert not (tmp_path / "nowhere").exists()
    assert read_record_h5(link).n_samples == make_record().n_samples


def test_a_live_symlink_is_replaced_and_its_target_left_alone(tmp_path) -> None:
    target = tmp_path / "target.txt"
    target.write_text("target\n")
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    atomic_write_text(link, "new\n", overwrite=True)
    assert not link.is_symlink() and link.read_text() == "new\n"
    assert target.read_text() == "target\n"


@pytest.mark.parametrize("length", [245, 255])
def test_long_names_get_temp_names_within_the_name_limit(tmp_path, length) -> None:
    path = tmp_path / ("r" * (length - 3) + ".h5")
    assert len(path.name) == length
    name = temp_name(path)
    assert len(name.encode()) <= os.pathconf(tmp_path, "PC_NAME_MAX")
    assert TEMP_PATTERN.match(name)
    write_record_h5(path, make_record())
    assert read_record_h5(path).n_samples == make_record().n_samples
    assert _leftovers(tmp_path) == []


def test_multibyte_names_are_cut_on_a_character_boundary(tmp_path) -> None:
    path = tmp_path / ("\u00e9" * 120 + ".csv")  # 242 bytes in UTF-8
    name = temp_name(path)
    assert len(name.encode()) <= 255
    name.encode("utf-8")  # no half character left


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_stale_temp_files_of_dead_writers_are_removed_at_the_next_write(tmp_path) -> None:
    dead = tmp_path / f".p.h5.hrt-{_dead_pid()}-0123abcd.tmp"
    live = tmp_path / f".p.h5.hrt-{os.getpid()}-0123abcd.tmp"
    foreign = tmp_path / ".p.h5.abc123.tmp"  # not ours (no PID): never touched
    for path in (dead, live, foreign):
        path.write_bytes(b"partial")
    atomic_write_text(tmp_path / "other.txt", "x")
    assert not dead.exists() and live.exists() and foreign.exists()
    assert clean_stale_temp_files(tmp_path) == []


def test_interrupted_writer_leaves_no_temp(tmp_path, monkeypatch) -> None:
    def boom(fd: int) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(tmp_path / "a.txt", "x")
    assert list(tmp_path.iterdir()) == []


def test_real_small_filesystem_full_gives_exit_2_not_a_crash(tmp_path) -> None:
    """``hrt convert`` onto a 1 MiB tmpfs (in a private mount namespace, if allowed)."""
    if shutil.which("unshare") is None:
        pytest.skip("unshare is not available")
    mount = tmp_path / "small"
    mount.mkdir()
    source = tmp_path / "R0.csv"
    rng = np.random.default_rng(5)
    n = 100_000
    t = np.arange(n) / 1e5
    # Noise does not compress: ~3 MiB as HDF5, three times the file system.
    write_record_csv(source, Record(t, rng.normal(size=n), t * 4.0, rng.normal(size=n) * 1e4))
    probe = subprocess.run(
        ["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o size=1m tmpfs {mount}"],
        capture_output=True,
    )
    if probe.returncode != 0:
        pytest.skip("mounting a tmpfs is not permitted here")
    script = (
        f"mount -t tmpfs -o size=1m tmpfs {mount} && echo previous > {mount}/R.h5 &&"
        f" {sys.executable} -m hrt_gui convert {source} -o {mount}/R.h5 --force;"
        f" echo rc=$?; cat {mount}/R.h5; ls -a {mount}"
    )
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    done = subprocess.run(
        ["unshare", "-rm", "sh", "-c", script],
        capture_output=True,
        text=True,
        errors="replace",
        env=env,
    )
    lines = done.stdout.split()
    assert "rc=1" in lines, (done.stdout, done.stderr)
    assert "previous" in lines
    assert [n for n in lines if n.endswith(".tmp")] == []
    assert "no space left" in done.stderr and "Traceback" not in done.stderr


def test_a_folder_of_outputs_appears_complete_or_not_at_all(tmp_path) -> None:
    from hrt_gui.io.atomic import atomic_folder

    target = tmp_path / "runs"
    with pytest.raises(RuntimeError), atomic_folder(target) as out:
        (out / "a.csv").write_text("1")
        raise RuntimeError("the disk filled up after the first file")
    assert not target.exists() and list(tmp_path.iterdir()) == []
    with atomic_folder(target) as out:
        (out / "a.csv").write_text("1")
    assert sorted(p.name for p in target.iterdir()) == ["a.csv"]
    with pytest.raises(InputError, match="not empty"), atomic_folder(target):
        pass
    with pytest.raises(RuntimeError), atomic_folder(target, overwrite=True) as out:
        (out / "b.csv").write_text("2")
        raise RuntimeError("killed midway")
    assert sorted(p.name for p in target.iterdir()) == ["a.csv"]  # the old set is intact
    with atomic_folder(target, overwrite=True) as out:
        (out / "b.csv").write_text("2")
    assert sorted(p.name for p in target.iterdir()) == ["b.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]


def test_cli_simulate_calibration_on_a_full_disk_leaves_no_partial_folder(
    tmp_path, monkeypatch, capsys
) -> None:
    import hrt_gui.cli.simulate_cmd as simulate_cmd

    written = []
    real_write = simulate_cmd._write

    def write_then_fill(path, record, overwrite):
        if written:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        written.append(path)
        real_write(path, record, overwrite)

    monkeypatch.setattr(simulate_cmd, "_write", write_then_fill)
    out = tmp_path / "cal"
    args = ["simulate", "calibration", "--drives", "1,2", "--duration", "0.05", "-o", str(out)]
    assert hrt(args) == 1
    assert "no space left" in capsys.readouterr().err
    assert not out.exists() and list(tmp_path.iterdir()) == []
