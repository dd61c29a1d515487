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
