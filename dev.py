"""One-command bootstrap: ``python3 dev.py demo`` or ``python3 dev.py test``.

Creates ``.venv`` beside this file on first use, installs the package with its test
extras into it, then launches the demo application or runs the whole test suite
(``test`` lints with ruff first, then runs pytest).
Needs nothing but Python 3.11+ (and, for the GUI on Linux, the usual X/EGL libraries,
which ``.ci/run`` installs on a bare machine).
"""

from __future__ import annotations

import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PYTHON = BIN / ("python.exe" if os.name == "nt" else "python")
STAMP = VENV / ".hrt_installed"


def ensure_environment() -> None:
    """Create the virtual environment and install the project when it is missing or stale."""
    if not PYTHON.exists():
        print(f"creating {VENV}", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    pyproject = ROOT / "pyproject.toml"
    if not STAMP.exists() or STAMP.stat().st_mtime < pyproject.stat().st_mtime:
        subprocess.check_call([str(PYTHON), "-m", "pip", "install", "-q", "--upgrade", "pip"])
        subprocess.check_call([str(PYTHON), "-m", "pip", "install", "-q", "-e", f"{ROOT}[test]"])
        STAMP.write_text("ok\n")


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in {"demo", "test", "bench"}:
        print("usage: python3 dev.py demo|test|bench [extra arguments]", file=sys.stderr)
        return 2
    ensure_environment()
    command, extra = argv[0], argv[1:]
    if command == "demo":
        return subprocess.call([str(BIN / "hrt-gui"), "--demo", *extra])
    if command == "bench":
        return subprocess.call([str(PYTHON), "-m", "benchmarks", *extra], cwd=ROOT)
    # Lint first (pinned ruff from the test extras): the code must stay ruff-clean.
    targets = ["hrt_gui", "tests", "benchmarks", "dev.py"]
    ruff = str(BIN / "ruff")
    for check in (["check", *targets], ["format", "--check", "-q", *targets]):
        if subprocess.call([ruff, *check], cwd=ROOT) != 0:
            return 1
    return subprocess.call([str(PYTHON), "-m", "pytest", "-q", *extra], cwd=ROOT)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
