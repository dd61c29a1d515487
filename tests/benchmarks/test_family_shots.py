"""Where the default method's largest error sits, and the replay spread of its last drive."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.bench_family_shots import main, report_lines, run, shot_place
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import trial_errors


@pytest.fixture(scope="module")
def rows():
    return run(("compact25",), seed=0, replays=2)


def test_each_case_has_its_four_shots_and_two_replays(rows) -> None:
    assert [r["case"] for r in rows] == ["45%-short", "45%-long", "90%-short", "90%-long"]
    for row in rows:
        assert len(row["places"]) == 4
        assert len(row["replay_percent"]) == 2
        initial = row["places"][0]
        assert row["initial_m_s"] == initial.e_max_m_s
        for place in row["places"]:
            # The place lies inside the test, and leaving samples out lowers nothing.
            assert 0.0 <= place.after_hit_s <= place.test_s + 1e-12
            assert place.after_hit_s + place.before_break_s == pytest.approx(place.test_s)
            if np.isfinite(place.e_max_without_last_m_s):
                assert place.e_max_without_last_m_s <= place.e_max_m_s
        # Other noise seeds on the same specimen move the last drive's e_max a little.
        last = 100.0 * row["places"][-1].e_max_m_s / row["initial_m_s"]
        assert all(abs(p - last) < 5.0 for p in row["replay_percent"])


def test_the_place_is_that_of_trial_errors() -> None:
    # Reference: trial_errors (the bench's metric) on the same record.
    from hrt_gui.experiments.family_bench import CaseTask, MachinesConfig, case_rig
    from hrt_gui.experiments.identified import family_identified_model
    from hrt_gui.machine import family

    config = MachinesConfig(machines=("compact25",), iterations=1, jobs=1)
    member = family.member("compact25")
    index = [m.name for m in family.members()].index("compact25")
    case = member.cases[1]
    task = CaseTask(
        "compact25", index, False, case, 1, None, family_identified_model("compact25"), config
    )
    rig = case_rig(task)
    record = rig.shot(rig.initial_drive, 0)
    place = shot_place(record, case.velocity_m_s)
    velocity = record_velocity(record)
    errors = trial_errors(record.time_s, velocity, case.velocity_m_s, record.force_N)
    assert place.e_max_m_s == errors.hit_to_break.e_max_m_s
    assert place.test_s == pytest.approx(errors.fracture.break_s - errors.fracture.hit_s)
    t = record.time_s
    at = errors.fracture.hit_s + place.after_hit_s
    i = int(np.argmin(np.abs(t - at)))
    assert abs(velocity[i] - case.velocity_m_s) == pytest.approx(place.e_max_m_s)


def test_report_names_the_spread_and_the_rows_near_the_break(rows) -> None:
    lines = report_lines(rows)
    assert any(line.startswith("| compact25 | 90%-long |") for line in lines)
    assert any(line.startswith("replay spread of the last drive") for line in lines)
    assert any("within 0.6 ms before the break" in line for line in lines)


def test_an_unknown_machine_is_refused_with_exit_2(capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--machines", "nosuchmachine"])
    assert exit_info.value.code == 2
    assert "unknown machine 'nosuchmachine'" in capsys.readouterr().err
