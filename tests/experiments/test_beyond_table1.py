"""``hrt bench table1 --beyond``: both metrics of every run (hrt_gui/experiments/beyond.py)."""

from __future__ import annotations

import pytest

from hrt_gui.experiments.beyond import BeyondConfig, run_beyond, worst_case_summary
from hrt_gui.experiments.identified import identified_model
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.machine import VirtualMachine
from hrt_gui.machine.procedures import slack_for_hit_time, specimen_test, table1_specimen
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import trial_errors


@pytest.fixture(scope="module")
def identified():
    """The model identified from the virtual machine's simulated records (never its truth)."""
    return identified_model(0)


@pytest.fixture(scope="module")
def result(identified):
    config = BeyondConfig(iterations=1, cases=((5.0, 50e3),), methods=("model-based",))
    return run_beyond(config, model=identified)


def test_the_initial_run_is_measured_over_the_test_and_by_eq35(result, identified) -> None:
    """Reference: :func:`trial_errors` of the same initial run, recomputed here."""
    config = result.config
    velocity, force = config.cases[0]
    vm = VirtualMachine.default()
    initial = constant_drive(identified, velocity, config.duration_s, config.rate_Hz)
    specimen = table1_specimen(force, slack_for_hit_time(vm, initial, config.hit_time_s))
    first = specimen_test(vm, initial, specimen, seed=config.seed + 1000)
    errors = trial_errors(first.time_s, record_velocity(first), velocity, first.force_N)
    assert result.e_max["model-based"][0][0] == pytest.approx(errors.eq35.e_max_m_s)
    assert result.e_max_test["model-based"][0][0] == pytest.approx(errors.hit_to_break.e_max_m_s)


def test_tables_and_summary_name_both_metrics(result) -> None:
    assert "e_max over the test" in result.markdown("e_max_test")
    assert "e_max (eq. 35)" in result.markdown("e_max")
    summary = worst_case_summary(result)
    assert "eq. 35 as written" in summary and "over the test" in summary
    assert summary.index("over the test") < summary.index("eq. 35 as written")
    data = result.to_json()["methods"]["model-based"]
    assert len(data["e_max_test"][0]) == 2
    assert len(data["worst_e_max_test_percent"]) == 2
    assert data["refused"] == [[False, False]]
    with pytest.raises(ValueError, match="unknown metric"):
        result.markdown("e_rms")


def test_both_methods_learn_as_the_product_series_does(identified) -> None:
    """The model-based rows are the product's series (learn_series), not a loop of their own."""
    from hrt_gui.experiments.beyond import _figures, _shot
    from hrt_gui.experiments.series_run import learn_series
    from hrt_gui.learning.settings import DEFAULT_LEARN_FROM, IterationSettings

    config = BeyondConfig(iterations=2, cases=((5.0, 50e3),), methods=("model-based",))
    assert config.model_based_base == DEFAULT_LEARN_FROM
    result = run_beyond(config, model=identified)
    vm = VirtualMachine.default()
    velocity, force = config.cases[0]
    initial = constant_drive(identified, velocity, config.duration_s, config.rate_Hz)
    specimen = table1_specimen(force, slack_for_hit_time(vm, initial, config.hit_time_s))

    def shot(drive, k):
        return _shot(vm, specimen, config.seed + 1000, None, drive, k)

    steps = list(
        learn_series(
            "model-based",
            identified,
            initial,
            shot(initial, 0),
            shot,
            lambda record: _figures(record, velocity),
            velocity,
            IterationSettings(),
            2,
            DEFAULT_LEARN_FROM,
        )
    )
    assert result.e_max_test["model-based"][0][1:] == [s.figures["e_max_test_m_s"] for s in steps]
