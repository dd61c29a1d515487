"""numba is imported on a kernel's first call, not when a module defining kernels is imported.

Each check runs in a fresh interpreter (its own ``sys.modules`` and numba cache folder), so
it does not depend on what this test process has imported or compiled already.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hrt_gui import _jit

REPO_ROOT = Path(__file__).resolve().parent.parent

needs_numba = pytest.mark.skipif(not _jit.HAVE_NUMBA, reason="numba not available")


def _run(code: str, tmp_path: Path) -> object:
    """The JSON that ``code`` prints last, run in a fresh interpreter."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join((str(REPO_ROOT), str(tmp_path))),
        "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache"),
    }
    env.pop("HRT_DISABLE_JIT", None)
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return json.loads(done.stdout.splitlines()[-1])


@needs_numba
def test_importing_the_kernel_modules_imports_no_numba_until_a_kernel_runs(tmp_path):
    imported, after_call, rebound = _run(
        """
        import json, sys
        import numpy as np
        from hrt_gui.model import calibration, inverse, nonlinear, nonlinear_inverse
        from hrt_gui.machine import plant
        imported = "numba" in sys.modules
        y = inverse._forward_backward(np.ones(8), 0.5)
        from numba.core.registry import CPUDispatcher
        rebound = isinstance(vars(inverse)["_forward_backward"], CPUDispatcher)
        print(json.dumps([imported, "numba" in sys.modules, rebound]))
        """,
        tmp_path,
    )
    assert imported is False
    assert after_call is True
    # Tools that look for numba's dispatchers in the module (packaging/build_aot.py) find it.
    assert rebound is True


@needs_numba
def test_a_kernel_calling_other_kernels_compiles_and_matches_python(tmp_path):
    (tmp_path / "lazy_inner.py").write_text(
        textwrap.dedent(
            """
            from hrt_gui._jit import njit

            @njit
            def square(x):
                return x * x
            """
        )
    )
    (tmp_path / "lazy_outer.py").write_text(
        textwrap.dedent(
            """
            import numpy as np
            from hrt_gui._jit import njit
            from lazy_inner import square

            @njit
            def twice(x):
                return 2.0 * x

            @njit
            def total(values):
                s = 0.0
                for v in values:
                    s += twice(square(v))  # one kernel of this module, one imported
                return s
            """
        )
    )
    compiled, python, kind = _run(
        """
        import json
        import numpy as np
        import lazy_outer
        values = np.arange(5.0)
        compiled = lazy_outer.total(values)
        python = lazy_outer.total.py_func(values)
        print(json.dumps([compiled, python, type(lazy_outer.total).__name__]))
        """,
        tmp_path,
    )
    # 2 * (0 + 1 + 4 + 9 + 16) = 60, by hand.
    assert compiled == 60.0
    assert python == 60.0
    assert kind == "CPUDispatcher"


@needs_numba
def test_a_lazy_kernel_passes_numba_attributes_through(tmp_path):
    stats = _run(
        """
        import json
        import numpy as np
        from hrt_gui._jit import LazyKernel
        from hrt_gui.model import inverse
        kernel = inverse._forward_backward
        assert isinstance(kernel, LazyKernel)
        before = repr(kernel)
        kernel(np.ones(8), 0.5)
        after = repr(kernel)
        stats = kernel.stats
        print(json.dumps([before, after, len(kernel.signatures),
                          sum(stats.cache_misses.values()) + sum(stats.cache_hits.values())]))
        """,
        tmp_path,
    )
    before, after, signatures, loads = stats
    assert "not built yet" in before and "(built)" in after
    assert signatures == 1
    assert loads == 1  # compiled (empty cache folder) or loaded, once


def test_without_numba_the_kernel_is_the_python_function(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "HRT_DISABLE_JIT": "1"}
    code = (
        "import json, sys\n"
        "from hrt_gui import _jit\n"
        "from hrt_gui.model import inverse\n"
        "print(json.dumps([_jit.HAVE_NUMBA, type(inverse._forward_backward).__name__,"
        " 'numba' in sys.modules]))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert json.loads(done.stdout.splitlines()[-1]) == [False, "function", False]


@needs_numba
def test_threads_calling_a_kernel_first_together_share_one_dispatcher(tmp_path):
    same, results_equal = _run(
        """
        import json, threading
        import numpy as np
        from hrt_gui.model import inverse
        kernel = inverse._forward_backward
        reference = np.ones(16)
        kernel.py_func(reference, 0.5)  # the Python function: the expected result
        barrier = threading.Barrier(4)
        outputs = [np.ones(16) for _ in range(4)]

        def call(x):
            barrier.wait()
            kernel(x, 0.5)

        threads = [threading.Thread(target=call, args=(x,)) for x in outputs]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        same = kernel.dispatcher() is vars(inverse)["_forward_backward"]
        print(json.dumps([same, all(np.allclose(x, reference) for x in outputs)]))
        """,
        tmp_path,
    )
    assert same is True
    assert results_equal is True
