"""The simulator's truth stays inside hrt_gui.machine .

Identification and learning only ever see records and the operator's datasheet. They may
*run* the virtual machine through its public API (``VirtualMachine.run``, the procedures,
which return records, like a real controller), but nothing outside ``hrt_gui/machine/``
may import the modules that hold the true parameters or the noise-free states, name the
truth file, or reach into ``VirtualMachine._truth`` / ``VirtualMachine.simulate`` (the
true states). This test scans every module of the package for that.
"""

from __future__ import annotations

import ast
from pathlib import Path

import hrt_gui

PACKAGE = Path(hrt_gui.__file__).resolve().parent
#: Modules of hrt_gui.machine that carry the true parameters or the true states.
PRIVATE = ("hrt_gui.machine.truth", "hrt_gui.machine.plant")
#: Attributes of the virtual machine that expose the truth (parameters, noise-free states).
PRIVATE_ATTRIBUTES = {
    "_truth",
    "simulate",
    "pack_machine",
    "default_truth_path",
    # the true hit/break instants of a simulated test (for detector tests only)
    "run_with_truth",
    "specimen_events",
}
ALLOWED = {Path("cli/simulate_cmd.py")}
TRUTH_FILE = "virtual_machine.toml"
#: Every shipped truth file (the machine family, hrt_gui.machine.family).
TRUTH_FILES = tuple(sorted(p.name for p in (PACKAGE / "machine" / "data").glob("*.toml")))


def offences(path: Path) -> list[str]:
    """Imports of the machine's internals and mentions of the truth file in ``path``."""
    text = path.read_text(encoding="utf-8")
    found = []
    for name in TRUTH_FILES:
        if name in text:
            found.append(f"mentions {name}")
    for node in ast.walk(ast.parse(text, filename=str(path))):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        for name in names:
            if name.startswith(PRIVATE) or name.rsplit(".", 1)[-1] in PRIVATE_ATTRIBUTES:
                found.append(f"imports {name}")
        if isinstance(node, ast.Attribute) and node.attr in PRIVATE_ATTRIBUTES:
            found.append(f"uses .{node.attr}")
    return found


def test_no_module_outside_the_machine_reads_the_truth() -> None:
    bad = {}
    for path in PACKAGE.rglob("*.py"):
        relative = path.relative_to(PACKAGE)
        if relative.parts[0] == "machine" or relative in ALLOWED:
            continue
        if found := offences(path):
            bad[str(relative)] = found
    assert bad == {}


def test_the_scanner_catches_offences(tmp_path: Path) -> None:
    sample = tmp_path / "leak.py"
    sample.write_text(
        "from hrt_gui.machine.truth import MachineTruth\n"
        "import hrt_gui.machine.plant\n"
        "PATH = 'data/virtual_machine.toml'\n"
        "OTHER = 'data/figure2_machine.toml'\n"
        "def f(vm):\n"
        "    return vm._truth.M, vm.simulate(None)\n"
    )
    found = offences(sample)
    assert "imports hrt_gui.machine.truth" in found
    assert "imports hrt_gui.machine.plant" in found
    assert f"mentions {TRUTH_FILE}" in found
    assert "mentions figure2_machine.toml" in found
    assert "uses ._truth" in found and "uses .simulate" in found
    clean = tmp_path / "clean.py"
    clean.write_text(
        "from hrt_gui.machine import VirtualMachine\n"
        "from hrt_gui.machine.procedures import specimen_test\n"
        "record = VirtualMachine.default().run(None)\n"
    )
    assert offences(clean) == []
