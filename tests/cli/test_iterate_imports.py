"""What ``hrt iterate --method linear`` imports: nothing its inputs and steps do not use.

Each check runs in a fresh interpreter and reads its ``sys.modules`` at the end, so it does
not depend on what this test process has imported already.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]


def _modules_after(code: str, cwd: Path, watched: tuple[str, ...]) -> list[str]:
    """The modules of ``watched`` that ``code`` leaves imported in a fresh interpreter."""
    probe = (
        "import contextlib, io, json, sys\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        + "".join(f"    {line}\n" for line in code.splitlines())
        + f"print(json.dumps([m for m in {watched!r} if m in sys.modules]))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "NUMBA_CACHE_DIR": str(cwd / "numba")}
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, env=env, cwd=cwd, check=True
    )
    return json.loads(done.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def iterate_inputs(tmp_path_factory) -> Path:
    """A model from the reference datasheet (eq. 15) and a simulated 5 m/s record, as CSV."""
    from hrt_gui.cli import main
    from hrt_gui.identification.physical import initial_model
    from hrt_gui.io.model_file import write_model
    from hrt_gui.model.parameters import load_reference_machine

    folder = tmp_path_factory.mktemp("iterate-imports")
    write_model(folder / "model.json", initial_model(load_reference_machine()))
    simulate = ["simulate", "specimen", "--velocity", "5", "--breaking-force", "50000"]
    assert main([*simulate, "-o", str(folder / "record.csv")]) == 0
    return folder


def test_linear_iterate_of_csv_files_imports_no_hdf5(iterate_inputs):
    files = "--model model.json --drive record.csv --record record.csv"
    code = (
        "from hrt_gui.cli import main\n"
        f"assert main('iterate {files} --velocity 5 --method linear -o next.csv'.split()) == 0\n"
    )
    imported = _modules_after(code, iterate_inputs, ("h5py", "hrt_gui.io.hdf5", "numpy"))
    assert imported == ["numpy"]  # the probe ran the command (numpy), without h5py
    assert (iterate_inputs / "next.csv").is_file()


def test_importing_the_lti_module_imports_no_python_control(tmp_path):
    imported = _modules_after(
        "import hrt_gui.model.lti", tmp_path, ("control", "matplotlib", "hrt_gui.model.lti")
    )
    assert imported == ["hrt_gui.model.lti"]


def test_the_lti_functions_import_python_control_when_called(tmp_path):
    code = "from hrt_gui.model import lti\nlti.second_order_tf(100.0, 0.7)\n"
    assert _modules_after(code, tmp_path, ("control",)) == ["control"]


#: What the linear path does without: scipy.signal's import (~1 s: it imports scipy.stats,
#: scipy.optimize and scipy.interpolate), python-control with matplotlib (~0.5 s) and
#: scipy.ndimage (~0.3 s); hrt_gui.signals.iir, .running and hrt_gui.model.frequency
#: compute what the command needs of them.
SLOW_LIBRARIES = (
    "scipy.signal",
    "scipy.stats",
    "scipy.optimize",
    "scipy.interpolate",
    "scipy.ndimage",
    "control",
    "matplotlib",
)


def test_linear_iterate_of_csv_files_imports_no_python_control(iterate_inputs):
    files = "--model model.json --drive record.csv --record record.csv"
    code = (
        "from hrt_gui.cli import main\n"
        f"assert main('iterate {files} --velocity 5 --method linear -o lin.csv'.split()) == 0\n"
    )
    imported = _modules_after(code, iterate_inputs, ("control", "matplotlib", "numpy"))
    assert imported == ["numpy"]  # the probe ran the command (numpy), without python-control
    assert (iterate_inputs / "lin.csv").is_file()


def test_linear_iterate_imports_scipy_signal_only_through_the_forecast_problem(iterate_inputs):
    """Which module of the package first imports each slow library on the linear path.

    The model-based forecast problem (``learning/model_based/problem.py``, shared by the
    check before the shot) still imports scipy.signal at module level; no other module of
    the path may import a slow library.
    """
    files = "--model model.json --drive record.csv --record record.csv"
    code = (
        "import builtins\n"
        "first = {}\n"
        "plain_import = builtins.__import__\n"
        "def recording_import(name, globals=None, locals=None, fromlist=(), level=0):\n"
        "    importer = (globals or {}).get('__name__', '')\n"
        "    names = [name] + [f'{name}.{item}' for item in fromlist or ()]\n"
        f"    for wanted in {SLOW_LIBRARIES!r}:\n"
        "        if wanted in names and wanted not in sys.modules:\n"
        "            first.setdefault(wanted, importer)\n"
        "    return plain_import(name, globals, locals, fromlist, level)\n"
        "builtins.__import__ = recording_import\n"
        "from hrt_gui.cli import main\n"
        f"assert main('iterate {files} --velocity 5 --method linear -o hook.csv'.split()) == 0\n"
        "builtins.__import__ = plain_import\n"
        "sys.modules['first_importers'] = first\n"
    )
    probe = code + "print(json.dumps(sys.modules['first_importers']), file=sys.stderr)\n"
    env = {
        **os.environ,
        "PYTHONPATH": str(REPO_ROOT),
        "NUMBA_CACHE_DIR": str(iterate_inputs / "numba"),
    }
    done = subprocess.run(
        [sys.executable, "-c", "import json, sys\n" + probe],
        capture_output=True,
        text=True,
        env=env,
        cwd=iterate_inputs,
        check=True,
    )
    first = json.loads(done.stderr.strip().splitlines()[-1])
    from_package = {lib: who for lib, who in first.items() if who.startswith("hrt_gui")}
    assert from_package == {}
    assert (iterate_inputs / "hook.csv").is_file()


def test_linear_iterate_of_csv_files_imports_no_slow_library(iterate_inputs):
    files = "--model model.json --drive record.csv --record record.csv"
    code = (
        "from hrt_gui.cli import main\n"
        f"assert main('iterate {files} --velocity 5 --method linear -o fast.csv'.split()) == 0\n"
    )
    imported = _modules_after(code, iterate_inputs, (*SLOW_LIBRARIES, "numpy"))
    assert imported == ["numpy"]
