"""Linearised actuator model (eq. 9–16, 20) against the nonlinear model (eq. 29–31).

References: (1) a central-difference Jacobian of the nonlinear right-hand side at a
steady operating point (a finite-difference linearisation, independent of the paper's
algebra); (2) small-step responses of the nonlinear simulation itself.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import signal

from hrt_gui.model.linear import flow_gain, linearise, pressure_gain, steady_pressures
from hrt_gui.model.nonlinear import make_rhs, simulate_nonlinear


def _operating_point(params, velocity_m_s: float, force_N: float) -> tuple[float, np.ndarray]:
    """Spool (eq. 7) and state (eq. 6) of steady motion at mid stroke."""
    spool = (velocity_m_s * params.area + force_N / params.area * params.cl) / (
        params.Kv * flow_gain(params, force_N)
    )
    P1, P2 = steady_pressures(params, force_N)
    return spool, np.array([P1, P2, 0.0, velocity_m_s, spool, 0.0])


def _fd_transfer(params, velocity_m_s: float, force_N: float, s: np.ndarray):
    """u/x and u/f from a finite-difference Jacobian of the nonlinear model."""
    spool, state = _operating_point(params, velocity_m_s, force_N)
    n = 4
    drive = np.full(n, spool * params.drive_full_scale)

    def f(x: np.ndarray, force: float) -> np.ndarray:
        rhs = make_rhs(params, drive, np.full(n, force), 1e-4)
        return rhs(0.0, x)[[0, 1, 3]]  # P1, P2, U (Y enters only via V, zero at steady state)

    assert np.max(np.abs(f(state, force_N)) * [1e-7, 1e-7, 1e-3]) < 1e-6  # steady indeed
    steps = {0: 1.0, 1: 1.0, 3: 1e-6, 4: 1e-7}
    columns = {}
    for index, h in steps.items():
        up, down = state.copy(), state.copy()
        up[index] += h
        down[index] -= h
        columns[index] = (f(up, force_N) - f(down, force_N)) / (2 * h)
    jac = np.column_stack([columns[0], columns[1], columns[3]])
    b_x = columns[4]
    b_f = (f(state, force_N + 10.0) - f(state, force_N - 10.0)) / 20.0
    c = np.array([0.0, 0.0, 1.0])
    gx = np.array([c @ np.linalg.solve(si * np.eye(3) - jac, b_x) for si in s])
    gf = np.array([c @ np.linalg.solve(si * np.eye(3) - jac, b_f) for si in s])
    return gx, gf


@pytest.mark.parametrize(("velocity", "force"), [(5.0, 0.0), (2.5, 30e3), (12.0, 0.0)])
def test_eq10_matches_finite_difference_linearisation(machine, velocity, force) -> None:
    params = dataclasses.replace(machine, d_acc=0.0, cl=2e-12)  # eq. 10 has constant Ps
    s = 1j * np.array([50.0, 500.0, 1400.0, 5000.0])
    gx, gf = _fd_transfer(params, velocity, force, s)
    # Eq. 10 with C_x, C_p from eq. 9 / 20 (Kv·C_x is the flow per unit normalised spool).
    k, A, M, cl = params.stiffness, params.area, params.M, params.cl
    cx = params.Kv * flow_gain(params, force)
    cp = pressure_gain(params, velocity, force)
    den = s**2 + k * (cp + 2 * cl) * s + 2 * k * A**2 / M
    # For a symmetric actuator at centre eq. 10 is the exact linearisation, so only the
    # finite-difference error (~1e-9 here) separates the two: a tight tolerance.
    np.testing.assert_allclose(gx, 2 * k * A * cx / M / den, rtol=1e-6)
    np.testing.assert_allclose(gf, -(s + k * (cp + 2 * cl)) / M / den, rtol=1e-6)


def test_eq16_normalised_form_matches_at_zero_force(machine) -> None:
    params = dataclasses.replace(machine, d_acc=0.0)
    velocity = 5.0
    s = 1j * np.array([100.0, 1000.0, 2000.0])
    gx, gf = _fd_transfer(params, velocity, 0.0, s)
    lin = linearise(params, velocity)  # ω₂, ζ₂ from eq. 15
    w, z = lin.omega2_rad_s, lin.zeta2
    den = s**2 + 2 * z * w * s + w**2
    xv_per_x = params.Kv * flow_gain(params, 0.0) / params.area  # eq. 13
    np.testing.assert_allclose(gx / xv_per_x, w**2 / den, rtol=1e-6)
    np.testing.assert_allclose(gf, -(s + 2 * z * w) / params.M / den, rtol=1e-6)


def test_small_drive_step_of_nonlinear_model_follows_the_linear_model(machine) -> None:
    # Ten times the oil volume and bulk modulus: same stiffness k = B/V, so the same ω₂,
    # but a chamber volume that hardly changes over the few centimetres travelled, as
    # the centre-position linearisation assumes; constant supply pressure (eq. 10).
    params = dataclasses.replace(
        machine, V10=10 * machine.V10, V20=10 * machine.V20, B=10 * machine.B, d_acc=0.0
    )
    velocity, ts, n = 5.0, 1e-5, 1200
    spool, _ = _operating_point(params, velocity, 0.0)
    w0 = spool * params.drive_full_scale
    drive = np.full(n, w0)
    drive[100:] *= 1.01  # +1 % step at 1 ms
    response = simulate_nonlinear(
        params, drive, np.zeros(n), ts, initial_position_m=-0.03, initial_velocity_m_s=velocity
    )
    nonlinear_step = response.velocity_m_s - velocity
    # Linear model: valve (eq. 4) then actuator (eq. 16), delay applied as a time shift.
    lin = linearise(params, velocity)
    valve = signal.TransferFunction(
        [params.omega1**2], [1, 2 * params.zeta1 * params.omega1, params.omega1**2]
    )
    actuator = signal.TransferFunction(
        [lin.omega2_rad_s**2], [1, 2 * lin.zeta2 * lin.omega2_rad_s, lin.omega2_rad_s**2]
    )
    t = np.arange(n) * ts
    xv_step = 0.01 * velocity  # eq. 13: x_v in velocity units
    _, x, _ = signal.lsim(valve, np.where(t >= 100 * ts + params.delay, xv_step, 0.0), t)
    _, linear_step, _ = signal.lsim(actuator, x, t)
    error = np.max(np.abs(nonlinear_step - linear_step))
    # Measured 0.24 %: what remains is the second-order (quadratic) part of the response.
    assert error < 0.02 * np.max(np.abs(linear_step))
