"""Fixtures of the file-layer tests."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, Record


def make_record(n: int = 400, rate_Hz: float = 1e4, velocity: bool = True) -> Record:
    """A smooth synthetic record with all channels (values of a plausible test)."""
    t = np.arange(n) / rate_Hz
    drive = 2.0 + 0.5 * np.sin(2 * np.pi * 50 * t)
    position = 0.01 + 4.0 * t
    force = 5e4 * np.exp(-(((t - t[n // 2]) / (10 / rate_Hz)) ** 2))
    return Record(
        t,
        drive,
        position,
        force,
        velocity_m_s=np.full(n, 4.0) if velocity else None,
        metadata={"machine": "virtual", "seed": "7"},
        source="synthetic",
    )


def make_drive(n: int = 3001, rate_Hz: float = 1e4, peak_V: float = 3.0) -> DriveSignal:
    """A drive with a ramp and a sine, within ±peak_V."""
    t = np.arange(n) / rate_Hz
    return DriveSignal(t, peak_V * np.sin(2 * np.pi * 20 * t) * np.minimum(1, t * 50), {"k": "v"})


def make_model() -> PlantModel:
    """A plausible plant model on the reference machine description."""
    return PlantModel(
        omega1=2 * np.pi * 120,
        zeta1=0.7,
        delay=0.0025,
        omega2=2 * np.pi * 90,
        zeta20=0.2,
        zeta21=0.01,
        c1=0.8,
        calibration=CalibrationTable.linear(1.6, 10.0),
        machine=load_reference_machine(),
        c1_by_velocity={2.5: 0.7, 5.0: 0.9},
        fits={"shut_valve": {"fit_percent": 91.5}},
        provenance={"records": ["cal 1"]},
    )


@pytest.fixture
def rpc3_reference(shared_reference):
    """Folder of the real RPC III files (skips when the shared folder is absent)."""
    path = shared_reference / "rpc3"
    if not (path / "test1.rsp").is_file():
        pytest.skip("RPC III reference files are absent")
    return path
