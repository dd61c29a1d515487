"""Kernel compilation switches: ahead-of-time dispatch, the numba cache folder, export names."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrt_gui import _jit

ROOT = Path(__file__).resolve().parents[1]


def _python_kernel(a, n, flag, x):
    return ("python", a.shape, n, flag, x)


def _dispatch_with_log():
    calls = []

    def compiled_first(*args):
        calls.append("first")
        return "first"

    def compiled_second(*args):
        calls.append("second")
        return "second"

    kernel = _jit.aot_dispatch(
        _python_kernel,
        [
            (compiled_first, ["f8[1,C]", "i8", "b1", "f8"]),
            (compiled_second, ["f8[2,A]", "i8", "b1", "f8"]),
        ],
    )
    return kernel, calls


def test_aot_dispatch_calls_the_compiled_form_whose_types_match():
    kernel, calls = _dispatch_with_log()
    assert kernel(np.zeros(4), 3, True, 0.5) == "first"
    assert kernel(np.zeros(4), np.int64(3), np.bool_(False), 2) == "first"  # int is a real
    assert kernel(np.zeros((4, 3))[:, ::2], 3, False, 0.5) == "second"  # layout A: any strides
    assert calls == ["first", "first", "second"]
    assert kernel.__name__ == "_python_kernel" and kernel.py_func is _python_kernel


@pytest.mark.parametrize(
    "args",
    [
        (np.zeros(4, dtype=np.int64), 3, True, 0.5),  # dtype
        (np.zeros(8)[::2], 3, True, 0.5),  # not C-contiguous
        (np.zeros(4), 3.0, True, 0.5),  # float where an int64 was compiled
        (np.zeros(4), 3, 1, 0.5),  # int where a bool was compiled
        (np.zeros((2, 2, 2)), 3, True, 0.5),  # ndim
        (np.zeros(4), 3, True),  # arity
    ],
)
def test_aot_dispatch_runs_python_for_arguments_it_was_not_compiled_for(args):
    kernel, calls = _dispatch_with_log()
    if len(args) == 3:
        with pytest.raises(TypeError):
            kernel(*args)
    else:
        assert kernel(*args)[0] == "python"
    assert calls == []


def test_aot_dispatch_never_hands_a_read_only_array_to_compiled_code():
    kernel, calls = _dispatch_with_log()
    frozen_array = np.zeros(4)
    frozen_array.flags.writeable = False
    assert kernel(frozen_array, 3, True, 0.5)[0] == "python"
    assert kernel(a=np.zeros(4), n=3, flag=True, x=0.5)[0] == "python"  # keywords
    assert calls == []


def test_numba_cache_is_per_user_on_each_platform(tmp_path):
    assert _jit.user_cache_dir("linux", {"XDG_CACHE_HOME": str(tmp_path)}) == (
        tmp_path / "hrt_gui" / "numba"
    )
    assert _jit.user_cache_dir("linux", {}) == Path.home() / ".cache" / "hrt_gui" / "numba"
    assert _jit.user_cache_dir("darwin", {}).parts[-4:] == ("Library", "Caches", "hrt_gui", "numba")
    assert _jit.user_cache_dir("win32", {"LOCALAPPDATA": str(tmp_path)}) == (
        tmp_path / "hrt_gui" / "numba"
    )


def test_export_names_are_distinct_identifiers():
    names = {
        _jit.export_name("hrt_gui.machine.plant", "integrate", 0),
        _jit.export_name("hrt_gui.machine.plant", "integrate", 1),
        _jit.export_name("hrt_gui.model.nonlinear", "rhs", 0),
    }
    assert len(names) == 3 and all(name.isidentifier() for name in names)


def test_signature_list_names_existing_kernels_with_supported_types():
    sys.path.insert(0, str(ROOT / "packaging"))
    try:
        import build_aot
    finally:
        sys.path.remove(str(ROOT / "packaging"))
    table = json.loads((ROOT / "packaging" / "aot_signatures.json").read_text(encoding="utf-8"))
    assert table
    for key, sigs in table.items():
        module, _, attr = key.rpartition(".")
        kernel = getattr(__import__(module, fromlist=[attr]), attr)
        assert callable(kernel), key
        for specs in sigs:
            # Every spelling maps to a numba type and back to itself.
            assert [build_aot.type_spec(build_aot.numba_type(s)) for s in specs] == specs, key


def test_a_frozen_style_run_takes_kernels_from_the_aot_module(tmp_path):
    # A stand-in extension: the wiring of njit is what is tested, not numba.pycc.
    package = tmp_path / "hrt_gui"
    package.mkdir()
    name = _jit.export_name("hrt_gui.model.nonlinear", "signed_root", 0)
    (package / "_aot_kernels.py").write_text(f"def {name}(x):\n    return 42.0\n")
    (package / "_aot_kernels.json").write_text(
        json.dumps({"kernels": {"hrt_gui.model.nonlinear.signed_root": [[name, ["f8"]]]}})
    )
    code = (
        "import sys, hrt_gui\n"
        f"hrt_gui.__path__.append({str(package)!r})\n"
        "from hrt_gui import _jit\n"
        "from hrt_gui.model.nonlinear import signed_root\n"
        "from hrt_gui.gui import overlay_kernels as compiled\n"
        "from hrt_gui.model.nonlinear import orifice_roots\n"
        "print(signed_root(4.0), compiled.AVAILABLE, type(orifice_roots).__name__)\n"
    )
    env = {**os.environ, "HRT_AOT": "1", "PYTHONPATH": str(ROOT)}
    env.pop("HRT_DISABLE_JIT", None)
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    value, available, other = out.stdout.split()
    assert float(value) == 42.0
    # The compiled paths are on; a kernel missing from the manifest runs as Python.
    assert available == "True" and other == "function"


@pytest.mark.skipif(
    not os.environ.get("HRT_AOT_DIR"),
    reason="needs the output of packaging/build_aot.py in HRT_AOT_DIR (run on demand)",
)
def test_aot_kernels_give_the_numba_results():
    # The same simulation of the virtual machine and of the identified-model plant loop,
    # once with the AOT extension (numba not imported) and once with numba's JIT.
    code = (
        "import sys, hrt_gui\n"
        "hrt_gui.__path__.append(sys.argv[1])\n"
        "import numpy as np\n"
        "from hrt_gui.machine import VirtualMachine, plant\n"
        "from hrt_gui.record import DriveSignal\n"
        "assert hasattr(plant.integrate, '__wrapped__'), 'not the AOT kernel'\n"
        "sim = VirtualMachine.default().simulate(DriveSignal.uniform(np.full(401, 2.0), 1e4))\n"
        "assert sys.modules['numba'] is None\n"
        "print(repr(float(sim.channels['velocity_m_s'][-1])))\n"
    )
    env = {**os.environ, "HRT_AOT": "1", "PYTHONPATH": str(ROOT)}
    env.pop("HRT_DISABLE_JIT", None)
    blocker = "import sys; sys.modules['numba'] = None\n"
    out = subprocess.run(
        [sys.executable, "-c", blocker + code, os.environ["HRT_AOT_DIR"]],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    from hrt_gui.machine import VirtualMachine
    from hrt_gui.record import DriveSignal

    jit = VirtualMachine.default().simulate(DriveSignal.uniform(np.full(401, 2.0), 1e4))
    assert float(out.stdout) == pytest.approx(jit.channels["velocity_m_s"][-1], rel=1e-12)
