"""The virtual machine's equations of motion and their fixed-step integrator.

The plant is the paper's nonlinear model (eq. 1–4 with both spool signs, chamber volumes
eq. 30) extended by what the paper's Section 6 simulator adds — "limited valve slew rate,
spool hysteresis, adiabatic accumulator discharging, as well as load cell and frame
dynamics" — and by what a real machine has besides: valve overlap and centre leakage,
spool travel limit, cylinder friction, end-of-stroke bump stops, the slack adaptor that
takes the specimen only after the run-up, cavitation floor and pump recharge.

Everything is written as one ODE system ``ds/dt = rhs(t, s)`` over 14 continuous states,
so that the same right-hand side can be integrated both by the compiled fixed-step RK4
(:func:`integrate`) and, for the benchmark, by ``scipy.integrate.solve_ivp``.
Discontinuous elements are expressed as fast first-order states instead of logic on
stored history: the play operator of the spool hysteresis, the viscoplastic return of
the specimen to its yield surface, and the fracture as a damage state that, once started,
runs to 1 within :data:`~hrt_gui.machine.specimens.FRACTURE_TIME_S`.

State vector ``s``: 0 spool X, 1 spool rate command, 2 hysteresis output, 3 P1, 4 P2,
5 oil volume delivered by the accumulator, 6 piston Y, 7 piston U, 8 fixed grip z,
9 its velocity, 10 crosshead z_f, 11 its velocity, 12 plastic elongation, 13 damage.
"""

from __future__ import annotations

import math

import numpy as np

from hrt_gui._jit import njit
from hrt_gui.machine.specimens import (
    S_EB,
    S_FY0,
    S_HK,
    S_KS,
    S_PRESENT,
    S_RATEEXP,
    S_RATEON,
    S_RATEREF,
    S_RESID,
    S_TAUF,
    S_TAUP,
    S_YGRIP,
)
from hrt_gui.machine.truth import (
    P_A1,
    P_A2,
    P_B,
    P_BVISC,
    P_CBS,
    P_CF,
    P_CL,
    P_CLC,
    P_CVL,
    P_DELAY,
    P_FC,
    P_FS,
    P_HYST,
    P_KAPPA,
    P_KBS,
    P_KF,
    P_KLC,
    P_KV,
    P_M,
    P_MF,
    P_MG,
    P_OVERLAP,
    P_PBAND,
    P_PLAM,
    P_PMIN,
    P_PR,
    P_PS0,
    P_QPUMP,
    P_SLEW,
    P_TAUH,
    P_V10,
    P_V20,
    P_VEPS,
    P_VG0,
    P_W1,
    P_XMAX,
    P_YSTOP,
    P_Z1,
)
from hrt_gui.record import FloatArray

N_STATES = 14
#: Logged channels of :func:`integrate`, in column order.
CHANNELS = (
    "position_m",
    "velocity_m_s",
    "acceleration_m_s2",
    "load_cell_N",
    "P1_Pa",
    "P2_Pa",
    "spool",
    "supply_Pa",
    "specimen_N",
    "damage",
)
N_CHANNELS = len(CHANNELS)
N_AUX = 4  # load-cell force, specimen force, supply pressure, piston acceleration


@njit
def _orifice(kv_x: float, dp: float, p_lam: float) -> float:
    """Turbulent orifice flow ``Kv·X·sqrt(ΔP)`` (eq. 3), laminar (linear) below ``p_lam``.

    The linear region keeps ``dQ/dΔP`` finite at ΔP = 0, which a fixed-step integrator
    needs; at ``p_lam`` both branches give the same flow.
    """
    if dp >= p_lam:
        return kv_x * math.sqrt(dp)
    if dp <= -p_lam:
        return -kv_x * math.sqrt(-dp)
    return kv_x * dp / math.sqrt(p_lam)


@njit
def drive_at(t: float, drive: FloatArray, drive_dt: float) -> float:
    """Drive (V) at ``t``: linear between samples, 0 V before the start (hold), last value after."""
    if t <= 0.0:
        return 0.0
    pos = t / drive_dt
    i = int(pos)
    n = drive.size
    if i >= n - 1:
        return drive[n - 1]
    frac = pos - i
    return drive[i] + frac * (drive[i + 1] - drive[i])


@njit
def rhs(
    t: float,
    s: FloatArray,
    pm: FloatArray,
    ps: FloatArray,
    drive: FloatArray,
    drive_dt: float,
    ds: FloatArray,
    aux: FloatArray,
) -> None:
    """Time derivative ``ds`` of the state ``s`` at time ``t`` (in place); ``aux`` gets forces."""
    x, xr, h = s[0], s[1], s[2]
    p1, p2, vdel = s[3], s[4], s[5]
    y, u = s[6], s[7]
    z, zd, zf, zfd = s[8], s[9], s[10], s[11]
    ep, dmg = s[12], s[13]

    # -- valve: delay δ, hysteresis, second-order spool with slew and travel limits (eq. 4)
    w = drive_at(t - pm[P_DELAY], drive, drive_dt) / pm[P_FS]
    half = 0.5 * pm[P_HYST]
    dev = w - h
    if dev > half:
        ds[2] = (dev - half) / pm[P_TAUH]
    elif dev < -half:
        ds[2] = (dev + half) / pm[P_TAUH]
    else:
        ds[2] = 0.0
    w1 = pm[P_W1]
    slew = pm[P_SLEW]
    # The spool rate command xr follows eq. 4's second-order dynamics; the spool itself
    # moves with that rate clipped to the pilot-flow (slew) limit.
    rate = min(max(xr, -slew), slew)
    ds[1] = w1 * w1 * (h - x) - 2.0 * pm[P_Z1] * w1 * xr - 4.0 * w1 * (xr - rate)
    xmax = pm[P_XMAX]
    if (x >= xmax and rate > 0.0) or (x <= -xmax and rate < 0.0):
        rate = 0.0
    ds[0] = rate
    ov = pm[P_OVERLAP]
    if x > ov:
        xe = (x - ov) / (1.0 - ov)
    elif x < -ov:
        xe = (x + ov) / (1.0 - ov)
    else:
        xe = 0.0
    xe = min(max(xe, -xmax), xmax)

    # -- supply: adiabatic accumulator (replaces the linear eq. 31) with pump recharge
    vg0 = pm[P_VG0]
    pss = pm[P_PS0] * (vg0 / (vg0 + vdel)) ** pm[P_KAPPA]
    pr = pm[P_PR]
    kv = pm[P_KV]
    plam = pm[P_PLAM]
    if xe >= 0.0:  # supply -> chamber 1, chamber 2 -> return (eq. 3a, 3b)
        q1 = _orifice(kv * xe, pss - p1, plam)
        q2 = _orifice(kv * xe, p2 - pr, plam)
        qs = q1
    else:  # chamber 1 -> return, supply -> chamber 2 (the "analogous" negative branch)
        q1 = _orifice(kv * xe, p1 - pr, plam)
        q2 = _orifice(kv * xe, pss - p2, plam)
        qs = -q2
    cvl = pm[P_CVL]
    ql1 = cvl * (pss - p1) - cvl * (p1 - pr)
    ql2 = cvl * (pss - p2) - cvl * (p2 - pr)
    qs += cvl * (pss - p1) + cvl * (pss - p2)
    pump = pm[P_QPUMP] * min(max((pm[P_PS0] - pss) / pm[P_PBAND], 0.0), 1.0)
    ds[5] = qs - pump

    # -- chambers (eq. 2, 29a, 29b) with displacement-dependent volumes (eq. 30)
    a1, a2 = pm[P_A1], pm[P_A2]
    v1 = pm[P_V10] + a1 * y
    v2 = pm[P_V20] - a2 * y
    leak = pm[P_CL] * (p1 - p2)
    dp1 = pm[P_B] / v1 * (q1 + ql1 - a1 * u - leak)
    dp2 = pm[P_B] / v2 * (-q2 + ql2 + a2 * u + leak)
    pmin = pm[P_PMIN]
    if p1 <= pmin and dp1 < 0.0:  # cavitation: the pressure cannot fall further
        dp1 = 0.0
    if p2 <= pmin and dp2 < 0.0:
        dp2 = 0.0
    ds[3] = dp1
    ds[4] = dp2

    # -- specimen between moving grip (on the piston) and fixed grip (on the load cell)
    fs = 0.0
    ds[12] = 0.0
    ds[13] = 0.0
    if ps[S_PRESENT] > 0.0:
        e = y - ps[S_YGRIP] - z
        de = u - zd
        ks = ps[S_KS]
        el = e - ep
        fel = ks * el if el > 0.0 else 0.0
        factor = 1.0
        if ps[S_RATEON] > 0.0 and de > 0.0:
            factor = 1.0 + (de / ps[S_RATEREF]) ** ps[S_RATEEXP]
        hk = ps[S_HK]
        fy = (ps[S_FY0] + hk * ep) * factor
        if el > 0.0 and fel >= fy:
            # Consistency (rate-independent plastic flow) plus a short viscoplastic return
            # so that the force stays on the yield surface under a fixed step.
            dep = (fel - fy) / (ks * ps[S_TAUP])
            if de > 0.0:
                dep += de * ks / (ks + hk * factor)
            ds[12] = dep
        if dmg > 0.0 or (e >= ps[S_EB] and fel > 0.0):
            ds[13] = (1.0 - dmg) / ps[S_TAUF]
        fs = fel * (1.0 - min(dmg, 1.0) * (1.0 - ps[S_RESID]))

    # -- piston force balance (eq. 1, 29c) with friction and bump stops
    ff = pm[P_FC] * math.tanh(u / pm[P_VEPS]) + pm[P_BVISC] * u
    ystop = pm[P_YSTOP]
    fbs = 0.0
    if y > ystop:
        fbs = max(pm[P_KBS] * (y - ystop) + pm[P_CBS] * u, 0.0)
    elif y < -ystop:
        fbs = min(pm[P_KBS] * (y + ystop) + pm[P_CBS] * u, 0.0)
    du = (p1 * a1 - p2 * a2 - fs - ff - fbs) / pm[P_M]
    ds[6] = u
    ds[7] = du

    # -- fixed grip on the load cell, load cell on the crosshead, crosshead on the frame
    flc = pm[P_KLC] * (z - zf) + pm[P_CLC] * (zd - zfd)
    ds[8] = zd
    ds[9] = (fs - flc) / pm[P_MG]
    ds[10] = zfd
    ds[11] = (flc - pm[P_KF] * zf - pm[P_CF] * zfd) / pm[P_MF]

    aux[0] = flc
    aux[1] = fs
    aux[2] = pss
    aux[3] = du


@njit
def integrate(
    s0: FloatArray,
    pm: FloatArray,
    ps: FloatArray,
    drive: FloatArray,
    drive_dt: float,
    n_log: int,
    log_dt: float,
    n_sub: int,
) -> FloatArray:
    """Classical RK4 at ``log_dt / n_sub`` from ``s0``, logging :data:`CHANNELS` every ``log_dt``.

    Returns
    -------
    numpy.ndarray
        ``(n_log, N_CHANNELS)``; row k is the state at ``t = k·log_dt``.
    """
    out = np.empty((n_log, N_CHANNELS))
    s = s0.copy()
    k1 = np.empty(N_STATES)
    k2 = np.empty(N_STATES)
    k3 = np.empty(N_STATES)
    k4 = np.empty(N_STATES)
    tmp = np.empty(N_STATES)
    aux = np.empty(N_AUX)
    junk = np.empty(N_AUX)
    dt = log_dt / n_sub
    for k in range(n_log):
        t0 = k * log_dt
        for j in range(n_sub):
            t = t0 + j * dt
            rhs(t, s, pm, ps, drive, drive_dt, k1, aux)
            if j == 0:
                out[k, 0] = s[6]
                out[k, 1] = s[7]
                out[k, 2] = aux[3]
                out[k, 3] = aux[0]
                out[k, 4] = s[3]
                out[k, 5] = s[4]
                out[k, 6] = s[0]
                out[k, 7] = aux[2]
                out[k, 8] = aux[1]
                out[k, 9] = s[13]
                if k == n_log - 1:
                    break
            for i in range(N_STATES):
                tmp[i] = s[i] + 0.5 * dt * k1[i]
            rhs(t + 0.5 * dt, tmp, pm, ps, drive, drive_dt, k2, junk)
            for i in range(N_STATES):
                tmp[i] = s[i] + 0.5 * dt * k2[i]
            rhs(t + 0.5 * dt, tmp, pm, ps, drive, drive_dt, k3, junk)
            for i in range(N_STATES):
                tmp[i] = s[i] + dt * k3[i]
            rhs(t + dt, tmp, pm, ps, drive, drive_dt, k4, junk)
            for i in range(N_STATES):
                s[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return out


@njit
def rhs_vector(
    t: float, s: FloatArray, pm: FloatArray, ps: FloatArray, drive: FloatArray, drive_dt: float
) -> FloatArray:
    """Allocating form of :func:`rhs` for ``scipy.integrate.solve_ivp`` (benchmark, tests)."""
    ds = np.empty(N_STATES)
    aux = np.empty(N_AUX)
    rhs(t, s, pm, ps, drive, drive_dt, ds, aux)
    return ds


def initial_state(pm: FloatArray, start_position_m: float) -> FloatArray:
    """At rest at ``start_position_m``, valve centred, chambers at mid pressure (eq. 6, F = 0)."""
    s = np.zeros(N_STATES)
    s[3] = s[4] = 0.5 * (pm[P_PS0] + pm[P_PR])
    s[6] = start_position_m
    return s
