"""Fidelity: the virtual machine reproduces the paper's initial runs (Table 1) and Figure 2.

Issue 3: with the constant initial drive (from the machine's velocity calibration), the
initial runs of the four Table 1 cases must give e_max within ±20 % and e_mean within
±30 % of Table 1's initial run, measured with the core's own velocity filter (500 Hz
zero-phase Butterworth on the LVDT) and metric (force > 1 kN, eq. 35). The reference
figures are read from ``shared/reference/table1.json`` (Table 1 of the paper) when it is
beside the checkout, else from the package's cited copy of the same table
(:mod:`hrt_gui.learning.paper_table1`, checked against the JSON by
``tests/learning/test_table1.py``), so the fidelity check never silently skips.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hrt_gui.learning.paper_table1 import CASE_LABELS, paper_value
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


def test_a_4_m_s_steel_test_looks_like_figure_2(vm: VirtualMachine) -> None:
    # Figure 2: settling ~35 ms, hit at 43.2 ms, force ~15 kN, velocity dip to 2.75 m/s
    # (max error 1.25 m/s), loading period 3.6 ms, load-cell ringing in the raw force.
    # Checked: settled before ~35 ms, hit at 43.2 ms, 12-20 kN, 2-6 ms loading, ringing.
    record = figure2_test(vm)
    t, force = record.time_s, record.force_N
    velocity = velocity_from_position(record.position_m, record.sample_rate_Hz)
    error = np.abs(velocity - FIGURE2_VELOCITY_M_S)
    # Settling: the last time before the impact at which the velocity is off by > 5 %.
    pre = t < 0.043
    unsettled = t[pre][error[pre] > 0.05 * FIGURE2_VELOCITY_M_S]
    assert 0.005 < unsettled.max() < 0.036
    metrics = measured_errors(record, FIGURE2_VELOCITY_M_S)
    assert metrics.window_start_s == pytest.approx(0.0432, abs=5e-4)
    loading = metrics.window_end_s - metrics.window_start_s
    assert 0.002 < loading < 0.006
    assert 12e3 < force.max() < 20e3
    # The dip is clear, though smaller than the experimental figure's 1.25 m/s: that was a
    # different (real) machine; this one is calibrated to the paper's Table 1 simulator,
    # whose actuator has more force in reserve at 4 m/s.
    assert 0.25 < metrics.e_max_m_s < 1.6
    # Ringing: from the fracture on, the raw load-cell force oscillates at the grip's
    # frequency (kHz) and swings negative (which a tensile specimen cannot do), then decays.
    peak = int(np.argmax(force))
    after = (t > t[peak]) & (t < t[peak] + 0.003)
    ringing = force[after]
    assert ringing.min() < -2000.0
    crossings = np.flatnonzero(np.diff(np.sign(ringing)) != 0)
    assert crossings.size >= 6
    assert 1.0 / (2 * np.median(np.diff(crossings)) / record.sample_rate_Hz) > 1000.0
    late = t > metrics.window_end_s + 0.015
    assert np.std(force[late]) < 200.0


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
