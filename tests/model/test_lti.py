"""python-control LTI objects of the linear model (eq. 4, 14–16, 21–25) against closed forms."""

from __future__ import annotations

import cmath
from dataclasses import replace

import control
import numpy as np
import pytest

from hrt_gui.model.calibration import CalibrationTable
from hrt_gui.model.discrete import delay_samples, pole_mapped
from hrt_gui.model.linear import (
    actuator_omega2,
    actuator_zeta20,
    actuator_zeta21,
    calibration_gain,
    damping,
    force_factor,
    linearise,
)
from hrt_gui.model.linear_plant import simulate_linear
from hrt_gui.model.lti import (
    actuator_discrete_tf,
    actuator_tf,
    convergence_factor,
    drive_to_velocity_tf,
    frequency_response_Hz,
    linearisation_tf,
    matched,
    pole_mapped_tf,
    series,
    valve_discrete_tf,
    valve_tf,
)

TS = 1e-4


def _coefficients(system: control.TransferFunction, output: int = 0, input_: int = 0):
    num = np.trim_zeros(np.asarray(system.num[output][input_], float), "f")
    return num, np.asarray(system.den[output][input_], float)


@pytest.mark.parametrize("velocity", [0.0, 2.5, 5.0, 20.0])
def test_actuator_tf_is_eq_14_with_the_physical_coefficients(machine, velocity) -> None:
    """Reference: eq. 14 written out with k = B/V, A, M, Ps − Pr and c_l (no eq. 15)."""
    leaky = replace(machine, cl=1.5e-11)  # the datasheet has c_l = 0; eq. 14 has a c_l term
    k, a, m = leaky.stiffness, leaky.area, leaky.M
    damping_term = k * (a * velocity / leaky.pressure_drop + 2.0 * leaky.cl)
    den = [1.0, damping_term, 2.0 * k * a**2 / m]
    system = linearisation_tf(linearise(leaky, velocity))
    assert system.ninputs == 2 and system.noutputs == 1
    num_x, den_x = _coefficients(system, 0, 0)
    num_f, den_f = _coefficients(system, 0, 1)
    np.testing.assert_allclose(den_x, den, rtol=1e-12)
    np.testing.assert_allclose(den_f, den, rtol=1e-12)
    np.testing.assert_allclose(num_x, [2.0 * k * a**2 / m], rtol=1e-12)
    np.testing.assert_allclose(num_f, [-1.0 / m, -damping_term / m], rtol=1e-12)


def test_actuator_dc_gains_are_the_closed_forms_of_eq_16(machine) -> None:
    """At s = 0 eq. 16 gives u = x_v − 2ζ₂/(M ω₂)·f."""
    w2 = actuator_omega2(machine)
    z2 = damping(actuator_zeta20(machine), actuator_zeta21(machine), 5.0)
    gains = control.dcgain(actuator_tf(w2, z2, machine.M))
    np.testing.assert_allclose(np.ravel(gains), [1.0, -2.0 * z2 / (machine.M * w2)], rtol=1e-12)


def test_valve_tf_poles_gain_and_explicit_delay(machine) -> None:
    w1, z1 = machine.omega1, machine.zeta1
    valve = valve_tf(w1, z1)
    expected = -z1 * w1 + 1j * w1 * np.sqrt(1 - z1**2)  # closed form, 0 < ζ₁ < 1
    np.testing.assert_allclose(
        np.sort_complex(valve.poles()), np.sort_complex([expected.conjugate(), expected])
    )
    assert control.dcgain(valve) == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(ValueError, match="dead time"):
        valve_tf(w1, z1, delay_s=machine.delay)
    # Padé approximant of e^{-sδ} against the exact delay below the valve bandwidth.
    f = np.linspace(1.0, 150.0, 30)
    approx = frequency_response_Hz(valve_tf(w1, z1, machine.delay, pade_order=5), f)
    exact = frequency_response_Hz(valve, f) * np.exp(-2j * np.pi * f * machine.delay)
    np.testing.assert_allclose(approx, exact, rtol=1e-6)


def test_python_control_matched_leaves_the_pole_excess_as_a_delay() -> None:
    """python-control's convention, which :func:`matched` adapts to eq. 22–23."""
    w, z = 880.0, 0.7
    raw = control.sample_system(control.tf([w * w], [1, 2 * z * w, w * w]), TS, "matched")
    assert raw.zeros().size == 0  # no zeros at z = -1 for the two excess poles
    assert control.dcgain(raw) == pytest.approx(1.0, rel=1e-12)  # unity DC gain
    paper = pole_mapped_tf(w, z, TS)
    f = np.array([5.0, 100.0, 1000.0, 4000.0])
    zf = np.exp(2j * np.pi * f * TS)
    np.testing.assert_allclose(
        frequency_response_Hz(raw, f), zf**-2 * frequency_response_Hz(paper, f), rtol=1e-12
    )


def _grid(machine):
    w2 = actuator_omega2(machine)
    z2 = damping(max(actuator_zeta20(machine), 0.05), actuator_zeta21(machine), 5.0)
    # The datasheet machine's valve and actuator (eq. 4, 15 at the 5 m/s of Table 1), the
    # demo model's identified actuator (hrt_gui/data/demo_model.json), and a spread around.
    omegas = (machine.omega1, w2, 778.4789945518697, 1635.6396633279278, 200.0, 5000.0)
    zetas = (machine.zeta1, z2, 0.6888260282396936, 0.05, 1.0, 1.5)
    sample_times = (1e-5, 2e-5, 1e-4, 5e-4)
    return [(w, z, t) for w in omegas for z in zetas for t in sample_times]


def test_matched_agrees_with_the_fast_path_on_a_parameter_grid(machine) -> None:
    for omega, zeta, ts in _grid(machine):
        fast = pole_mapped(omega, zeta, ts)
        num, den = _coefficients(pole_mapped_tf(omega, zeta, ts))
        # b z²/(z² + a₁z + a₂), i.e. b/(1 + a₁z⁻¹ + a₂z⁻²)
        assert num.size == 3 and den.size == 3 and np.all(num[1:] == 0), (omega, zeta, ts)
        np.testing.assert_allclose(
            [num[0], den[1], den[2]], [fast.b, fast.a1, fast.a2], rtol=1e-9, err_msg=str(ts)
        )


@pytest.mark.parametrize(("omega", "zeta"), [(880.0, 0.7), (1400.0, 0.05), (500.0, 1.5)])
def test_matched_maps_poles_by_exp_sT_with_unity_gain(omega, zeta) -> None:
    root = cmath.sqrt(zeta * zeta - 1)
    poles = [cmath.exp((-zeta + sign * root) * omega * TS) for sign in (1, -1)]
    discrete = pole_mapped_tf(omega, zeta, TS)
    np.testing.assert_allclose(np.sort_complex(discrete.poles()), np.sort_complex(poles))
    assert control.dcgain(discrete) == pytest.approx(1.0, rel=1e-12)
    assert np.all(discrete.zeros() == 0)  # no finite zeros in z⁻¹ (eq. 22–23)


def test_matched_maps_a_zero_and_keeps_the_dc_gain() -> None:
    """Closed form: (s + a)/((s + p)(s + q)) → K (z − e^{−aT}) z/((z − e^{−pT})(z − e^{−qT}))."""
    a, p, q = 300.0, 800.0, 2000.0
    continuous = control.tf([1.0, a], np.polymul([1.0, p], [1.0, q]))
    discrete = matched(continuous, TS)
    ea, ep, eq = np.exp(-a * TS), np.exp(-p * TS), np.exp(-q * TS)
    gain = a / (p * q) * (1 - ep) * (1 - eq) / (1 - ea)
    f = np.array([0.0, 10.0, 500.0, 3000.0])
    z = np.exp(2j * np.pi * f * TS)
    expected = gain * (z - ea) * z / ((z - ep) * (z - eq))
    np.testing.assert_allclose(frequency_response_Hz(discrete, f), expected, rtol=1e-10)


def test_matched_refuses_what_it_cannot_discretise() -> None:
    with pytest.raises(ValueError, match="SISO"):
        matched(actuator_tf(1500.0, 0.3, 23.0), TS)
    with pytest.raises(ValueError, match="continuous"):
        matched(pole_mapped_tf(880.0, 0.7, TS), TS)


def _linear_table_model(plant_model):
    gain = calibration_gain(plant_model.machine)
    return plant_model.with_updates(calibration=CalibrationTable.linear(gain, 10.0), c1=0.0), gain


def test_discrete_models_simulate_like_simulate_linear(plant_model) -> None:
    """python-control's simulation of D·V·gain then [A, −A·E/ω₂²] (Figure 3, eq. 21–25)."""
    model, gain = _linear_table_model(plant_model)
    velocity, n = 5.0, 800
    rng = np.random.default_rng(7)
    drive = np.concatenate((np.zeros(20), np.cumsum(rng.normal(0, 0.2, n - 20))))
    force = np.interp(np.arange(n), [0, 300, 330, 500, 510, n], [0, 0, 50e3, 50e3, 0, 0])
    u = simulate_linear(model, drive, force, TS, velocity, initial_drive_V=0.0)
    valve = valve_discrete_tf(model.omega1, model.zeta1, model.delay, TS)
    xv = gain * control.forced_response(valve, U=drive).outputs
    actuator = actuator_discrete_tf(model.omega2, model.zeta2(velocity), model.machine.M, TS)
    # Superposition of the two inputs (python-control simulates MIMO transfer functions
    # only with Slycot).
    from_xv = control.forced_response(actuator[0, 0], U=xv).outputs
    from_force = control.forced_response(actuator[0, 1], U=force).outputs
    assert np.ptp(from_xv) > 1.0 and np.ptp(from_force) > 0.1  # both paths move the piston
    np.testing.assert_allclose(u, from_xv + from_force, atol=1e-9)


def test_valve_delay_is_the_rounded_integer_delay(plant_model) -> None:
    td = delay_samples(plant_model.delay, TS)
    valve = valve_discrete_tf(plant_model.omega1, plant_model.zeta1, plant_model.delay, TS)
    step = control.forced_response(valve, U=np.ones(40)).outputs
    assert td > 0
    assert np.all(step[:td] == 0.0) and step[td] > 0.0  # b at sample T_d: no further delay


def test_drive_to_velocity_tf_is_the_closed_form_of_figure_3(plant_model) -> None:
    """Reference: z^{−T_d}·b_v/((1 − e^{s₁T}z⁻¹)(1 − e^{s₂T}z⁻¹))·slope·r·(same for A)."""
    velocity, force, c1 = 2.5, 50e3, 0.6
    system = drive_to_velocity_tf(plant_model, TS, velocity, force, c1)
    machine = plant_model.machine

    def mapped(omega, zeta, z):
        root = cmath.sqrt(zeta * zeta - 1)
        p1, p2 = (cmath.exp((-zeta + s * root) * omega * TS) for s in (1, -1))
        return ((1 - p1) * (1 - p2)).real / ((1 - p1 / z) * (1 - p2 / z))

    f = np.array([1.0, 50.0, 300.0, 2000.0, 4900.0])
    z = np.exp(2j * np.pi * f * TS)
    slope = float(plant_model.calibration.slope(plant_model.calibration.drive(velocity)))
    r = float(force_factor(force, c1, machine.area, machine.pressure_drop))
    td = delay_samples(plant_model.delay, TS)
    expected = (
        z ** (-td)
        * mapped(plant_model.omega1, plant_model.zeta1, z)
        * slope
        * r
        * mapped(plant_model.omega2, plant_model.zeta2(velocity), z)
    )
    np.testing.assert_allclose(frequency_response_Hz(system, f), expected, rtol=1e-10)
    assert control.dcgain(system) == pytest.approx(slope * r, rel=1e-10)


def test_convergence_factor_of_the_exact_inverse_and_of_no_update(plant_model) -> None:
    system = drive_to_velocity_tf(plant_model, TS, 5.0)
    f = np.linspace(10.0, 4990.0, 40)
    g = frequency_response_Hz(system, f)
    np.testing.assert_allclose(convergence_factor(1.0 / g, system, f), 0.0, atol=1e-12)
    np.testing.assert_allclose(convergence_factor(np.zeros(f.size), system, f), 1.0)
    np.testing.assert_allclose(convergence_factor(0.5 / g, system, f), 0.5, rtol=1e-12)


def test_series_is_the_product_of_python_control_operators() -> None:
    parts = (pole_mapped_tf(880.0, 0.7, TS), pole_mapped_tf(1500.0, 0.3, TS))
    f = np.array([0.0, 20.0, 700.0, 4500.0])
    np.testing.assert_allclose(
        frequency_response_Hz(series(*parts, gain=0.3), f),
        frequency_response_Hz(0.3 * parts[0] * parts[1], f),
        rtol=1e-12,
    )
    with pytest.raises(ValueError, match="sampling time"):
        series(parts[0], pole_mapped_tf(880.0, 0.7, 2 * TS))
