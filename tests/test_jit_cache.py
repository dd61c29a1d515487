"""The compiled kernels are cached on disk, so a second start compiles nothing.

``hrt iterate`` and the GUI start in a fresh process each time; without a usable cache
numba recompiles every kernel (seconds) on every start.
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hrt_gui import _jit

REPO_ROOT = Path(__file__).resolve().parent.parent

#: The modules whose kernels ``hrt iterate`` (linear and model-based) and the GUI run.
KERNEL_MODULES = (
    "hrt_gui.model.calibration",
    "hrt_gui.model.inverse",
    "hrt_gui.model.nonlinear",
    "hrt_gui.model.nonlinear_inverse",
    "hrt_gui.gui.overlay_kernels",
    "hrt_gui.learning.model_based.coupled_linear",
    "hrt_gui.learning.model_based.coupled_nonlinear",
)

needs_numba = pytest.mark.skipif(not _jit.HAVE_NUMBA, reason="numba not available")


def _dispatchers(module_name: str) -> dict[str, object]:
    """numba's dispatcher of every kernel of the module (built here if not run yet)."""
    from numba.core.registry import CPUDispatcher

    module = importlib.import_module(module_name)
    found = {}
    for name, value in vars(module).items():
        if isinstance(value, _jit.LazyKernel):
            value = value.dispatcher()
        if isinstance(value, CPUDispatcher):
            found[name] = value
    return found


@needs_numba
@pytest.mark.parametrize("module_name", KERNEL_MODULES)
def test_every_kernel_has_a_writable_disk_cache(module_name):
    from numba.core.caching import FunctionCache

    kernels = _dispatchers(module_name)
    assert kernels, f"no compiled kernel found in {module_name}"
    for name, kernel in kernels.items():
        cache = kernel._cache  # numba's cache object: NullCache when cache=False
        assert isinstance(cache, FunctionCache), f"{module_name}.{name} is not cached"
        folder = Path(cache._cache_path)
        folder.mkdir(parents=True, exist_ok=True)
        assert os.access(folder, os.W_OK), f"cache folder of {name} is not writable: {folder}"


_PROBE = """
import json
import numpy as np
from hrt_gui.model import inverse
inverse._forward_backward(np.ones(8), 0.5)
stats = inverse._forward_backward.stats
print(json.dumps([sum(stats.cache_hits.values()), sum(stats.cache_misses.values())]))
"""


@needs_numba
def test_a_second_process_loads_the_kernel_from_the_cache(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "NUMBA_CACHE_DIR": str(tmp_path)}
    env.pop("HRT_DISABLE_JIT", None)

    def run() -> list[int]:
        done = subprocess.run(
            [sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env, check=True
        )
        return json.loads(done.stdout.splitlines()[-1])

    first_hits, first_misses = run()
    assert (first_hits, first_misses) == (0, 1)  # an empty cache folder: compiled once
    assert any(tmp_path.rglob("*.nbi"))
    assert run() == [1, 0]  # the second process compiled nothing
