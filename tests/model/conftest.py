"""Shared fixtures of the model tests: the datasheet machine and a plant model built from it."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.linear import actuator_omega2, actuator_zeta20, actuator_zeta21, calibration_gain
from hrt_gui.model.parameters import MachineParameters, load_reference_machine
from hrt_gui.model.plant_model import PlantModel


def physical_plant_model(machine: MachineParameters, c1: float = 0.5) -> PlantModel:
    """A plant model from the datasheet alone (eq. 13, 15), with a small deadband table."""
    gain = calibration_gain(machine)
    fs = machine.drive_full_scale
    drive = np.array([-fs, -0.2, 0.0, 0.2, fs])
    table = CalibrationTable(drive, gain * np.array([-fs, -0.1, 0.0, 0.1, fs]))
    return PlantModel(
        omega1=machine.omega1,
        zeta1=machine.zeta1,
        delay=machine.delay,
        omega2=actuator_omega2(machine),
        zeta20=max(actuator_zeta20(machine), 0.05),
        zeta21=actuator_zeta21(machine),
        c1=c1,
        calibration=table,
        machine=machine,
    )


@pytest.fixture(scope="session")
def machine() -> MachineParameters:
    """The operator's datasheet of the reference machine (hrt_gui/data/reference_machine.toml)."""
    return load_reference_machine()


@pytest.fixture(scope="session")
def plant_model(machine: MachineParameters) -> PlantModel:
    """Plant model built from the datasheet."""
    return physical_plant_model(machine)
