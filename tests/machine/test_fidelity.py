"""Fidelity: the virtual machines reproduce the paper's initial runs (Table 1) and Figure 2.

With the constant initial drive (from the machine's velocity calibration), the
initial runs of the four Table 1 cases must give e_max within ±20 % and e_mean within
±30 % of Table 1's initial run, measured with the core's own velocity filter (500 Hz
zero-phase Butterworth on the LVDT) and metric (force > 1 kN, eq. 35). The reference
figures are read from ``shared/reference/table1.json`` (Table 1 of the paper) when it is
beside the checkout, else from the package's cited copy of the same table
(:mod:`hrt_gui.experiments.paper_table1`, checked against the JSON by
``tests/learning/test_table1.py``), so the fidelity check never silently skips.

Figure 2 is an experiment on a real, different machine; it is checked on the Figure 2
machine (``hrt_gui/machine/data/figure2_machine.toml``), the Table 1 cases on the default
machine, whose file is calibrated to the paper's simulator.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrt_gui.experiments.paper_table1 import CASE_LABELS, paper_value
from hrt_gui.machine import TABLE1_CASES, VirtualMachine, initial_specimen_test
from hrt_gui.machine.procedures import FIGURE2_VELOCITY_M_S, figure2_test
from hrt_gui.signals.filters import velocity_from_position
from hrt_gui.signals.metrics import velocity_errors
from tests.conftest import SHARED

E_MAX_TOLERANCE = 0.20
E_MEAN_TOLERANCE = 0.30


@pytest.fixture
def table1() -> dict:
    path = SHARED / "reference" / "table1.json"
    if path.is_file():
        return json.loads(path.read_text())
    return {
        "cases": list(CASE_LABELS),
        "e_max": {"initial": list(paper_value("e_max", "linear_c1_1", 0))},
        "e_mean": {"initial": list(paper_value("e_mean", "linear_c1_1", 0))},
    }


@pytest.fixture(scope="module")
def initial_runs(vm: VirtualMachine) -> list:
    return [initial_specimen_test(vm, v, f, seed=300 + i) for i, (v, f) in enumerate(TABLE1_CASES)]


def measured_errors(record, target: float):
    velocity = velocity_from_position(record.position_m, record.sample_rate_Hz)
    return velocity_errors(record.time_s, velocity, target, record.force_N)


@pytest.mark.parametrize("case", range(4))
def test_initial_run_matches_table1(case: int, table1: dict, initial_runs: list) -> None:
    velocity, force = TABLE1_CASES[case]
    assert table1["cases"][case].startswith(f"{velocity:g} m/s, {force / 1e3:g} kN")
    metrics = measured_errors(initial_runs[case], velocity)
    paper_max = table1["e_max"]["initial"][case]
    paper_mean = table1["e_mean"]["initial"][case]
    assert metrics.e_max_m_s == pytest.approx(paper_max, rel=E_MAX_TOLERANCE)
    assert metrics.e_mean_m_s == pytest.approx(paper_mean, rel=E_MEAN_TOLERANCE)


def test_impact_after_settled_run_up_and_break_within_the_record(initial_runs: list) -> None:
    for (velocity, _), record in zip(TABLE1_CASES, initial_runs, strict=True):
        metrics = measured_errors(record, velocity)
        assert 0.040 < metrics.window_start_s < 0.044
        # The specimen breaks a few ms later, and the record goes on for a few ms more.
        assert metrics.window_end_s < record.time_s[-1] - 0.005
        velocity_estimate = velocity_from_position(record.position_m, record.sample_rate_Hz)
        before = (record.time_s > 0.030) & (record.time_s < 0.040)
        # Settled run-up: within 4 % of the target before the impact.
        assert np.max(np.abs(velocity_estimate[before] - velocity)) < 0.04 * velocity


#: The paper's Figure 2 (Section 2, first run with constant drive): "The settling time is
#: around 35 ms, and the specimen is hit after 43.2 ms. The force quickly rises to 15 kN
#: causing the velocity to decrease down to a minimum of 2.75 m/s at 46.2 ms. The specimen
#: breaks shortly afterwards at 46.8 ms. The total loading period lasts 3.6 ms"; "the
#: maximum velocity error has been reduced from 1.25 m/s".
FIGURE2_PAPER = {
    "settling_s": 0.035,
    "hit_s": 0.0432,
    "force_N": 15e3,
    "v_min_m_s": 2.75,
    "v_min_time_s": 0.0462,
    "break_s": 0.0468,
    "loading_s": 0.0036,
    "e_max_m_s": 1.25,
}


def figure2_figures(record) -> dict[str, float]:
    """The numbers the paper quotes for Figure 2, measured on a record like the paper does.

    Velocity from the LVDT through the core's 500 Hz zero-phase filter; settling is the
    last sample before the impact with an error above 5 % of the target; the hit and the
    eq. 35 error window come from the core metric (force > 1 kN); the break is the first
    sample after the force peak at which the raw force has collapsed below 1 kN (the
    eq. 35 window itself runs on through the post-fracture ringing, which swings above
    1 kN for another ~1.5 ms, so it is not the loading period the paper means).
    """
    t, force = record.time_s, record.force_N
    velocity = velocity_from_position(record.position_m, record.sample_rate_Hz)
    error = np.abs(velocity - FIGURE2_VELOCITY_M_S)
    metrics = measured_errors(record, FIGURE2_VELOCITY_M_S)
    pre = t < metrics.window_start_s
    peak = int(np.argmax(force))
    broken = peak + int(np.flatnonzero(force[peak:] < 1e3)[0])
    loaded = (t >= metrics.window_start_s) & (t <= t[broken])
    lowest = int(np.flatnonzero(loaded)[np.argmin(velocity[loaded])])
    return {
        "settling_s": float(t[pre][error[pre] > 0.05 * FIGURE2_VELOCITY_M_S].max()),
        "hit_s": metrics.window_start_s,
        "force_N": float(force[peak]),
        "v_min_m_s": float(velocity[lowest]),
        "v_min_time_s": float(t[lowest]),
        "break_s": float(t[broken]),
        "loading_s": float(t[broken] - metrics.window_start_s),
        "e_max_m_s": metrics.e_max_m_s,
        "e_mean_m_s": metrics.e_mean_m_s,
        "window_end_s": metrics.window_end_s,
    }


@pytest.fixture(scope="module")
def figure2_record():
    # figure2_test() runs on VirtualMachine.figure2(), the look-alike of Figure 2's real
    # machine; the constant drive comes from that machine's own velocity calibration.
    return figure2_test(seed=0)


def test_a_4_m_s_steel_test_looks_like_figure_2(figure2_record) -> None:
    record = figure2_record
    assert record.metadata["machine"] == VirtualMachine.figure2().name
    got = figure2_figures(record)
    paper = FIGURE2_PAPER
    # Settling ~35 ms: within ±20 %, and clearly before the impact.
    assert got["settling_s"] == pytest.approx(paper["settling_s"], rel=0.20)
    assert got["hit_s"] == pytest.approx(paper["hit_s"], abs=5e-4)
    assert 12e3 < got["force_N"] < 20e3
    # A loading period of a few ms (paper 3.6 ms), the break ~46.8 ms.
    assert 0.0025 < got["loading_s"] < 0.005
    assert got["break_s"] == pytest.approx(paper["break_s"], abs=1e-3)
    # The dip: e_max (eq. 35) 1.25 m/s ± 20 %, the minimum at ~46.2 ms, shortly before
    # the break (not at it: the oil column is already pushing the piston back up).
    assert got["e_max_m_s"] == pytest.approx(paper["e_max_m_s"], rel=0.20)
    assert got["v_min_m_s"] == pytest.approx(paper["v_min_m_s"], abs=0.25)
    assert got["v_min_time_s"] == pytest.approx(paper["v_min_time_s"], abs=1e-3)
    assert got["v_min_time_s"] < got["break_s"]
    # Ringing: from the fracture on, the raw load-cell force oscillates at the grip's
    # frequency (kHz) and swings negative (which a tensile specimen cannot do), then decays.
    t, force = record.time_s, record.force_N
    peak = int(np.argmax(force))
    after = (t > t[peak]) & (t < t[peak] + 0.003)
    ringing = force[after]
    assert ringing.min() < -2000.0
    crossings = np.flatnonzero(np.diff(np.sign(ringing)) != 0)
    assert crossings.size >= 6
    assert 1.0 / (2 * np.median(np.diff(crossings)) / record.sample_rate_Hz) > 1000.0
    late = t > got["window_end_s"] + 0.015
    assert np.std(force[late]) < 200.0


def test_the_table1_machine_would_not_look_like_figure_2(vm: VirtualMachine) -> None:
    # Why Figure 2 has a machine of its own: the same test on the Table 1 machine (stiffer
    # oil columns, sqrt(K M) ~ 34 kN s/m, faster valve) dips far less and settles early.
    got = figure2_figures(figure2_test(vm, seed=0))
    assert got["e_max_m_s"] < 0.5 * FIGURE2_PAPER["e_max_m_s"]
    assert got["settling_s"] < 0.5 * FIGURE2_PAPER["settling_s"]


def figure2_table(record) -> list[str]:
    """The docs table: the Figure 2 look-alike's figures beside the paper's."""
    got = figure2_figures(record)
    scale = {"force_N": (1e-3, "kN"), "v_min_m_s": (1.0, "m/s"), "e_max_m_s": (1.0, "m/s")}
    lines = ["| figure | VM (Figure 2 machine) | paper |", "|---|---|---|"]
    for key, value in FIGURE2_PAPER.items():
        factor, unit = scale.get(key, (1e3, "ms"))
        lines.append(f"| {key} | {got[key] * factor:.2f} {unit} | {value * factor:.2f} {unit} |")
    return lines


def fidelity_table(vm: VirtualMachine, table1: dict) -> list[str]:
    """The README table: measured e_max / e_mean beside Table 1's initial run."""
    lines = [
        "| case | e_max VM | e_max paper | e_mean VM | e_mean paper |",
        "|---|---|---|---|---|",
    ]
    for i, (velocity, force) in enumerate(TABLE1_CASES):
        m = measured_errors(initial_specimen_test(vm, velocity, force, seed=300 + i), velocity)
        lines.append(
            f"| {velocity:g} m/s, {force / 1e3:g} kN | {m.e_max_m_s:.2f}"
            f" | {table1['e_max']['initial'][i]:.2f} | {m.e_mean_m_s:.2f}"
            f" | {table1['e_mean']['initial'][i]:.2f} |"
        )
    return lines
