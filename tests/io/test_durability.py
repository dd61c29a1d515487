"""SIGKILL in the middle of saving: the previous file must survive, intact and readable.

A child process saves a project (or a drive) over and over, alternating two versions;
the parent kills it with SIGKILL after a random delay, many times, and each time
loads the file: it must be one of the two complete versions, never a mixture. The temp
files the kills leave behind are removed by the next cleanup.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from hrt_gui.io.atomic import TEMP_PATTERN, clean_stale_temp_files
from tests.conftest import REPO_ROOT

pytestmark = pytest.mark.skipif(os.name != "posix", reason="needs SIGKILL")

ITERATIONS = 30

_CHILD = textwrap.dedent(
    """
    import sys
    import numpy as np
    from hrt_gui.record import DriveSignal, Record
    kind, path = sys.argv[1], sys.argv[2]
    if kind == "project":
        from hrt_gui.io.project import Project, save_project
        n = 100_000
        t = np.arange(n) / 1e5
        def version(k):
            rec = Record(t, np.full(n, float(k)), t * 4.0, np.sin(t * 1e3) * 1e4 + k)
            return Project(records={"r": ("test", rec)}, settings={"version": k})
        save = lambda k: save_project(path, version(k))
    else:
        from hrt_gui.learning.safety.gate import write_checked_drive
        from hrt_gui.learning.safety.checks import DriveLimits
        n = 400_000
        def save(k):
            drive = DriveSignal.uniform(np.full(n, k * 0.5), 1e4)
            write_checked_drive(path, drive, None, None, DriveLimits(10.0), overwrite=True)
    import time
    start = time.perf_counter()
    save(1)
    print(f"ready {time.perf_counter() - start:.6f}", flush=True)
    k = 0
    while True:
        k = 2 if k == 1 else 1
        save(k)
    """
)


def _version(kind: str, path: Path) -> int:
    if kind == "project":
        from hrt_gui.io.project import load_project

        project = load_project(path)
        k = project.settings["version"]
        np.testing.assert_array_equal(project.records["r"][1].drive_V, float(k))
        return int(k)
    from hrt_gui.io.drives import read_drive

    values = np.unique(read_drive(path).drive_V)
    k = round(float(values[0]) * 2)
    # One constant value, version 1 (0.5 V) or 2 (1.0 V) within half an int16 count.
    assert values.size == 1 and k in (1, 2)
    assert abs(values[0] - 0.5 * k) <= 0.5 * 10.0 / 32752
    return k


@pytest.mark.parametrize("kind", ["project", "drive"])
def test_sigkill_during_save_leaves_a_complete_file(tmp_path, kind) -> None:
    path = tmp_path / ("p.h5" if kind == "project" else "d.drv")
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    rng = random.Random(1234)
    seen = set()
    kills = 0
    stale: list[Path] = []
    stale_total = 0
    # At least ITERATIONS kills; more (up to 4x) if a loaded machine made every kill land
    # in the same part of the save cycle, so the last assertion tests timing, not luck.
    while kills < ITERATIONS or (seen != {1, 2} and kills < 4 * ITERATIONS):
        kills += 1
        child = subprocess.Popen(
            [sys.executable, "-c", _CHILD, kind, str(path)],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=env,
            cwd=tmp_path,
        )
        try:
            word, duration = child.stdout.readline().split()
            assert word == b"ready"
            # The new writer's first save cleaned what the killed one left behind.
            assert not any(p.exists() for p in stale), stale
            # Up to ~3 save durations: the kill lands at any point of the first few saves.
            time.sleep(rng.uniform(0.0, 3.0 * float(duration)))
            child.send_signal(signal.SIGKILL)
            child.wait(timeout=30)
        finally:
            if child.poll() is None:
                child.kill()
                child.wait()
            child.stdout.close()
        seen.add(_version(kind, path))
        stale = list(tmp_path.glob(".*.tmp"))
        stale_total += len(stale)
    # The kills landed at different points of the save cycle.
    assert seen == {1, 2}
    # Left-over temp files are hidden (.name.hrt-<pid>-*.tmp), never mistaken for the file,
    # and every one of them (their writers are dead) goes at the next cleanup, which
    # every save into the folder and the GUI's start run first.
    leftovers = list(tmp_path.glob(".*.tmp"))
    for leftover in leftovers:
        assert leftover.name.startswith(f".{path.name}.hrt-") and TEMP_PATTERN.match(leftover.name)
    assert sorted(clean_stale_temp_files(tmp_path)) == sorted(leftovers)
    assert list(tmp_path.glob(".*.tmp")) == []
    print(f"{kills} kills left {stale_total} temp files; each was gone after the next start")
