"""Test configuration shared by the whole suite."""

from __future__ import annotations

import os
from pathlib import Path

# Qt must use the offscreen platform before any QApplication exists (headless CI).
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
# Beside the checkout; a git worktree under <checkout's parent>/wt/ finds it one level up.
SHARED = next(
    (p for p in (REPO_ROOT.parent / "shared", REPO_ROOT.parent.parent / "shared") if p.is_dir()),
    REPO_ROOT.parent / "shared",
)


@pytest.fixture
def shared_reference() -> Path:
    """The workplace's shared reference data; tests that need it skip when it is absent."""
    path = SHARED / "reference"
    if not path.is_dir():
        pytest.skip("shared/reference is not present beside the checkout")
    return path
