"""The valve's spool rate limit: the rate-limited valve of Figure 3 and its fit to run-ups."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hrt_gui.errors import InputError
from hrt_gui.identification import identify
from hrt_gui.identification.spool_rate import fit_spool_rate
from hrt_gui.machine import VirtualMachine
from hrt_gui.machine.procedures import calibration_runs, standard_identification_set
from hrt_gui.machine.truth import MachineTruth, default_truth_path
from hrt_gui.model.linear_plant import simulate_linear, valve_output
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.record import DriveSignal, Record

TS = 1e-4


def test_the_rate_limited_valve_ramps_at_its_limit(identified) -> None:
    """Closed form: a 6 V step through a valve limited to 90 /s of a 10 V full scale moves
    at most 900 V/s, i.e. 0.09 V per 0.1 ms sample; the first samples after the dead time,
    where eq. 4 alone would move faster, move exactly that much; it settles at 6 V."""
    model = identified.model
    drive = np.full(400, 6.0)
    limit_V_s = 90.0 * model.machine.drive_full_scale
    free = valve_output(model, drive, TS, initial_drive_V=0.0)
    limited = valve_output(model, drive, TS, initial_drive_V=0.0, spool_rate_V_s=limit_V_s)
    steps = np.diff(np.concatenate([[0.0], limited]))
    assert np.max(np.abs(steps)) <= limit_V_s * TS * (1 + 1e-12)
    saturated = np.flatnonzero(np.diff(np.concatenate([[0.0], free])) > limit_V_s * TS)
    assert saturated.size > 0
    assert steps[saturated[0]] == pytest.approx(limit_V_s * TS, rel=1e-12)
    assert limited[-1] == pytest.approx(6.0, abs=1e-3)
    # Without a limit the valve is the lfilter of eq. 23 as before.
    assert np.array_equal(
        valve_output(model, drive, TS, initial_drive_V=0.0, spool_rate_V_s=np.inf), free
    )
    velocity = simulate_linear(
        model, drive, np.zeros(drive.size), TS, 5.0, initial_drive_V=0.0, spool_rate_V_s=limit_V_s
    )
    assert np.all(np.isfinite(velocity))


def test_the_identified_model_of_the_virtual_machine_has_its_valves_limit(identified) -> None:
    # Reference: the virtual machine's truth file, slew_rate = 150 /s (never read by the fit).
    assert identified.model.spool_rate_per_s == pytest.approx(150.0, rel=0.3)
    fit = identified.fits["spool_rate"]
    assert fit.details["records_used"] == 16
    assert fit.cost_ratio < 0.9


def test_a_valve_without_a_rate_limit_gets_none() -> None:
    truth = MachineTruth.from_toml(default_truth_path())
    vm = VirtualMachine(dataclasses.replace(truth, slew_rate=1e5))
    records = standard_identification_set(vm, seed=0)
    result = identify(
        load_reference_machine(),
        records["calibration"],
        records["shut_valve"][0],
        records["square_wave"],
        [],
    )
    assert result.model.spool_rate_per_s == float("inf")
    # The best candidate was fast and hardly better than none.
    assert result.fits["spool_rate"].cost_ratio > 0.9


def test_a_pre_trigger_before_the_step_reads_the_same_limit(identified, standard_set) -> None:
    """A controller's export with 30 ms at 0 V before each step: the run-up is found where
    the drive leaves zero, and the limit is the one the same steps read without it."""
    vm = VirtualMachine.default()
    plain, delayed = [], []
    for i, level in enumerate((4.0, -4.0, 6.0, -6.0)):
        start = vm.start_position_m if level > 0 else -vm.start_position_m
        for lead, out in ((0, plain), (300, delayed)):
            values = np.concatenate([np.zeros(lead), np.full(450, level)])
            drive = DriveSignal.uniform(values, 10_000.0)
            out.append(vm.run(drive, seed=40 + i, start_position_m=start))
    reference = fit_spool_rate(plain, identified.model)
    fit = fit_spool_rate(delayed, identified.model)
    assert math.isfinite(reference.spool_rate_per_s)
    assert fit.spool_rate_per_s == pytest.approx(reference.spool_rate_per_s, rel=0.05)
    assert fit.details["records_used"] == 4


def test_records_that_do_not_start_at_rest_leave_the_valve_as_it_is(identified) -> None:
    vm = VirtualMachine.default()
    moving = []
    for record in calibration_runs(vm, drives_V=[2.0, 4.0], seed=3):
        cut = 300  # the run-up is over: the piston moves at its calibration velocity
        moving.append(
            Record(
                time_s=record.time_s[cut:] - record.time_s[cut],
                drive_V=record.drive_V[cut:],
                position_m=record.position_m[cut:],
                force_N=record.force_N[cut:],
                source=record.source,
            )
        )
    fit = fit_spool_rate(moving, identified.model)
    assert fit.spool_rate_per_s == float("inf")
    assert fit.details["records_used"] == 0
    with pytest.raises(InputError, match="no calibration records"):
        fit_spool_rate([], identified.model)
