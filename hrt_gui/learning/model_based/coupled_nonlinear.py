"""The nonlinear model (eq. 1–4, 29–31) coupled with a displacement-indexed specimen.

The same role as :mod:`hrt_gui.learning.model_based.coupled_linear`, with the physics of Section 3.1
instead of the linearisation of Figure 3: under a 100 kN load the square-root orifice law
(eq. 3) takes most of the pressure drop away from the valve, which the load factor
``r(c₁F)`` of eq. 18 only approximates, and when the specimen breaks the pressure built
up to carry it throws the piston forward. Everything that can be identified is taken
from the identified model, the rest from the operator's machine description:

* valve ω₁, ζ₁, δ (eq. 4) — identified (square-wave step of Section 4.3);
* the zero-load gain — the identified calibration table, turned into a normalised spool
  opening with the description's ``Kv`` through eq. 13
  (``X = x_v · A / (Kv √((Ps − Pr)/2))``), so that the model reproduces the table;
* an effective bulk modulus from the identified ω₂ (eq. 15: ``ω₂² = 2kA²/M``,
  ``k = B/V`` with chamber 1's volume at the test position) and a leakage from the
  identified ζ₂₀ (eq. 15: ``ζ₂₀ = √(kMc_l²/(2A²))``). With both chambers of eq. 30 this
  plant rings at 0.85–0.93 ω₂ at the hit on the shipped machines, softer than ω₂ measured
  at mid stroke implies (1.01–1.09 ω₂). The stiffer plant fits the tests better but
  forecasts a change of drive worse and learns worse (docs/beyond-the-paper.md §6, "Two
  gaps in the nonlinear forecast plant"), so this one is kept;
* areas, mass, pressures, accumulator (eq. 31, ``Y`` from mid stroke as in the paper) —
  the description.

Integration: classical RK4 with :data:`SUBSTEPS` steps per drive sample (the step the
core model found accurate to ~1e-6 m/s, :mod:`hrt_gui.model.nonlinear`); the delayed drive
is interpolated linearly between samples (0 V before the first), the specimen force is
held over a sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hrt_gui._jit import njit
from hrt_gui.learning.alignment.events import SpecimenMap
from hrt_gui.learning.model_based.coupled_linear import _table, run_buffers, specimen_force
from hrt_gui.model.nonlinear import pressure_rates, valve_flows
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray

#: RK4 steps per drive sample.
SUBSTEPS = 5
#: State columns: P1, P2, Y, U, X, Ẋ, Ymax, broken.
N_STATE = 8
#: Names of :attr:`CoupledNonlinear.parameters`, in the order the compiled loop unpacks them.
PARAMETER_NAMES = (
    "A1",
    "A2",
    "M",
    "B",
    "V10",
    "V20",
    "Ps0",
    "Pr",
    "cl",
    "d_acc",
    "Kv",
    "omega1",
    "zeta1",
    "delay",
    "sample_time_s",
    "drive_full_scale",
    "inverse_zero_load_gain",
    "spool_rate",
    "start_position_m",
)
_P = {name: index for index, name in enumerate(PARAMETER_NAMES)}


@njit
def _delayed(drive: FloatArray, t: float, ts: float, delay: float) -> float:
    """Drive (V) at ``t − δ``: linear between samples, 0 V before the first, last held."""
    pos = (t - delay) / ts
    if pos <= 0.0:
        return 0.0 if pos < 0.0 else drive[0]
    n = drive.size
    i = int(pos)
    if i >= n - 1:
        return drive[n - 1]
    frac = pos - i
    return drive[i] + frac * (drive[i + 1] - drive[i])


@njit
def _derivatives(
    t: float,
    s: FloatArray,
    f: float,
    drive: FloatArray,
    p: FloatArray,
    cal_drive: FloatArray,
    cal_velocity: FloatArray,
    out: FloatArray,
) -> None:
    """eq. 4, 29–31 with the calibrated spool opening and a spool rate limit."""
    a1, a2, m, b, v10, v20, ps0, pr, cl, d_acc, kv = (
        p[0],
        p[1],
        p[2],
        p[3],
        p[4],
        p[5],
        p[6],
        p[7],
        p[8],
        p[9],
        p[10],
    )
    w1, z1, delay, ts, fs_v, x_gain, rate = p[11], p[12], p[13], p[14], p[15], p[16], p[17]
    p1, p2, y, u, x, xd = s[0], s[1], s[2], s[3], s[4], s[5]
    ps = ps0 - d_acc * y  # eq. 31
    opening = _table(x * fs_v, cal_drive, cal_velocity) * x_gain  # eq. 13 through the table
    q1, q2 = valve_flows(opening, p1, p2, ps, pr, kv)  # eq. 3
    out[0], out[1] = pressure_rates(a1, a2, b, v10, v20, cl, p1, p2, y, u, q1, q2)  # eq. 29a-b
    out[2] = u
    out[3] = (p1 * a1 - p2 * a2 - f) / m  # eq. 29c
    w = _delayed(drive, t, ts, delay) / fs_v
    xdd = w1 * w1 * (w - x) - 2.0 * z1 * w1 * xd  # eq. 4
    # Spool rate limit (pilot flow): the spool moves at the saturated rate, and the
    # rate state is pulled back to it (anti-windup) so it does not run away.
    moving = xd
    if moving > rate:
        moving = rate
    elif moving < -rate:
        moving = -rate
    out[4] = moving
    out[5] = xdd - 4.0 * w1 * (xd - moving)


@njit
def simulate_nonlinear_coupled(
    drive: FloatArray,
    start: int,
    stop: int,
    state0: FloatArray,
    p: FloatArray,
    cal_drive: FloatArray,
    cal_velocity: FloatArray,
    y_base: FloatArray,
    map_y: FloatArray,
    map_f: FloatArray,
    y_break: float,
    k_unload: float,
    break_split: float,
    prescribed: FloatArray,
    use_map: bool,
    position_out: FloatArray,
    force_out: FloatArray,
    states: FloatArray,
    keep_states: bool,
) -> None:
    """Samples ``start..stop-1`` from ``state0``; position relative to the start position."""
    ts = p[14]
    h = ts / 5.0
    s = state0[:6].copy()
    y_max = state0[6]
    broken = state0[7]
    y0 = p[18]
    k1 = np.empty(6)
    k2 = np.empty(6)
    k3 = np.empty(6)
    k4 = np.empty(6)
    tmp = np.empty(6)
    for i in range(start, stop):
        if keep_states:
            for c in range(6):
                states[i, c] = s[c]
            states[i, 6] = y_max
            states[i, 7] = broken
        y_rel = s[2] - y0
        if use_map:
            f, y_max, broken = specimen_force(
                y_base[i] + y_rel, y_max, broken, y_break, k_unload, map_y, map_f, break_split
            )
        else:
            f = prescribed[i]
        position_out[i] = y_rel
        force_out[i] = f
        for j in range(5):
            t = i * ts + j * h
            _derivatives(t, s, f, drive, p, cal_drive, cal_velocity, k1)
            for c in range(6):
                tmp[c] = s[c] + 0.5 * h * k1[c]
            _derivatives(t + 0.5 * h, tmp, f, drive, p, cal_drive, cal_velocity, k2)
            for c in range(6):
                tmp[c] = s[c] + 0.5 * h * k2[c]
            _derivatives(t + 0.5 * h, tmp, f, drive, p, cal_drive, cal_velocity, k3)
            for c in range(6):
                tmp[c] = s[c] + h * k3[c]
            _derivatives(t + h, tmp, f, drive, p, cal_drive, cal_velocity, k4)
            for c in range(6):
                s[c] += h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c])


@dataclass(frozen=True)
class CoupledNonlinear:
    """Nonlinear counterpart of :class:`~.coupled_linear.CoupledModel`."""

    td: int
    parameters: FloatArray
    cal_drive: FloatArray
    cal_velocity: FloatArray
    map_y: FloatArray
    map_f: FloatArray
    break_position_m: float
    unload_stiffness_N_m: float
    break_split: float = 0.0

    @classmethod
    def build(
        cls,
        model: PlantModel,
        sample_time_s: float,
        specimen: SpecimenMap,
        start_position_m: float,
    ) -> CoupledNonlinear:
        """Parameters from the identified model and the machine description (module doc)."""
        m = model.machine
        area = m.area
        volume = m.V10 + m.A1 * specimen.grip_position_m
        volume = volume if volume > 0.1 * m.V10 else m.V10
        # eq. 15: ω₂² = 2 k A² / M with k = B / V  →  B = ω₂² M V / (2 A²).
        bulk = model.omega2**2 * m.M * volume / (2.0 * area * area)
        k = bulk / volume
        # eq. 15: ζ₂₀ = sqrt(k M c_l² / (2 A²))  →  c_l = ζ₂₀ sqrt(2 A² / (k M)).
        leakage = model.zeta20 * math.sqrt(2.0 * area * area / (k * m.M))
        zero_load_gain = m.Kv / area * math.sqrt(max(m.pressure_drop, 1.0) / 2.0)  # eq. 13
        values = {
            "A1": m.A1,
            "A2": m.A2,
            "M": m.M,
            "B": bulk,
            "V10": m.V10,
            "V20": m.V20,
            "Ps0": m.Ps0,
            "Pr": m.Pr,
            "cl": leakage,
            "d_acc": m.d_acc,
            "Kv": m.Kv,
            "omega1": model.omega1,
            "zeta1": model.zeta1,
            "delay": model.delay,
            "sample_time_s": sample_time_s,
            "drive_full_scale": m.drive_full_scale,
            "inverse_zero_load_gain": 1.0 / zero_load_gain,
            "spool_rate": model.spool_rate_per_s,
            "start_position_m": start_position_m,
        }
        p = np.array([values[name] for name in PARAMETER_NAMES])
        return cls(
            td=max(0, math.floor(model.delay / sample_time_s) - 1),
            parameters=p,
            cal_drive=np.ascontiguousarray(model.calibration.drive_V, dtype=np.float64),
            cal_velocity=np.ascontiguousarray(model.calibration.velocity_m_s, dtype=np.float64),
            map_y=np.ascontiguousarray(specimen.position_m, dtype=np.float64),
            map_f=np.ascontiguousarray(specimen.force_N, dtype=np.float64),
            break_position_m=specimen.break_position_m,
            unload_stiffness_N_m=specimen.unload_stiffness_N_m,
            break_split=specimen.break_split,
        )

    @property
    def c1(self) -> float:
        """The nonlinear model carries the whole force on the oil (the c₁ = 1 of eq. 19)."""
        return 1.0

    @property
    def spool_rate_V_s(self) -> float:
        """The spool rate limit, drive volts per second (``inf``: none)."""
        return float(self.parameters[_P["spool_rate"]] * self.parameters[_P["drive_full_scale"]])

    def with_parameters(self, *, c1: float, spool_rate_V_s: float) -> CoupledNonlinear:
        """The same model with a spool rate limit (V/s); ``c1`` has no meaning here."""
        del c1
        p = self.parameters.copy()
        p[_P["spool_rate"]] = spool_rate_V_s / p[_P["drive_full_scale"]]
        return replace(self, parameters=p)

    def with_pressure_scale(self, scale: float) -> CoupledNonlinear:
        """The same plant with the pressure drop ``Ps − Pr`` times ``scale``.

        The zero-load gain of eq. 13 is scaled with it, so the spool opening read from the
        calibration still gives the calibrated velocity without load; what changes is how
        much of it a force takes away (``sqrt(1 − F/(A(Ps − Pr)))``, eq. 3), i.e. the stall
        force.
        """
        p = self.parameters.copy()
        drop = p[_P["Ps0"]] - p[_P["Pr"]]
        p[_P["Ps0"]] = p[_P["Pr"]] + scale * drop
        p[_P["inverse_zero_load_gain"]] /= math.sqrt(scale)
        return replace(self, parameters=p)

    def with_mass_scale(self, scale: float) -> CoupledNonlinear:
        """The same plant with the moving mass M times ``scale``, ω₂ and ζ₂₀ kept.

        eq. 15: ω₂² = 2 k A² / M and ζ₂₀ = sqrt(k M c_l² / (2 A²)) with k = B / V, so the
        bulk modulus scales with M and the leakage with 1 / M.
        """
        p = self.parameters.copy()
        p[_P["M"]] *= scale
        p[_P["B"]] *= scale
        p[_P["cl"]] /= scale
        return replace(self, parameters=p)

    def with_delay_shift(self, samples: int, sample_time_s: float) -> CoupledNonlinear:
        """The same plant with its valve dead time moved by ``samples`` sample times."""
        p = self.parameters.copy()
        p[_P["delay"]] = max(0.0, p[_P["delay"]] + samples * sample_time_s)
        return replace(self, parameters=p, td=max(0, self.td + min(samples, 0)))

    def with_specimen(self, specimen: SpecimenMap) -> CoupledNonlinear:
        """The same plant with another specimen map."""
        return replace(
            self,
            map_y=np.ascontiguousarray(specimen.position_m, dtype=np.float64),
            map_f=np.ascontiguousarray(specimen.force_N, dtype=np.float64),
            break_position_m=specimen.break_position_m,
            unload_stiffness_N_m=specimen.unload_stiffness_N_m,
            break_split=specimen.break_split,
        )

    def initial_state(self) -> FloatArray:
        """At rest at the start position, both chambers at mid pressure (eq. 6, F = 0)."""
        p = self.parameters
        s = np.zeros(N_STATE)
        s[0] = s[1] = 0.5 * (p[_P["Ps0"]] + p[_P["Pr"]])
        s[2] = p[_P["start_position_m"]]
        s[6] = -np.inf
        return s

    def run(
        self,
        drive_V: FloatArray,
        y_base: FloatArray,
        *,
        prescribed_N: FloatArray | None = None,
        start: int = 0,
        stop: int | None = None,
        state0: FloatArray | None = None,
        keep_states: bool = False,
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """Simulate; returns (position relative to the start m, force N, states or None)."""
        drive, stop, position, force, states, use_map, prescribed = run_buffers(
            drive_V, prescribed_N, stop, keep_states, N_STATE
        )
        simulate_nonlinear_coupled(
            drive,
            start,
            stop,
            self.initial_state() if state0 is None else state0,
            self.parameters,
            self.cal_drive,
            self.cal_velocity,
            np.ascontiguousarray(y_base, dtype=np.float64),
            self.map_y,
            self.map_f,
            self.break_position_m,
            self.unload_stiffness_N_m,
            self.break_split,
            prescribed,
            use_map,
            position,
            force,
            states,
            keep_states,
        )
        return position, force, states if keep_states else None
