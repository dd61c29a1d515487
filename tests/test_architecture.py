"""Architecture rules that keep the core usable without Qt."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import hrt_gui

PACKAGE = Path(hrt_gui.__file__).resolve().parent
QT_MODULES = ("PySide6", "pyqtgraph", "shiboken6", "PyQt5", "PyQt6", "PySide2", "qtpy")


def _imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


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
