"""The identified plant model of Figure 3 coupled with a displacement-indexed specimen.

:func:`hrt_gui.model.linear_plant.simulate_linear` takes the force as an input. For a
forecast of the *next* test the force is not known: it depends on where the piston is
(the grips take the specimen at a position, the specimen breaks at an elongation). This
module runs the same discrete model sample by sample with the force taken from a
:class:`~hrt_gui.learning.alignment.events.SpecimenMap` at the forecast position:

* ``D(z) = z^{-T_d}`` (eq. 24–25), valve ``V(z)`` (eq. 23), calibration table (eq. 13),
  load factor ``r(c₁F)`` (eq. 18–19), force path (eq. 16, 21), actuator ``A(z)`` (eq. 22)
  — term by term the recursion of ``simulate_linear``;
* position ``Y[i+1] = Y[i] + T_s·u[i]``, and the specimen force of sample ``i`` read from
  the map at ``Y_base[i] + Y[i]``. ``Y_base`` is the measured position minus the model's
  own position along the measured test, so that along the measured drive the forecast
  position *is* the measured one (model-error correction: what the model gets wrong
  about the run-up is taken from the measurement, only the *change* comes from the model).

The state after every sample is kept so that a Jacobian column (one drive sample
perturbed) restarts where that perturbation first arrives, ``T_d`` samples later.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hrt_gui._jit import njit
from hrt_gui.learning.alignment.events import SpecimenMap
from hrt_gui.model.discrete import delay_samples, pole_mapped
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import FloatArray

#: Columns of the state array: x[i-1], x[i-2], u[i-1], u[i-2], Y[i], F[i-1], Ymax, broken.
N_STATE = 8
#: Names of :attr:`CoupledModel.coefficients`, in the order the compiled loop unpacks them.
COEFFICIENT_NAMES = (
    "sample_time_s",
    "c1_per_area_pressure",
    "damping_rate",
    "mass_omega2_sq",
    "break_position_m",
    "unload_stiffness_N_m",
    "spool_rate_V_s",
    "area_pressure_N",
    "break_split",
)
_C = {name: index for index, name in enumerate(COEFFICIENT_NAMES)}


@njit
def _segment(x: float, xs: FloatArray) -> int:
    """Index ``k`` with ``xs[k] <= x < xs[k+1]`` by bisection (``xs[0] < x < xs[-1]``)."""
    lo, hi = 0, xs.size - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@njit
def _table(x: float, xs: FloatArray, ys: FloatArray) -> float:
    """Piecewise-linear table, extrapolated with the end segments (the calibration table)."""
    n = xs.size
    if x <= xs[0]:
        k = 0
    elif x >= xs[n - 1]:
        k = n - 2
    else:
        k = _segment(x, xs)
    return ys[k] + (ys[k + 1] - ys[k]) * (x - xs[k]) / (xs[k + 1] - xs[k])


@njit
def _map_force(y: float, ys: FloatArray, fs: FloatArray) -> float:
    """Loading curve of the specimen map (0 before the grip, last value at the end)."""
    n = ys.size
    if y <= ys[0]:
        return 0.0
    if y >= ys[n - 1]:
        return fs[n - 1]
    k = _segment(y, ys)
    return fs[k] + (fs[k + 1] - fs[k]) * (y - ys[k]) / (ys[k + 1] - ys[k])


@njit
def specimen_force(
    yp: float,
    y_max: float,
    broken: float,
    y_break: float,
    k_unload: float,
    map_y: FloatArray,
    map_f: FloatArray,
    split: float,
) -> tuple[float, float, float]:
    """Specimen force at position ``yp`` from the map; returns ``(force, y_max, broken)``.

    Loading follows the map at the largest position reached (``y_max``), unloading the
    unload stiffness below it; at ``y_break`` the specimen breaks for good. Shared by the
    linear and the nonlinear coupled plants.

    ``split`` (0 or 1, :attr:`~hrt_gui.learning.alignment.events.SpecimenMap.break_split`):
    with 1 the sample at which the position passes ``y_break`` still carries the break
    load for the share of its step before the break, θ = (y_break − y_prev)/(yp − y_prev),
    so the forecast is continuous in the drive where the break moves by a sample; with 0
    the load drops at that sample.
    """
    if broken > 0.5:
        return 0.0, y_max, 1.0
    if yp >= y_break:
        f = 0.0
        if split > 0.0 and yp > y_max and y_max < y_break and math.isfinite(y_max):
            f = split * (y_break - y_max) / (yp - y_max) * _map_force(y_break, map_y, map_f)
        return f, y_max, 1.0
    if yp > y_max:
        y_max = yp
    f = _map_force(y_max, map_y, map_f) - k_unload * (y_max - yp)
    return (f if f > 0.0 else 0.0), y_max, broken


def run_buffers(
    drive_V: FloatArray,
    prescribed_N: FloatArray | None,
    stop: int | None,
    keep_states: bool,
    n_state: int,
) -> tuple[FloatArray, int, FloatArray, FloatArray, FloatArray, bool, FloatArray]:
    """Inputs and output arrays of a coupled run (shared by the linear and nonlinear models).

    Returns ``(drive, stop, position, force, states, use_map, prescribed)``: the force
    comes from the specimen map unless ``prescribed_N`` is given; ``states`` has one
    dummy row when the states are not kept.
    """
    drive = np.ascontiguousarray(drive_V, dtype=np.float64)
    n = drive.size
    stop = n if stop is None else stop
    states = np.zeros((n, n_state)) if keep_states else np.zeros((1, n_state))
    use_map = prescribed_N is None
    prescribed = np.zeros(n) if prescribed_N is None else np.asarray(prescribed_N, float)
    return drive, stop, np.zeros(n), np.zeros(n), states, use_map, prescribed


@njit
def simulate_coupled(
    drive: FloatArray,
    start: int,
    stop: int,
    state0: FloatArray,
    td: int,
    valve: FloatArray,
    actuator: FloatArray,
    cal_drive: FloatArray,
    cal_velocity: FloatArray,
    coefficients: FloatArray,
    y_base: FloatArray,
    map_y: FloatArray,
    map_f: FloatArray,
    prescribed: FloatArray,
    use_map: bool,
    position_out: FloatArray,
    force_out: FloatArray,
    states: FloatArray,
    keep_states: bool,
) -> None:
    """Run samples ``start..stop-1`` from ``state0`` (the state before sample ``start``).

    ``valve`` and ``actuator`` are ``(b, a1, a2)``; ``coefficients`` are
    ``(T_s, c₁/(A(Ps−Pr)), 2ζ₂ω₂, M·ω₂², break position, unload stiffness, largest spool
    rate in drive volts per second)``. With
    ``use_map`` false the force is ``prescribed`` (the measured test); otherwise it is read
    from the map at ``y_base + Y``. Writes position (model coordinates, before the
    sample's step) and force per sample, and the state before each sample if asked.
    """
    ts = coefficients[0]
    kr = coefficients[1]
    two_zw = coefficients[2]
    m_w2 = coefficients[3]
    y_break = coefficients[4]
    k_unload = coefficients[5]
    max_step = coefficients[6] * ts
    split = coefficients[8]
    x1, x2, u1, u2, y, f_prev, y_max, broken = (
        state0[0],
        state0[1],
        state0[2],
        state0[3],
        state0[4],
        state0[5],
        state0[6],
        state0[7],
    )
    n = drive.size
    for i in range(start, stop):
        if keep_states:
            states[i, 0] = x1
            states[i, 1] = x2
            states[i, 2] = u1
            states[i, 3] = u2
            states[i, 4] = y
            states[i, 5] = f_prev
            states[i, 6] = y_max
            states[i, 7] = broken
        # -- specimen force at the forecast position (displacement indexed)
        if use_map:
            f, y_max, broken = specimen_force(
                y_base[i] + y, y_max, broken, y_break, k_unload, map_y, map_f, split
            )
        else:
            f = prescribed[i]
        # -- D(z) and V(z), eq. 23-25 (drive before its first sample: 0 V, from rest)
        j = i - td
        w = drive[j] if j >= 0 and j < n else (drive[n - 1] if j >= n else 0.0)
        x = valve[0] * w - valve[1] * x1 - valve[2] * x2
        # Pilot-flow (slew) limit of the spool, when one is known: the spool cannot move
        # more than max_step per sample whatever eq. 4 asks for.
        if x > x1 + max_step:
            x = x1 + max_step
        elif x < x1 - max_step:
            x = x1 - max_step
        # -- calibration table, r(c1 F), force path: eq. 13, 16, 18-19, 21
        ratio = 1.0 - kr * f
        if ratio < 0.01:
            ratio = 0.01
        xv = _table(x, cal_drive, cal_velocity) * math.sqrt(ratio)
        xv -= ((f - f_prev) / ts + two_zw * f) / m_w2
        # -- A(z), eq. 22
        u = actuator[0] * xv - actuator[1] * u1 - actuator[2] * u2
        position_out[i] = y
        force_out[i] = f
        y += ts * u
        x2, x1 = x1, x
        u2, u1 = u1, u
        f_prev = f


@dataclass(frozen=True)
class CoupledModel:
    """The numbers :func:`simulate_coupled` needs, built once per iteration."""

    td: int
    valve: FloatArray
    actuator: FloatArray
    cal_drive: FloatArray
    cal_velocity: FloatArray
    coefficients: FloatArray
    map_y: FloatArray
    map_f: FloatArray

    @classmethod
    def build(
        cls,
        model: PlantModel,
        sample_time_s: float,
        operating_velocity_m_s: float,
        specimen: SpecimenMap,
        c1: float | None = None,
    ) -> CoupledModel:
        """Discretise the identified model at ``T_s`` (eq. 21–25) for one operating point."""
        machine = model.machine
        zeta2 = model.zeta2(operating_velocity_m_s)
        c1_value = model.c1_at(operating_velocity_m_s) if c1 is None else float(c1)
        v = pole_mapped(model.omega1, model.zeta1, sample_time_s)
        a = pole_mapped(model.omega2, zeta2, sample_time_s)
        values = {
            "sample_time_s": sample_time_s,
            "c1_per_area_pressure": c1_value / (machine.area * machine.pressure_drop),
            "damping_rate": 2.0 * zeta2 * model.omega2,
            "mass_omega2_sq": machine.M * model.omega2**2,
            "break_position_m": specimen.break_position_m,
            "unload_stiffness_N_m": specimen.unload_stiffness_N_m,
            "spool_rate_V_s": model.spool_rate_per_s * machine.drive_full_scale,
            "area_pressure_N": machine.area * machine.pressure_drop,
            "break_split": specimen.break_split,
        }
        coefficients = np.array([values[name] for name in COEFFICIENT_NAMES])
        return cls(
            td=delay_samples(model.delay, sample_time_s),
            valve=np.array([v.b, v.a1, v.a2]),
            actuator=np.array([a.b, a.a1, a.a2]),
            cal_drive=np.ascontiguousarray(model.calibration.drive_V, dtype=np.float64),
            cal_velocity=np.ascontiguousarray(model.calibration.velocity_m_s, dtype=np.float64),
            coefficients=coefficients,
            map_y=np.ascontiguousarray(specimen.position_m, dtype=np.float64),
            map_f=np.ascontiguousarray(specimen.force_N, dtype=np.float64),
        )

    @property
    def c1(self) -> float:
        """The load influence factor in use (eq. 19)."""
        return float(self.coefficients[_C["c1_per_area_pressure"]] * self.area_pressure)

    @property
    def area_pressure(self) -> float:
        """``A (Ps − Pr)``, N (stored alongside for :meth:`with_parameters`)."""
        return float(self.coefficients[_C["area_pressure_N"]])

    @property
    def spool_rate_V_s(self) -> float:
        """The spool rate limit, drive volts per second (``inf``: none)."""
        return float(self.coefficients[_C["spool_rate_V_s"]])

    def with_parameters(self, *, c1: float, spool_rate_V_s: float) -> CoupledModel:
        """The same model with another c₁ and spool rate limit (V/s, ``inf`` for none)."""
        coefficients = self.coefficients.copy()
        coefficients[_C["c1_per_area_pressure"]] = c1 / self.area_pressure
        coefficients[_C["spool_rate_V_s"]] = spool_rate_V_s
        return replace(self, coefficients=coefficients)

    def with_delay_shift(self, samples: int, sample_time_s: float) -> CoupledModel:
        """The same plant with its dead time ``T_d`` moved by ``samples`` (not below 0)."""
        del sample_time_s  # the discrete delay is all there is
        return replace(self, td=max(0, self.td + samples))

    def with_specimen(self, specimen: SpecimenMap) -> CoupledModel:
        """The same plant with another specimen map."""
        coefficients = self.coefficients.copy()
        coefficients[_C["break_position_m"]] = specimen.break_position_m
        coefficients[_C["unload_stiffness_N_m"]] = specimen.unload_stiffness_N_m
        coefficients[_C["break_split"]] = specimen.break_split
        return replace(
            self,
            coefficients=coefficients,
            map_y=np.ascontiguousarray(specimen.position_m, dtype=np.float64),
            map_f=np.ascontiguousarray(specimen.force_N, dtype=np.float64),
        )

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
        """Simulate; returns (model position m, force N, states or None).

        Samples before ``start`` are left zero in the outputs.
        """
        drive, stop, position, force, states, use_map, prescribed = run_buffers(
            drive_V, prescribed_N, stop, keep_states, N_STATE
        )
        if state0 is None:
            state0 = np.zeros(N_STATE)
            state0[6] = -np.inf  # no elongation reached yet
        simulate_coupled(
            drive,
            start,
            stop,
            state0,
            self.td,
            self.valve,
            self.actuator,
            self.cal_drive,
            self.cal_velocity,
            self.coefficients,
            np.ascontiguousarray(y_base, dtype=np.float64),
            self.map_y,
            self.map_f,
            prescribed,
            use_map,
            position,
            force,
            states,
            keep_states,
        )
        return position, force, states if keep_states else None
