"""Shared fixtures of the virtual-machine tests."""

from __future__ import annotations

import pytest

from hrt_gui.machine import VirtualMachine
from hrt_gui.machine.truth import MachineTruth, default_truth_path


@pytest.fixture(scope="session")
def vm() -> VirtualMachine:
    """The default virtual machine (its calibration table is cached across tests)."""
    return VirtualMachine.default()


@pytest.fixture(scope="session")
def truth() -> MachineTruth:
    """The default machine's true parameters (the machine's own tests may read them)."""
    return MachineTruth.from_toml(default_truth_path())
