"""The model-based method's re-fit to the last test (hrt_gui.learning.model_based.adaptation)."""

from __future__ import annotations

import dataclasses

import pytest

from hrt_gui.experiments.identified import identified_model
from hrt_gui.learning.model_based.iteration import model_based_iteration
from hrt_gui.learning.model_based.options import ModelBasedOptions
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


@pytest.mark.parametrize("velocity", [2.5, 5.0])
def test_a_moving_mass_twice_too_large_is_brought_back_by_the_last_test(velocity) -> None:
    # Near stall (100 kN) the nonlinear plant forecasts, and the inertia its force
    # decelerates is M. A model whose M is twice the datasheet's 23 kg (the virtual
    # machine's file: 21 kg moving mass) forecasts too shallow a dip at the hit; the
    # re-fit to the last test brings the mass back within 30 % of 23 kg and explains the
    # test at least 20 % better than the identified model did.
    model = identified_model(seed=0)
    heavy = dataclasses.replace(
        model, machine=dataclasses.replace(model.machine, M=2.0 * model.machine.M)
    )
    vm = VirtualMachine.default()
    drive = constant_drive(heavy, velocity, 0.075, 10_000.0)
    specimen = table1_specimen(100e3, slack_for_hit_time(vm, drive, 0.042))
    record = specimen_test(vm, drive, specimen, seed=1)
    details = model_based_iteration(heavy, drive, record, velocity, IterationSettings()).details
    assert details["plant"] == "nonlinear"
    mass = heavy.machine.M * details["adapted_mass_scale"]
    assert mass == pytest.approx(23.0, rel=0.3)
    assert details["adapt_misfit_used"] < 0.8 * details["adapt_misfit_identified"]


def test_the_mass_is_not_refitted_when_the_option_is_off() -> None:
    model = identified_model(seed=0)
    vm = VirtualMachine.default()
    drive = constant_drive(model, 5.0, 0.075, 10_000.0)
    specimen = table1_specimen(100e3, slack_for_hit_time(vm, drive, 0.042))
    record = specimen_test(vm, drive, specimen, seed=1)
    options = ModelBasedOptions(adapt_mass=False)
    result = model_based_iteration(model, drive, record, 5.0, IterationSettings(), options=options)
    assert result.details["adapted_mass_scale"] == 1.0


def test_hrt_iterate_names_the_refitted_mass(tmp_path, capsys) -> None:
    """The operator sees which plant forecast the next drive and what the update re-fitted
    to the last test: the same near-stall case as above, through ``hrt iterate``."""
    from hrt_gui.cli import main
    from hrt_gui.io.csv_records import drive_to_csv_text
    from hrt_gui.io.model_file import write_model
    from hrt_gui.io.records import write_record

    model = identified_model(seed=0)
    heavy = dataclasses.replace(
        model, machine=dataclasses.replace(model.machine, M=2.0 * model.machine.M)
    )
    vm = VirtualMachine.default()
    drive = constant_drive(heavy, 5.0, 0.075, 10_000.0)
    specimen = table1_specimen(100e3, slack_for_hit_time(vm, drive, 0.042))
    write_model(tmp_path / "model.json", heavy)
    (tmp_path / "drive.csv").write_text(drive_to_csv_text(drive))
    write_record(tmp_path / "record.csv", specimen_test(vm, drive, specimen, seed=1))
    argv = [
        "iterate", "--model", str(tmp_path / "model.json"), "--drive", str(tmp_path / "drive.csv"),
        "--record", str(tmp_path / "record.csv"), "--velocity", "5", "-o", str(tmp_path / "n.csv"),
    ]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("forecast plant"))
    assert "nonlinear, re-fitted to the last test: moving mass" in line
    assert f"(model {heavy.machine.M:.1f} kg)" in line
    refitted = float(line.split("moving mass ")[1].split(" kg")[0])
    assert refitted == pytest.approx(23.0, rel=0.3)
