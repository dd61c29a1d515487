"""The model-based forecast with the model error read by elongation, on a development case.

``hrt bench machines`` development machine "table1", case "90%-long" (strong specimen,
long elongation), the first iteration from the initial constant drive, no scatter.
The initial run breaks 10–17 ms later than a run at the target would, so the model error
read at the same instant lands on another part of the next test.

Reference (this fixture with the identified model, sensor-noise seed 0, 2026-12-17, the
default weights of ``ModelBasedOptions``: the test 25, the motion after the break 0.05):
read by time, the forecast e_max hit → break (``forecast_e_max_test_m_s``) is 8 % of the
initial run and the shot measures 61 % (53 points too optimistic); read by elongation,
the forecast is 40 % and the shot 43 %. (With the weights before, 5 and 1: 39 % against
88 %, and 77 % against 75 %.) Asserted: by elongation the forecast is within 15 points of
the shot; by time it is at least 30 points too optimistic (the diagnosis the option
answers).
"""

from __future__ import annotations

import pytest

from hrt_gui.experiments.family_bench import CaseTask, MachinesConfig, measure
from hrt_gui.experiments.identified import family_identified_model
from hrt_gui.learning.methods import ModelBasedMethod
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.machine import family
from hrt_gui.machine.procedures import slack_for_hit_time, specimen_test

MACHINE, CASE = "table1", "90%-long"


@pytest.fixture(scope="module")
def first_iteration() -> dict[str, tuple[float, float]]:
    """``{error_index: (forecast %, measured %)}`` of the first iteration."""
    config = MachinesConfig(machines=(MACHINE,), cases=(CASE,), iterations=1, jobs=1)
    ((index, member),) = config.selected()
    ((c, case),) = config.selected_cases(member)
    model = family_identified_model(MACHINE, config.seed)
    task = CaseTask(MACHINE, index, member.held_out, case, c, None, model, config)
    vm = family.member(MACHINE).machine()
    target = case.velocity_m_s
    initial = constant_drive(model, target, config.duration_s, config.rate_Hz)
    specimen = case.specimen(slack_for_hit_time(vm, initial, config.hit_time_s))
    first = specimen_test(vm, initial, specimen, seed=task.shot_seed(0))
    e0 = measure(first, target)["e_max_test_m_s"]
    out = {}
    for mode in ("time", "elongation"):
        method = ModelBasedMethod("model-based", mode, options=ModelBasedOptions(error_index=mode))
        settings = config.settings.with_updates(method="model-based")
        result = method.iterate(model, initial, first, target, settings)
        assert result.safety.ok, result.safety.problems
        shot = specimen_test(vm, result.drive, specimen, seed=task.shot_seed(1))
        measured = 100 * measure(shot, target)["e_max_test_m_s"] / e0
        out[mode] = (100 * result.details["forecast_e_max_test_m_s"] / e0, measured)
    return out


def test_forecast_by_elongation_foresees_the_first_shot(first_iteration) -> None:
    forecast, measured = first_iteration["elongation"]
    assert abs(forecast - measured) <= 15.0, first_iteration


def test_forecast_by_time_is_too_optimistic_on_the_strong_long_case(first_iteration) -> None:
    forecast, measured = first_iteration["time"]
    assert measured - forecast >= 30.0, first_iteration
