"""Nonlinear forward model (eq. 1–4, 29–31) against independent references."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import integrate

from hrt_gui.errors import InputError
from hrt_gui.model.nonlinear import (
    LAMINAR_PA,
    initial_state,
    make_rhs,
    signed_root,
    simulate_nonlinear,
)

TS = 1e-4


def _test_inputs(n: int, drive_V: float, force_N: float) -> tuple[np.ndarray, np.ndarray]:
    """Drive step at 2 ms and a force plateau 43–46.7 ms (a Figure-2-like test)."""
    t = np.arange(n) * TS
    drive = np.where(t > 2e-3, drive_V, 0.0)
    force = np.interp(t, [0, 43e-3, 44e-3, 46.6e-3, 46.7e-3, 1.0], [0, 0, force_N, force_N, 0, 0])
    return drive, force


@pytest.mark.parametrize(
    ("drive_V", "stall_fraction", "start_m", "atol_u", "atol_p"),
    [
        (2.5, 0.4, -0.19, 1e-6, 20.0),  # X > 0, a Figure-2-like impact
        (-2.0, -0.75, 0.19, 1e-6, 20.0),  # X < 0, moving the other way
        # Beyond stall (force > A(Ps − Pr)): P1 rises above Ps, oil flows back into the
        # supply through the sign-preserving root and the piston reverses. The laminar
        # blend's kinks cost the fixed-step integrator a little accuracy here.
        (2.5, 1.25, -0.19, 1e-5, 500.0),
    ],
)
def test_matches_radau_on_the_same_equations(
    machine, drive_V, stall_fraction, start_m, atol_u, atol_p
) -> None:
    n = 701
    force_N = stall_fraction * machine.area * machine.pressure_drop
    drive, force = _test_inputs(n, drive_V, force_N)
    response = simulate_nonlinear(machine, drive, force, TS, initial_position_m=start_m)
    # Reference: scipy's implicit Radau IIA (an independent, adaptive, stiff integrator)
    # at tight tolerances on the same right-hand side.
    reference = integrate.solve_ivp(
        make_rhs(machine, drive, force, TS),
        (0.0, (n - 1) * TS),
        initial_state(machine, drive[0], force[0], start_m),
        method="Radau",
        rtol=1e-9,
        atol=[1e-2, 1e-2, 1e-11, 1e-9, 1e-11, 1e-8],
        t_eval=response.time_s,
    )
    assert reference.success
    assert np.sign(response.spool[-1]) == np.sign(drive_V)
    supply = machine.Ps0 - machine.d_acc * response.position_m  # eq. 31
    if stall_fraction > 1.0:
        assert np.max(response.P1_Pa - supply) > 5e5  # the reverse-flow branch was used
        assert np.min(response.velocity_m_s[430:480]) < 0
    np.testing.assert_allclose(response.velocity_m_s, reference.y[3], atol=atol_u)
    np.testing.assert_allclose(response.position_m, reference.y[2], atol=10 * atol_u * 1e-3)
    np.testing.assert_allclose(response.P1_Pa, reference.y[0], atol=atol_p)  # Pa, of ~1e7
    np.testing.assert_allclose(response.P2_Pa, reference.y[1], atol=atol_p)
    np.testing.assert_allclose(response.spool, reference.y[4], atol=1e-8)


def test_steady_velocity_matches_eq_7(machine) -> None:
    # Closed form eq. 7 at zero force: A U = Kv X sqrt((Ps - Pr)/2), with the supply
    # pressure of eq. 31 at the final position; no accumulator drop for this check.
    params = dataclasses.replace(machine, d_acc=0.0)
    n = 400
    drive = np.full(n, 4.0)
    response = simulate_nonlinear(params, drive, np.zeros(n), TS, initial_position_m=-0.18)
    expected = params.Kv * 0.4 * np.sqrt(0.5 * params.pressure_drop) / params.area
    assert response.velocity_m_s[-1] == pytest.approx(expected, rel=1e-4)


def test_signed_root_is_odd_continuous_and_exact_outside_the_blend() -> None:
    assert signed_root(4.0e6) == pytest.approx(2000.0)
    assert signed_root(-4.0e6) == pytest.approx(-2000.0)
    assert signed_root(0.0) == 0.0
    edge = LAMINAR_PA
    assert signed_root(edge * (1 - 1e-12)) == pytest.approx(np.sqrt(edge), rel=1e-9)
    assert signed_root(-0.5 * edge) == -signed_root(0.5 * edge)
    # Monotone through zero (reverse flow for a reversed pressure difference).
    values = [signed_root(d) for d in np.linspace(-2 * edge, 2 * edge, 101)]
    assert np.all(np.diff(values) > 0)


def test_leaving_the_stroke_is_refused(machine) -> None:
    n = 701
    drive = np.full(n, 2.5)
    with pytest.raises(InputError, match="left the stroke"):
        simulate_nonlinear(machine, drive, np.zeros(n), TS, initial_position_m=0.0)


def test_bad_inputs_are_refused(machine) -> None:
    with pytest.raises(InputError):
        simulate_nonlinear(machine, np.zeros(5), np.zeros(4), TS)
    with pytest.raises(InputError):
        simulate_nonlinear(machine, np.array([0.0, np.nan]), np.zeros(2), TS)
    with pytest.raises(InputError):
        simulate_nonlinear(machine, np.zeros(3), np.zeros(3), TS, method="euler")
