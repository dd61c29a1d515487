"""``hrt … | head``: when the reader of the output goes away, ``hrt`` stops quietly.

Unix tools end without a message when their output pipe closes (SIGPIPE); the exit
status is 128 + 13. Run in a fresh interpreter whose standard output is a pipe that is
closed before anything is read.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]


def test_a_closed_output_pipe_ends_without_an_error_message(tmp_path) -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "NUMBA_CACHE_DIR": str(tmp_path)}
    # The child writes only after its reader is gone: the read end is closed at once.
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        done = subprocess.run(
            [sys.executable, "-c", "from hrt_gui.cli import main; raise SystemExit(main())",
             "simulate", "machines"],
            stdout=write_end, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
            timeout=120,
        )  # fmt: skip
    finally:
        os.close(write_end)
    assert done.stderr == ""
    assert done.returncode == 141
