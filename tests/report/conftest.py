"""The two-shot project every report test renders."""

from __future__ import annotations

from pathlib import Path

import pytest

from hrt_gui.io.model_file import read_model
from hrt_gui.io.project import IterationEntry, Project
from hrt_gui.learning import constant_drive, iterate
from hrt_gui.machine import VirtualMachine, table1_specimen

DEMO_MODEL = Path(__file__).resolve().parents[2] / "hrt_gui" / "data" / "demo_model.json"
TARGET_M_S = 5.0


@pytest.fixture(scope="module")
def project() -> Project:
    """Two shots on the virtual machine: the constant drive and one linear iteration."""
    model = read_model(DEMO_MODEL)
    vm = VirtualMachine.default()
    specimen = table1_specimen(50e3)
    drive0 = constant_drive(model, TARGET_M_S, 0.075, 10_000.0)
    record0 = vm.run(drive0, specimen, seed=0)
    result = iterate("linear", model, drive0, record0, TARGET_M_S)
    record1 = vm.run(result.drive, specimen, seed=1)
    settings = {"target_velocity_m_s": TARGET_M_S}
    return Project(
        machine=model.machine,
        model=model,
        iterations=[
            IterationEntry(0, drive0, record0, {"method": "initial", **settings}),
            IterationEntry(1, result.drive, record1, {"method": "linear", **settings}),
        ],
    )
