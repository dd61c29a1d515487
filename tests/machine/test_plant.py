"""The plant: physics checks against closed forms, integrator accuracy, sensors, records."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hrt_gui.errors import InputError, UnsafeDriveError
from hrt_gui.machine import ElasticPlasticSpecimen, Variation, VirtualMachine
from hrt_gui.machine.plant import initial_state, rhs_vector
from hrt_gui.machine.specimens import no_specimen_vector
from hrt_gui.machine.truth import MachineTruth, pack_machine
from hrt_gui.record import DriveSignal

RATE = 10_000.0


def constant(level: float, duration: float = 0.06) -> DriveSignal:
    return DriveSignal.uniform(np.full(int(duration * RATE) + 1, level), RATE)


def test_record_looks_like_a_controller_log(vm: VirtualMachine) -> None:
    record = vm.run(constant(1.0))
    assert record.time_s[0] == 0.0
    assert record.sample_rate_Hz == pytest.approx(RATE)
    assert record.velocity_m_s is None and record.acceleration_m_s2 is None
    assert set(record.channels()) == {"time_s", "drive_V", "position_m", "force_N"}
    np.testing.assert_array_equal(record.drive_V, 1.0)
    assert record.position_m[0] == pytest.approx(vm.start_position_m, abs=2e-5)
    # No specimen: the load cell shows only noise (40 N rms in the truth file).
    assert np.std(record.force_N) < 100.0
    # The metadata names machine, seed and specimen, never the simulator's parameters.
    assert {"machine", "seed", "specimen"} <= set(record.metadata)
    assert not any(k in record.metadata for k in ("Kv", "delay", "omega1", "M", "B"))


def test_same_seed_same_record_other_seed_other_noise(vm: VirtualMachine) -> None:
    a, b, c = (vm.run(constant(1.0), seed=s) for s in (3, 3, 4))
    np.testing.assert_array_equal(a.position_m, b.position_m)
    np.testing.assert_array_equal(a.force_N, b.force_N)
    assert not np.array_equal(a.force_N, c.force_N)
    # ... but only the noise differs: within a few LVDT resolutions.
    assert np.max(np.abs(a.position_m - c.position_m)) < 5e-5


def test_lvdt_is_quantised(vm: VirtualMachine, truth: MachineTruth) -> None:
    record = vm.run(constant(0.5))
    steps = record.position_m / truth.lvdt_resolution
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)


def test_optional_sensors_add_channels(truth: MachineTruth) -> None:
    vm = VirtualMachine(truth.replace(accelerometer=True, velocity_sensor=True))
    record = vm.run(constant(1.0))
    assert record.acceleration_m_s2 is not None and record.velocity_m_s is not None
    assert np.median(record.velocity_m_s[-100:]) == pytest.approx(
        np.median(np.diff(record.position_m[-101:])) * RATE, rel=0.02
    )


def test_steady_velocity_matches_eq7_both_directions(
    vm: VirtualMachine, truth: MachineTruth
) -> None:
    # Eq. 7 at F = 0 with cl ≈ 0: A U = Kv X_eff sqrt((Ps - Pr) / 2); X_eff is the spool
    # opening beyond the overlap, Ps the (discharging) accumulator pressure at that instant.
    for level in (2.0, -2.0):
        start = -0.18 if level > 0 else 0.18
        sim = vm.simulate(constant(level, 0.04), start_position_m=start)
        k = -1
        x = sim.channels["spool"][k]
        x_eff = math.copysign((abs(x) - truth.overlap) / (1 - truth.overlap), x)
        ps = sim.channels["supply_Pa"][k]
        expected = truth.Kv * x_eff * math.sqrt((ps - truth.Pr) / 2) / truth.A1
        assert sim.channels["velocity_m_s"][k] == pytest.approx(expected, rel=0.02)
        assert math.copysign(1.0, sim.channels["velocity_m_s"][k]) == math.copysign(1.0, level)


def test_accumulator_discharges_adiabatically(truth: MachineTruth) -> None:
    # Without pump and valve leakage the gas expands by exactly the oil drawn, A·ΔY plus
    # the oil compressed into chamber 1: Ps = Ps0 (Vg / (Vg + ΔV))^κ (adiabatic, κ = 1.4).
    vm = VirtualMachine(truth.replace(pump_flow=0.0, centre_leakage=0.0, cl=0.0))
    sim = vm.simulate(constant(3.0, 0.05))
    y, p1 = sim.channels["position_m"], sim.channels["P1_Pa"]
    v1 = truth.V10 + truth.A1 * y
    delivered = truth.A1 * (y[-1] - y[0]) + v1[-1] * (p1[-1] - p1[0]) / truth.B
    expected = truth.Ps0 * (truth.gas_volume / (truth.gas_volume + delivered)) ** 1.4
    drop_sim = truth.Ps0 - sim.channels["supply_Pa"][-1]
    assert drop_sim == pytest.approx(truth.Ps0 - expected, rel=0.01)


def test_shut_valve_rings_at_the_oil_column_frequency(
    vm: VirtualMachine, truth: MachineTruth
) -> None:
    # Valve shut: the piston oscillates on the two oil columns, ω₂² = (B/V1 + B/V2) A² / M
    # (eq. 15 generalised to Y ≠ 0, plus the nothing else: no specimen, rigid rod).
    drive = constant(0.6, 0.12)
    values = drive.drive_V.copy()
    values[int(0.06 * RATE) :] = 0.0
    sim = vm.simulate(DriveSignal.uniform(values, RATE), start_position_m=-0.05)
    t, u, y = sim.time_s, sim.channels["velocity_m_s"], sim.channels["position_m"]
    late = t > 0.07
    crossings = t[late][1:][np.diff(np.sign(u[late])) != 0]
    period = 2 * np.median(np.diff(crossings))
    y0 = float(np.mean(y[late]))
    k = truth.B / (truth.V10 + truth.A1 * y0) + truth.B / (truth.V20 - truth.A2 * y0)
    omega2 = math.sqrt(k * truth.A1**2 / truth.M)
    assert 2 * math.pi / period == pytest.approx(omega2, rel=0.05)


def test_integrator_agrees_with_ten_times_smaller_step(vm: VirtualMachine) -> None:
    specimen = ElasticPlasticSpecimen(100e3, 0.008, 4e7, slack_m=0.15)
    drive = constant(2.8, 0.07)
    coarse = vm.simulate(drive, specimen)
    fine = vm.simulate(drive, specimen, internal_step_s=vm._truth.internal_step / 10)
    for name, scale in (("position_m", 1e-5), ("velocity_m_s", 0.02), ("load_cell_N", 1500.0)):
        error = np.max(np.abs(coarse.channels[name] - fine.channels[name]))
        assert error < scale, name
    # The impact happened and was strong: this is not a trivially smooth comparison.
    assert np.max(fine.channels["load_cell_N"]) > 90e3


def test_fixed_step_agrees_with_lsoda(truth: MachineTruth) -> None:
    # Independent integrator (scipy LSODA, tight tolerances) on the same right-hand side.
    pm = pack_machine(truth)
    ps = no_specimen_vector()
    drive = np.full(301, 2.0)
    s0 = initial_state(pm, -0.18)
    vm = VirtualMachine(truth)
    ours = vm.simulate(DriveSignal.uniform(drive, RATE))
    sol = solve_ivp(
        lambda t, s: rhs_vector(t, s, pm, ps, drive, 1 / RATE),
        (0.0, float(ours.time_s[-1])),
        s0,
        method="LSODA",
        t_eval=ours.time_s,
        rtol=1e-9,
        atol=1e-9 * np.maximum(np.abs(s0), 1e-3),
        max_step=2e-5,
    )
    assert sol.success
    np.testing.assert_allclose(ours.channels["velocity_m_s"], sol.y[7], atol=5e-3)
    np.testing.assert_allclose(ours.channels["position_m"], sol.y[6], atol=1e-5)


def test_drive_beyond_full_scale_is_refused(vm: VirtualMachine) -> None:
    values = np.zeros(100)
    values[50] = 10.5
    with pytest.raises(UnsafeDriveError, match="sample 50"):
        vm.run(DriveSignal.uniform(values, RATE))


def test_bad_seed_and_start_position_are_input_errors(vm: VirtualMachine) -> None:
    with pytest.raises(InputError):
        vm.run(constant(1.0), seed=-1)
    with pytest.raises(InputError, match="bump stops"):
        vm.run(constant(1.0), start_position_m=0.3)


def test_bump_stops_hold_the_piston_inside_the_stroke(
    vm: VirtualMachine, truth: MachineTruth
) -> None:
    sim = vm.simulate(constant(5.0, 0.08))
    assert np.max(sim.channels["position_m"]) > truth.bump_stop_start
    assert np.max(sim.channels["position_m"]) < truth.half_stroke
    assert abs(sim.channels["velocity_m_s"][-1]) < 0.5


def test_spool_slew_rate_and_hysteresis(vm: VirtualMachine, truth: MachineTruth) -> None:
    step = vm.simulate(constant(10.0, 0.02))
    spool_rate = np.diff(step.channels["spool"]) * RATE
    assert np.max(spool_rate) <= truth.slew_rate * 1.001
    assert np.max(step.channels["spool"]) <= truth.travel_limit + 1e-9
    # A slow triangle up and down: on the way back the spool is higher by the hysteresis
    # width plus twice the ramp lag of delay and second-order valve (rate·(δ + 2ζ₁/ω₁)).
    n = int(0.2 * RATE)
    up = np.linspace(0, 0.5, n // 2)
    values = np.concatenate((up, up[::-1]))
    sim = vm.simulate(DriveSignal.uniform(values, RATE), start_position_m=-0.18)
    x = sim.channels["spool"]
    i_up, i_down = n // 4, n - n // 4  # same drive on the way up and down
    ramp = 0.5 / truth.drive_full_scale / 0.1  # normalised spool per second
    lag = ramp * (truth.delay + 2 * truth.zeta1 / truth.omega1)
    assert x[i_down] - x[i_up] == pytest.approx(truth.hysteresis + 2 * lag, rel=0.05)
    assert x[i_down] - x[i_up] > 2 * lag + 0.5 * truth.hysteresis


def test_variation_is_off_by_default_and_seeded(vm: VirtualMachine) -> None:
    specimen = ElasticPlasticSpecimen(50e3, 0.01, 2e7, slack_m=0.1)
    drive = constant(1.5, 0.07)
    nominal = [vm.simulate(drive, specimen, seed=s).channels["load_cell_N"] for s in (1, 2)]
    np.testing.assert_array_equal(nominal[0], nominal[1])
    varied = [
        vm.simulate(drive, specimen, seed=s, variation=Variation()).channels["load_cell_N"]
        for s in (1, 1, 2)
    ]
    np.testing.assert_array_equal(varied[0], varied[1])
    assert not np.array_equal(varied[0], varied[2])
    assert not np.array_equal(varied[0], nominal[0])


def test_truth_file_errors_name_the_key(tmp_path, truth: MachineTruth) -> None:
    from hrt_gui.machine.truth import default_truth_path

    text = default_truth_path().read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[valve]", "[valve]\nbogus = 1.0"))
    with pytest.raises(InputError, match="bogus"):
        MachineTruth.from_toml(bad)
    with pytest.raises(InputError, match="M"):
        truth.replace(M=-1.0)


def test_log_rate_other_than_drive_rate(vm: VirtualMachine) -> None:
    drive = DriveSignal.uniform(np.full(251, 1.0), 5_000.0)
    record = vm.run(drive, log_rate_Hz=20_000.0)
    assert record.sample_rate_Hz == pytest.approx(20_000.0)
    assert record.time_s[-1] == pytest.approx(drive.time_s[-1])
    np.testing.assert_allclose(record.drive_V, 1.0)


def test_plain_python_fallback_gives_the_same_result(vm: VirtualMachine) -> None:
    # Without numba (HRT_DISABLE_JIT=1) the same functions run as plain Python.
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from hrt_gui._jit import HAVE_NUMBA\n"
        "from hrt_gui.machine import VirtualMachine\n"
        "from hrt_gui.record import DriveSignal\n"
        "assert not HAVE_NUMBA\n"
        "sim = VirtualMachine.default().simulate(DriveSignal.uniform(np.full(41, 2.0), 1e4))\n"
        "print(repr(float(sim.channels['velocity_m_s'][-1])))\n"
    )
    env = {**__import__("os").environ, "HRT_DISABLE_JIT": "1"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    jit = vm.simulate(DriveSignal.uniform(np.full(41, 2.0), 1e4)).channels["velocity_m_s"][-1]
    assert float(out.stdout) == pytest.approx(jit, rel=1e-9, abs=1e-12)
