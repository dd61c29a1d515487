"""Compile the numba kernels ahead of time into one extension module for the bundle.

Every kernel is decorated through :func:`hrt_gui._jit.njit`. This script compiles each of
them with ``numba.pycc`` for the argument types listed in ``packaging/aot_signatures.json``
into ``hrt_gui/_aot_kernels`` plus the manifest ``_aot_kernels.json`` that
:func:`hrt_gui._jit.njit` reads in a frozen application, so the bundle needs neither numba
nor llvmlite::

    python packaging/build_aot.py --out build/aot
    python packaging/build_aot.py --collect tests/model tests/learning tests/signals tests/machine

``--collect`` runs pytest on the given paths (and, with ``--demo``, the demo screenshot) and
rewrites the signature list with every argument-type combination numba compiled, so a kernel
whose arguments change is recompiled with the right types. Arguments of other types than the
listed ones still work in the bundle: they run the Python function.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIGNATURES = ROOT / "packaging" / "aot_signatures.json"
_CODES = {"float64": "f8", "int64": "i8", "bool": "b1"}


def type_spec(numba_type: object) -> str | None:
    """The manifest spelling of a numba argument type, or None when it is not supported."""
    from numba.core import types

    if isinstance(numba_type, types.Array):
        code = _CODES.get(str(numba_type.dtype))
        if code is None or numba_type.layout not in "CA" or not numba_type.mutable:
            return None
        if not numba_type.aligned:
            return None
        return f"{code}[{numba_type.ndim},{numba_type.layout}]"
    return _CODES.get(str(numba_type))


def numba_type(spec: str) -> object:
    """The numba type of a manifest spelling (inverse of :func:`type_spec`)."""
    from numba.core import types

    scalars = {"f8": types.float64, "i8": types.int64, "b1": types.boolean}
    if spec in scalars:
        return scalars[spec]
    code, rest = spec.split("[", 1)
    ndim, layout = rest.rstrip("]").split(",")
    return types.Array(scalars[code], int(ndim), layout)


def kernels() -> dict[str, object]:
    """Every numba dispatcher defined in an imported ``hrt_gui`` module, by full name."""
    from numba.core.dispatcher import Dispatcher

    found = {}
    for name, module in list(sys.modules.items()):
        if not name.startswith("hrt_gui") or module is None:
            continue
        for attr, value in vars(module).items():
            if isinstance(value, Dispatcher) and value.py_func.__module__ == name:
                found[f"{name}.{attr}"] = value
    return found


def current_signatures() -> dict[str, list[list[str]]]:
    """The argument types numba compiled so far in this process, as manifest spellings."""
    table: dict[str, list[list[str]]] = {}
    for key, dispatcher in sorted(kernels().items()):
        for args in dispatcher.signatures:
            specs = [type_spec(t) for t in args]
            if None in specs:
                print(f"skipped {key}{args}: argument type without an AOT form", file=sys.stderr)
                continue
            table.setdefault(key, [])
            if specs not in table[key]:
                table[key].append(specs)  # type: ignore[arg-type]
    return table


def collect(pytest_args: Sequence[str], demo: bool) -> int:
    """Run pytest (and the demo) and merge the kernels' argument types into SIGNATURES."""
    import pytest

    table: dict[str, list[list[str]]] = {}

    class Recorder:
        def pytest_sessionfinish(self, session: object, exitstatus: int) -> None:
            table.update(current_signatures())

    status = pytest.main(["-q", "-p", "no:cacheprovider", *pytest_args], plugins=[Recorder()])
    if demo:
        import os

        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
        from hrt_gui.gui.app import main

        main(["--demo", "--screenshot", str(ROOT / "build" / "aot-demo.png")])
        for key, sigs in current_signatures().items():
            table.setdefault(key, [])
            table[key] += [s for s in sigs if s not in table[key]]
    SIGNATURES.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"{SIGNATURES}: {sum(map(len, table.values()))} signatures of {len(table)} kernels")
    return int(status)


def build(out: Path, signatures: Path) -> int:
    """Compile the listed signatures into ``out/_aot_kernels*.so`` and its manifest."""
    import numba
    from numba.pycc import CC

    from hrt_gui._jit import export_name

    wanted = json.loads(signatures.read_text(encoding="utf-8"))
    cc = CC("_aot_kernels")
    out.mkdir(parents=True, exist_ok=True)
    cc.output_dir = str(out)
    manifest: dict[str, list[list[object]]] = {}
    for key, sigs in sorted(wanted.items()):
        module_name, _, attr = key.rpartition(".")
        dispatcher = getattr(importlib.import_module(module_name), attr)
        for index, specs in enumerate(sigs):
            args = tuple(numba_type(s) for s in specs)
            dispatcher.compile(args)  # the return type comes from numba's own typing
            signature = dispatcher.overloads[args].signature
            name = export_name(module_name, attr, index)
            cc.export(name, signature)(dispatcher.py_func)
            manifest.setdefault(key, []).append([name, specs])
    started = time.perf_counter()
    cc.compile()
    (out / "_aot_kernels.json").write_text(
        json.dumps({"numba": numba.__version__, "kernels": manifest}, indent=1) + "\n",
        encoding="utf-8",
    )
    count = sum(map(len, manifest.values()))
    print(
        f"{out}: {count} signatures of {len(manifest)} kernels in "
        f"{time.perf_counter() - started:.0f} s"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Command line of the AOT build step."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "aot", help="output folder")
    parser.add_argument("--signatures", type=Path, default=SIGNATURES, help="signature list")
    parser.add_argument(
        "--collect",
        nargs="*",
        metavar="PYTEST_ARG",
        help="rewrite the signature list from a pytest run",
    )
    parser.add_argument("--demo", action="store_true", help="with --collect: also run the demo")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    if args.collect is not None:
        return collect(args.collect, args.demo)
    if not args.signatures.is_file():
        print(f"error: {args.signatures}: no signature list (run with --collect)", file=sys.stderr)
        return 2
    return build(args.out, args.signatures)


if __name__ == "__main__":
    sys.exit(main())
