"""The model-based method's re-fit to the last test (hrt_gui.learning.model_based.adaptation)."""

from __future__ import annotations

import pytest

from hrt_gui.experiments.identified import identified_model
from hrt_gui.learning.model_based.iteration import model_based_iteration
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.learning.settings import IterationSettings
from hrt_gui.machine import VirtualMachine
from hrt_gui.machine.procedures import slack_for_hit_time, specimen_test, table1_specimen


@pytest.mark.parametrize(("velocity", "force"), [(2.5, 50e3), (5.0, 50e3)])
def test_no_spool_rate_limit_is_read_from_a_constant_drive(velocity, force) -> None:
    # A constant drive commands no spool motion inside the window, so the test cannot
    # show a rate limit. Before the candidates were restricted to rates the drive asked
    # for, the misfit of the run-up picked 30 /s and 45 /s here (the virtual machine's
    # valve does 150 /s), and the check before the shot warned about a limit no test had
    # shown. The identified model's own limit (from the calibration run-ups) stays.
    model = identified_model(seed=0)
    assert 100.0 < model.spool_rate_per_s < 250.0
    vm = VirtualMachine.default()
    drive = constant_drive(model, velocity, 0.075, 10_000.0)
    specimen = table1_specimen(force, slack_for_hit_time(vm, drive, 0.042))
    record = specimen_test(vm, drive, specimen, seed=1)
    result = model_based_iteration(model, drive, record, velocity, IterationSettings())
    assert result.details["adapted_spool_rate_per_s"] == model.spool_rate_per_s


@pytest.mark.parametrize(("force", "plant"), [(100e3, "nonlinear"), (50e3, None)])
def test_near_stall_the_nonlinear_plant_forecasts(force, plant) -> None:
    # Above half the stall force A (Ps - Pr) (100 kN: 0.67 of 148 kN on the datasheet)
    # "auto" takes the nonlinear plant; at 50 kN (0.34) it keeps the fitted choice.
    model = identified_model(seed=0)
    vm = VirtualMachine.default()
    drive = constant_drive(model, 2.5, 0.075, 10_000.0)
    specimen = table1_specimen(force, slack_for_hit_time(vm, drive, 0.042))
    record = specimen_test(vm, drive, specimen, seed=1)
    result = model_based_iteration(model, drive, record, 2.5, IterationSettings())
    ratio = force / (model.machine.area * model.machine.pressure_drop)
    assert result.details["load_ratio"] == pytest.approx(ratio, rel=0.05)
    if plant is not None:
        assert result.details["plant"] == plant
    else:
        assert result.details["load_ratio"] < 0.5
