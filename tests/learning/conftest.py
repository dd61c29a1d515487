"""Shared fixtures of the learning tests."""

from __future__ import annotations

import pytest

from hrt_gui.machine import procedures
from hrt_gui.machine.virtual_machine import VirtualMachine
from hrt_gui.model.plant_model import PlantModel
from tests.learning.helpers import SHOT_VELOCITY_M_S, make_model


@pytest.fixture(scope="module")
def model() -> PlantModel:
    """The plausible identified model of :func:`tests.learning.helpers.make_model`, c₁ = 0.7."""
    return make_model(c1=0.7)


@pytest.fixture(scope="module")
def constant_drive_shot():
    """``(drive, record)``: the virtual machine's constant-drive test at 5 m/s, 50 kN."""
    vm = VirtualMachine.default()
    drive = vm.constant_drive(SHOT_VELOCITY_M_S, procedures.DEFAULT_SPECIMEN_DURATION_S, 10_000.0)
    return drive, procedures.initial_specimen_test(vm, SHOT_VELOCITY_M_S, 50e3)
