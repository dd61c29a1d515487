"""``hrt --help`` and argument parsing import neither numpy nor scipy.

Numpy and scipy take over a second to import; the parser only needs the standard
library. Each check runs in a fresh interpreter and reads its ``sys.modules``, so it
does not depend on what this test process has imported already.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hrt_gui.cli import COMMAND_MODULES, build_parser, defaults

REPO_ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("numpy", "scipy", "numba", "h5py", "control")


def _modules_after(code: str) -> tuple[list[str], str]:
    """The heavy modules imported by ``code`` in a fresh interpreter, and its stdout."""
    probe = (
        "import contextlib, io, json, sys\n"
        "out = io.StringIO()\n"
        "with contextlib.redirect_stdout(out):\n"
        "    try:\n"
        + "".join(f"        {line}\n" for line in code.splitlines())
        + "    except SystemExit:\n"
        "        pass\n"
        f"print(json.dumps([[m for m in {HEAVY!r} if m in sys.modules], out.getvalue()]))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, env=env, check=True
    )
    heavy, stdout = json.loads(done.stdout.splitlines()[-1])
    return heavy, stdout


def test_building_the_parser_imports_no_numpy():
    heavy, _ = _modules_after("from hrt_gui.cli import build_parser\nbuild_parser()")
    assert heavy == []


def test_hrt_help_imports_no_numpy_and_lists_every_command():
    heavy, stdout = _modules_after("from hrt_gui.cli import main\nmain(['--help'])")
    assert heavy == []
    (commands,) = (a for a in build_parser()._actions if a.dest == "command")
    assert len(commands.choices) >= len(COMMAND_MODULES)  # a module may add several
    for command in commands.choices:
        assert command in stdout


@pytest.mark.parametrize("command", ["iterate", "metrics", "identify", "simulate", "drive"])
def test_a_commands_help_imports_no_numpy(command):
    heavy, stdout = _modules_after(f"from hrt_gui.cli import main\nmain([{command!r}, '--help'])")
    assert heavy == []
    assert f"hrt {command}" in stdout


def test_parser_defaults_equal_the_apis():
    """The literals of :mod:`hrt_gui.cli.defaults` are the API's values."""
    from hrt_gui.learning.methods import METHODS
    from hrt_gui.learning.settings import IterationSettings
    from hrt_gui.signals.filters import DEFAULT_VELOCITY_CUTOFF_HZ
    from hrt_gui.signals.metrics import DEFAULT_FORCE_THRESHOLD_N

    assert defaults.METHODS == METHODS
    assert defaults.DEFAULT_FORCE_THRESHOLD_N == DEFAULT_FORCE_THRESHOLD_N
    assert defaults.DEFAULT_VELOCITY_CUTOFF_HZ == DEFAULT_VELOCITY_CUTOFF_HZ
    api = IterationSettings()
    for name, value in vars(defaults.ITERATION_DEFAULTS).items():
        assert getattr(api, name) == value, name


def test_iterate_parser_uses_the_api_defaults():
    from hrt_gui.learning.settings import IterationSettings

    files = ["--model", __file__, "--drive", __file__, "--record", __file__]
    args = build_parser().parse_args(["iterate", *files, "--velocity", "5", "-o", "next.csv"])
    api = IterationSettings()
    assert args.method == api.method
    assert args.window_before == api.window_before_s
    assert args.window_after == api.window_after_s
    assert args.threshold == api.force_threshold_N
    assert args.p == api.p
    assert args.velocity_fraction == api.velocity_fraction
    assert args.align == api.align
    assert args.time_offset == api.time_offset_s
