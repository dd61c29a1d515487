"""Architecture rules: the core without Qt, the layers, and no import cycle.

Layers, top to bottom (``docs/architecture.md``): ``gui``, ``cli`` → ``experiments`` →
``learning`` → ``identification`` → ``model``, ``signals``, ``io``; the shared top-level
modules (``record``, ``errors``, ``tasks``, ``_jit``, ``_lazy``, ``validation``) below everything;
``machine`` (the virtual machine) used only by ``experiments``, ``cli`` and ``gui``. Every
import counts:
module level, function level and ``TYPE_CHECKING`` blocks alike, because each is a
dependency a reader has to follow.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

import hrt_gui

PACKAGE = Path(hrt_gui.__file__).resolve().parent
QT_MODULES = ("PySide6", "pyqtgraph", "shiboken6", "PyQt5", "PyQt6", "PySide2", "qtpy")

SHARED = frozenset({"shared"})
BASE = frozenset({"model", "signals", "io"})
#: Layer → the layers its modules may import (besides their own).
ALLOWED: dict[str, frozenset[str]] = {
    "shared": frozenset(),
    "model": SHARED | BASE,
    "signals": SHARED | BASE,
    "io": SHARED | BASE,
    "machine": SHARED | BASE,
    "identification": SHARED | BASE,
    "learning": SHARED | BASE | {"identification"},
    "experiments": SHARED | BASE | {"identification", "learning", "machine"},
    # Reports of measured shots: built from records and models, used by the front ends.
    "report": SHARED | BASE,
    "cli": SHARED | BASE | {"identification", "learning", "machine", "experiments", "report"},
    "gui": SHARED | BASE | {"identification", "learning", "machine", "experiments", "report"},
}
#: Top-level modules and the layer they belong to.
TOP_LEVEL = {
    "__init__": "shared",
    "record": "shared",
    "errors": "shared",
    "tasks": "shared",
    "_jit": "shared",
    "_lazy": "shared",
    # Plausibility limits of numbers read from files and arguments: used by every reader.
    "validation": "shared",
    # Operator datasheets of the shipped machines: machine descriptions, as in model/.
    "datasheets": "model",
    "__main__": "cli",
}


def _imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def package_modules(root: Path) -> dict[str, Path]:
    """Dotted module name → file, for the package in folder ``root``."""
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = (root.name, *path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def import_edges(modules: dict[str, Path]) -> Iterator[tuple[str, str, int]]:
    """(importer, imported, line) for every import of one module of ``modules`` by another.

    ``from a import b`` is an import of ``a.b`` when that is a module, else of ``a``;
    relative imports are resolved; imports anywhere in the file count.
    """
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        package = name if _is_package(path) else name.rpartition(".")[0]
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")
                    base = base[: len(base) - (node.level - 1)]
                    source = ".".join([*base, *([node.module] if node.module else [])])
                else:
                    source = node.module or ""
                for alias in node.names:
                    child = f"{source}.{alias.name}"
                    targets.append(child if child in modules else source)
            for target in targets:
                # `import a.b.c` depends on the deepest module of the package that exists.
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    yield name, target, node.lineno


def layer_of(module: str) -> str:
    """The layer of a dotted module name of the package."""
    parts = module.split(".")
    if len(parts) == 1:
        return "shared"
    return TOP_LEVEL.get(parts[1], parts[1])


def layer_violations(modules: dict[str, Path]) -> list[str]:
    """Imports that go up or sideways against :data:`ALLOWED`."""
    bad = []
    for importer, imported, line in import_edges(modules):
        source, target = layer_of(importer), layer_of(imported)
        if source == target:
            continue
        if source not in ALLOWED or target not in ALLOWED[source]:
            bad.append(f"{importer}:{line} imports {imported} ({source} -> {target})")
    return sorted(bad)


def import_cycles(modules: dict[str, Path]) -> list[list[str]]:
    """Groups of modules that import each other, directly or round a loop (Tarjan)."""
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for importer, imported, _ in import_edges(modules):
        graph[importer].add(imported)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    counter = 0

    def visit(start: str) -> None:
        nonlocal counter
        # Iterative depth-first search: the package is deep enough to matter for recursion.
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                group = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    group.append(member)
                    if member == node:
                        break
                if len(group) > 1:
                    cycles.append(sorted(group))

    for module in sorted(graph):
        if module not in index:
            visit(module)
    return sorted(cycles)


def test_no_qt_import_outside_gui_package() -> None:
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        relative = path.relative_to(PACKAGE)
        if relative.parts[0] == "gui":
            continue
        bad = _imported_modules(path) & set(QT_MODULES)
        if bad:
            offenders.append(f"{relative}: {sorted(bad)}")
    assert offenders == []


def test_core_import_does_not_load_qt() -> None:
    # Importing every core module in a fresh interpreter must not pull Qt in indirectly.
    modules = sorted(
        ".".join(("hrt_gui", *p.relative_to(PACKAGE).with_suffix("").parts))
        for p in PACKAGE.rglob("*.py")
        if p.relative_to(PACKAGE).parts[0] != "gui" and p.name != "__main__.py"
    )
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}:\n"
        "    importlib.import_module(m.removesuffix('.__init__'))\n"
        f"loaded = [m for m in sys.modules if m.split('.')[0] in {QT_MODULES!r}]\n"
        "print(','.join(loaded))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == ""


def test_checker_detects_a_qt_import(tmp_path: Path) -> None:
    # The rule above must be able to fail: a file importing PySide6 is caught.
    sample = tmp_path / "bad.py"
    sample.write_text("from PySide6 import QtCore\nimport numpy\n")
    assert _imported_modules(sample) & set(QT_MODULES) == {"PySide6"}


def test_every_package_has_a_layer() -> None:
    layers = {layer_of(m) for m in package_modules(PACKAGE)}
    assert layers <= set(ALLOWED), sorted(layers - set(ALLOWED))


def test_imports_follow_the_layers() -> None:
    assert layer_violations(package_modules(PACKAGE)) == []


def test_no_import_cycle_between_modules() -> None:
    assert import_cycles(package_modules(PACKAGE)) == []


def _write_package(root: Path, files: dict[str, str]) -> dict[str, Path]:
    for relative, text in files.items():
        path = root / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return package_modules(root)


@pytest.fixture
def synthetic(tmp_path: Path) -> dict[str, str]:
    """A small package shaped like hrt_gui whose imports follow the rules."""
    return {
        "__init__.py": "",
        "errors.py": "",
        "model/__init__.py": "",
        "model/core.py": "from hrt_gui import errors\n",
        "learning/__init__.py": "",
        "learning/settings.py": "from hrt_gui.model.core import x\n",
        "learning/methods.py": "from . import settings\nfrom .settings import y\n",
        "experiments/__init__.py": "",
        "experiments/table1.py": (
            "def run():\n    from hrt_gui.learning.methods import iterate\n"
            "    from hrt_gui.machine import vm\n"
        ),
        "machine/__init__.py": "from hrt_gui.model import core\nvm = 1\n",
    }


def test_checker_accepts_the_synthetic_package(tmp_path: Path, synthetic) -> None:
    modules = _write_package(tmp_path / "hrt_gui", synthetic)
    assert layer_violations(modules) == [] and import_cycles(modules) == []


def test_checker_catches_a_back_edge(tmp_path: Path, synthetic) -> None:
    # learning imports the experiments above it, inside a function: still a back-edge.
    synthetic["learning/settings.py"] += "def f():\n    from hrt_gui.experiments import table1\n"
    synthetic["identification/__init__.py"] = ""
    synthetic["identification/fit.py"] = "from hrt_gui.machine import vm\n"
    modules = _write_package(tmp_path / "hrt_gui", synthetic)
    assert layer_violations(modules) == [
        "hrt_gui.identification.fit:1 imports hrt_gui.machine (identification -> machine)",
        "hrt_gui.learning.settings:3 imports hrt_gui.experiments.table1 (learning -> experiments)",
    ]


def test_checker_catches_a_cycle(tmp_path: Path, synthetic) -> None:
    # settings -> methods (behind TYPE_CHECKING, relative) closes methods -> settings.
    synthetic["learning/settings.py"] += (
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .methods import z\n"
    )
    modules = _write_package(tmp_path / "hrt_gui", synthetic)
    assert layer_violations(modules) == []
    assert import_cycles(modules) == [["hrt_gui.learning.methods", "hrt_gui.learning.settings"]]
