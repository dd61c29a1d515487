"""The Figure 2 machine: loadable by name or path, and its file's comments tell the truth.

``hrt_gui/machine/data/figure2_machine.toml`` is a second shipped machine, a look-alike of
the real machine of the paper's Figure 2 (the default machine is calibrated to the paper's
Table 1 simulator). Its comments state the closed-form figures that motivated the values
(ω₂, sqrt(K M), ζ₂₁·U of eq. 15); these tests recompute them with the core's own eq. 15
(:mod:`hrt_gui.model.linear`) so a later edit of the values cannot leave stale comments.
"""

from __future__ import annotations

import math

import pytest

from hrt_gui.errors import InputError
from hrt_gui.machine import VirtualMachine
from hrt_gui.machine.procedures import FIGURE2_VELOCITY_M_S, figure2_test
from hrt_gui.machine.truth import MachineTruth, default_truth_path, shipped_truth_path
from hrt_gui.model.linear import actuator_omega2, actuator_zeta20, actuator_zeta21
from hrt_gui.model.parameters import MachineParameters


def core_parameters(truth: MachineTruth) -> MachineParameters:
    """The truth in the core's datasheet format (test-side mapping, linearised supply)."""
    return MachineParameters.from_dict(
        {
            "A1": truth.A1,
            "A2": truth.A2,
            "M": truth.M,
            "B": truth.B,
            "V10": truth.V10,
            "V20": truth.V20,
            "Ps0": truth.Ps0,
            "Pr": truth.Pr,
            "cl": truth.cl,
            # dPs/dY of the adiabatic accumulator at Ps0 (eq. 31 is its linearisation).
            "d_acc": truth.polytropic_exponent * truth.Ps0 * truth.A1 / truth.gas_volume,
            "Kv": truth.Kv,
            "drive_full_scale": truth.drive_full_scale,
            "delay": truth.delay,
            "omega1": truth.omega1,
            "zeta1": truth.zeta1,
        }
    )


def impedance(params: MachineParameters) -> float:
    """sqrt(K M) with K = M ω₂² the oil-column stiffness (eq. 15), N s/m."""
    return params.M * actuator_omega2(params)


def test_loads_by_name_and_by_path() -> None:
    by_name = VirtualMachine.from_file("figure2")
    by_path = VirtualMachine.from_file(shipped_truth_path("figure2"))
    assert by_name.name == by_path.name == VirtualMachine.figure2().name
    assert "Figure 2" in by_name.name
    assert VirtualMachine.shipped("default").name == VirtualMachine.default().name
    with pytest.raises(InputError, match="no shipped machine 'bogus'"):
        VirtualMachine.shipped("bogus")


def test_the_file_comments_match_eq_15() -> None:
    params = core_parameters(MachineTruth.from_toml(shipped_truth_path("figure2")))
    # The comments of V10: w2 = 616 rad/s (98 Hz), sqrt(K M) = 13.6 kN s/m,
    # zeta21 U = 0.12 at 4 m/s; of cl: zeta20 ~ 0.004.
    assert actuator_omega2(params) == pytest.approx(616.0, rel=0.01)
    assert actuator_omega2(params) / (2 * math.pi) == pytest.approx(98.0, rel=0.01)
    assert impedance(params) == pytest.approx(13.6e3, rel=0.01)
    assert actuator_zeta21(params) * FIGURE2_VELOCITY_M_S == pytest.approx(0.12, abs=0.005)
    assert actuator_zeta20(params) == pytest.approx(0.004, abs=0.001)
    # The header's design rule: dip ~ F / sqrt(K M) ~ 1.1 m/s at 15 kN, a quarter period
    # ~2.5 ms; the Table 1 machine's impedance is ~34 kN s/m (a dip of ~0.45 m/s).
    assert 15e3 / impedance(params) == pytest.approx(1.1, abs=0.05)
    assert math.pi / (2 * actuator_omega2(params)) == pytest.approx(2.55e-3, rel=0.02)
    table1 = core_parameters(MachineTruth.from_toml(default_truth_path()))
    assert impedance(table1) == pytest.approx(34e3, rel=0.02)
    # Stall force 275 bar x 40 cm^2 = 110 kN: a 100 kN-class machine.
    assert params.area * params.pressure_drop == pytest.approx(110e3, rel=0.001)


def test_the_constant_drive_comes_from_this_machines_calibration() -> None:
    figure2 = VirtualMachine.figure2()
    record = figure2_test(seed=0)
    expected = figure2.constant_drive(FIGURE2_VELOCITY_M_S, 0.07).drive_V
    assert record.drive_V == pytest.approx(expected)
    # ... which is not the Table 1 machine's drive for the same velocity (other valve).
    other = VirtualMachine.default().constant_drive(FIGURE2_VELOCITY_M_S, 0.07).drive_V[0]
    assert abs(record.drive_V[0] - other) > 0.3
    # The calibration is right for this machine: the settled run-up just before the hit
    # averages the target velocity (drift and residual oscillation within 3 %).
    t, y = record.time_s, record.position_m
    before = (t > 0.038) & (t < 0.043)
    mean_velocity = (y[before][-1] - y[before][0]) / (t[before][-1] - t[before][0])
    assert mean_velocity == pytest.approx(FIGURE2_VELOCITY_M_S, rel=0.03)
