"""The prepared trial: made once, handed to the methods and the check before the shot."""

from __future__ import annotations

import numpy as np
import pytest

from hrt_gui.learning import IterationSettings, constant_drive
from hrt_gui.learning import trial as trial_module
from hrt_gui.learning.methods import iterate, prepare_for
from hrt_gui.learning.model_based.forecast import check_before_shot
from hrt_gui.learning.trial import prepare_trial
from hrt_gui.signals.fracture import detect_fracture
from hrt_gui.signals.metrics import velocity_errors
from tests.learning.helpers import rig_record

TARGET = 3.0
RATE = 10_000.0


@pytest.fixture(scope="module")
def first_run(model):
    drive = constant_drive(model, TARGET, 0.08, RATE)
    return drive, rig_record(drive, model, rate_Hz=RATE, pretrigger_s=0.0)


@pytest.mark.parametrize("extent", ["region", "full"])
def test_trial_holds_the_shared_detectors_hit_and_break(model, first_run, extent) -> None:
    drive, record = first_run
    # The paper's 500 Hz velocity feeds the method, so it is also the errors' velocity.
    settings = IterationSettings(method="linear", velocity_cutoff_Hz=500.0)
    # Without a model the record stays on the settings' clock (no run-up shift), so the
    # errors below are those of the arrays the trial holds.
    trial = prepare_trial(drive, record, TARGET, settings, extent=extent)
    assert trial.extent == extent
    # The same detector on the same grid (the trial's force) gives the same events.
    expected = detect_fracture(trial.aligned.time_s, trial.force_N, settings.force_threshold_N)
    assert trial.fracture == expected
    assert trial.fracture.broke and trial.fracture.hit_s < trial.fracture.break_s
    assert trial.window[0] <= trial.fracture.hit_s <= trial.window[1]
    test = trial.test_mask
    assert np.any(test) and np.all(trial.mask[test])  # the test lies inside the window
    # eq. 35 on the trial's own arrays.
    if extent == "full":
        covered = trial.aligned.covered
        eq35 = velocity_errors(
            trial.aligned.time_s[covered],
            trial.aligned.velocity_m_s[covered],
            trial.target_m_s[covered],
            trial.force_N[covered],
        )
        assert trial.metrics["e_max_m_s"] == eq35.e_max_m_s


@pytest.mark.parametrize("method", ["linear", "nonlinear", "model-based"])
def test_iterate_prepares_the_trial_once(model, first_run, monkeypatch, method) -> None:
    drive, record = first_run
    calls = []
    real = trial_module.prepare_trial

    def counting(*args, **kwargs):
        calls.append(kwargs.get("extent", "region"))
        return real(*args, **kwargs)

    monkeypatch.setattr(trial_module, "prepare_trial", counting)
    for name in ("hrt_gui.learning.methods", "hrt_gui.learning.model_based.full_grid"):
        monkeypatch.setattr(f"{name}.prepare_trial", counting, raising=False)
    monkeypatch.setattr("hrt_gui.learning.paper.linear.prepare_trial", counting)
    monkeypatch.setattr("hrt_gui.learning.paper.nonlinear.prepare_trial", counting)
    result = iterate(method, model, drive, record, TARGET, IterationSettings())
    assert len(calls) == 1
    assert result.trial is not None and result.trial.extent == calls[0]


@pytest.mark.parametrize("method", ["linear", "nonlinear", "model-based"])
def test_a_trial_handed_in_gives_the_same_drive(model, first_run, method) -> None:
    drive, record = first_run
    settings = IterationSettings()
    trial = prepare_for(method, model, drive, record, TARGET, settings)
    given = iterate(method, model, drive, record, TARGET, settings, trial=trial)
    own = iterate(method, model, drive, record, TARGET, settings)
    assert given.trial is trial
    np.testing.assert_array_equal(given.drive.drive_V, own.drive.drive_V)
    assert given.metrics == own.metrics


def test_check_before_shot_takes_the_iterations_trial(model, first_run, monkeypatch) -> None:
    drive, record = first_run
    result = iterate("model-based", model, drive, record, TARGET, IterationSettings())
    own = check_before_shot(model, drive, record, result.drive, TARGET)

    def refuse(*args, **kwargs):
        raise AssertionError("the check prepared the record again")

    monkeypatch.setattr("hrt_gui.learning.model_based.forecast.prepare_full", refuse)
    given = check_before_shot(model, drive, record, result.drive, TARGET, trial=result.trial)
    np.testing.assert_array_equal(given.forecast_velocity_m_s, own.forecast_velocity_m_s)
    assert given.warnings == own.warnings
