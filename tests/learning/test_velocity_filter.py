"""The velocity filter each method uses, and that record metrics stay eq. 35's.

The paper's inverse-model methods take the low end of Section 4.2's 300–500 Hz; the
model-based method and the error metric use the Figure 2 filter (500 Hz).
"""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.experiments.identified import identified_model
from hrt_gui.experiments.table1 import Table1Config, run_table1
from hrt_gui.learning.settings import (
    DEFAULT_VELOCITY_CUTOFF_HZ,
    METRIC_VELOCITY_CUTOFF_HZ,
    IterationSettings,
)
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import velocity_errors


def test_each_method_resolves_its_own_filter() -> None:
    assert IterationSettings(method="linear").velocity_filter_Hz == 300.0
    assert IterationSettings(method="model-based").velocity_filter_Hz == 500.0
    assert IterationSettings().for_method("model-based").velocity_cutoff_Hz == 500.0
    assert IterationSettings().for_method("linear").velocity_cutoff_Hz == 300.0
    # An explicit setting always wins.
    explicit = IterationSettings(method="model-based", velocity_cutoff_Hz=420.0)
    assert explicit.for_method("linear").velocity_filter_Hz == 420.0
    assert set(DEFAULT_VELOCITY_CUTOFF_HZ) >= {"linear", "nonlinear", "model-based"}
    assert METRIC_VELOCITY_CUTOFF_HZ == 500.0  # the paper's Figure 2 filter


def test_settings_round_trip_keeps_the_default_unresolved() -> None:
    settings = IterationSettings()
    assert IterationSettings.from_dict(settings.to_dict()) == settings


@pytest.fixture(scope="module")
def runs():
    model = identified_model(seed=0)
    default = run_table1(Table1Config(methods=("linear_c1_1",)), model=model)
    at_500 = run_table1(
        Table1Config(
            methods=("linear_c1_1",), settings=IterationSettings(velocity_cutoff_Hz=500.0)
        ),
        model=model,
    )
    return default, at_500


def test_record_metrics_are_measured_on_the_metric_velocity(runs) -> None:
    # The linear method filters at 300 Hz, but the e_max it reports for the record is
    # eq. 35 on the 500 Hz velocity: the same figure `hrt metrics` gives.
    from hrt_gui.learning.trial import prepare_trial as prepare

    default, _ = runs
    run = default.runs["linear_c1_1"][0][1]
    inputs = prepare(run.drive, run.record, 2.5, IterationSettings(method="linear"))
    velocity = record_velocity(run.record, METRIC_VELOCITY_CUTOFF_HZ)
    expected = velocity_errors(run.record.time_s, velocity, 2.5, run.record.force_N)
    assert inputs.metrics["e_max_m_s"] == pytest.approx(expected.e_max_m_s, rel=0.02)


def test_300_Hz_beats_500_Hz_for_linear_c1_1_in_the_worst_case(runs) -> None:
    # Measured claim of hrt_gui.learning.settings (DEFAULT_VELOCITY_CUTOFF_HZ): on the
    # virtual machine the worst case after three iterations is lower at 300 Hz.
    default, at_500 = runs
    worst = [
        max(
            np.array(r.values("linear_c1_1", "e_max"))[3]
            / np.array(r.values("linear_c1_1", "e_max"))[0]
        )
        for r in (default, at_500)
    ]
    assert worst[0] < 0.8 * worst[1], worst
