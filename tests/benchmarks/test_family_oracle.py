"""The update with the machine as its own forecast (benchmarks/bench_family_oracle.py)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.bench_family_oracle import (
    drive_parameters,
    main,
    objective_parts,
    shot_forecaster,
    summary,
    use_machine_as_forecast,
)
from benchmarks.common import family_case_tasks
from hrt_gui.experiments.family_bench import record_velocity
from hrt_gui.learning.model_based.full_grid import prepare_full
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.model_based.problem import build_problem
from hrt_gui.record import DriveSignal
from hrt_gui.signals.fracture import detect_fracture


@pytest.fixture(scope="module")
def case():
    for rig, task in family_case_tasks(("compact25",), 0):
        if task.case.name == "45%-short":
            return rig, task
    raise AssertionError("no compact25 45%-short")


def _problem(case, *, event_alignment: bool):
    """The update's problem from the case's initial run."""
    rig, task = case
    settings = task.config.settings.for_method("model-based")
    drive = rig.initial_drive
    record = rig.shot(drive, 0)
    inputs = prepare_full(
        task.model,
        drive,
        record,
        task.case.velocity_m_s,
        settings,
        event_alignment=event_alignment,
    )
    return build_problem(task.model, drive, inputs, settings, ModelBasedOptions())


def test_the_forecast_of_a_drive_is_its_shot_and_its_test_ends_at_the_break(case) -> None:
    """Reference: the virtual machine's own shot of the same drive (same seed)."""
    rig, _task = case
    drive = rig.initial_drive
    problem = _problem(case, event_alignment=False)
    run = shot_forecaster(lambda d: rig.shot(d, 1), drive.time_s)
    use_machine_as_forecast(problem, run, 0.1)
    changed = drive.drive_V.copy()
    changed[problem.rows] += 0.3 * problem.taper[problem.rows]
    forecast = problem.forecast(changed)
    shot = rig.shot(DriveSignal(drive.time_s, changed), 1)
    np.testing.assert_allclose(forecast.velocity_m_s, record_velocity(shot), atol=1e-12)
    events = detect_fracture(shot.time_s, shot.force_N)
    assert forecast.test_span is not None
    assert forecast.test_span[1] == events.break_index  # not the ringing after it
    # Finite differences of the shot: the column of one drive sample.
    p = np.zeros(problem.rows.size)
    k = problem.rows.size // 2
    j = problem.rows[k]
    bumped = drive.drive_V.copy()
    bumped[j] += 0.1 * problem.taper[j]
    expected = (run(bumped)[0] - run(drive.drive_V)[0])[problem.rows] / 0.1
    jac = problem.jacobian(p, 0)
    np.testing.assert_allclose(jac[:, k], expected, atol=1e-12)


def test_summary_and_command_line(capsys) -> None:
    """Closed form: the mean, median and maximum of made-up rows."""
    rows = [
        {"machine": "a", "case": "x", "percent_of_initial_test": [30.0, 20.0, 10.0]},
        {"machine": "b", "case": "x", "percent_of_initial_test": [10.0, 40.0, 20.0]},
    ]
    assert summary(rows) == (
        "mean / median / worst after iterations 1/2/3: 20.0/30.0/15.0, 20.0/30.0/15.0, 30/40/20 %"
    )
    with pytest.raises(SystemExit):
        main(["--machines", "nosuch"])
    assert "unknown machine 'nosuch'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--option", "no_such_option=1"])
    assert "ModelBasedOptions field" in capsys.readouterr().err


def test_a_drive_is_rated_by_the_updates_own_objective(case) -> None:
    """Closed form: a drive's parameters give it back, and the parts add up to the cost."""
    problem = _problem(case, event_alignment=True)
    p = np.sin(np.arange(problem.rows.size) / 7.0) * 0.2
    p[problem.taper[problem.rows] <= 1e-9] = 0.0
    np.testing.assert_allclose(drive_parameters(problem, problem.drive_for(p)), p, atol=1e-12)
    parts = objective_parts(problem, p)
    data = parts["before"] + parts["test"] + parts["after"]
    assert data + parts["penalty"] == pytest.approx(parts["total"], rel=1e-12)
    assert parts["penalty"] > 0.0 and parts["e_max_test_m_s"] > 0.0
