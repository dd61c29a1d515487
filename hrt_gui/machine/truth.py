"""The simulator's true machine parameters (private to :mod:`hrt_gui.machine`).

A truth file (``hrt_gui/machine/data/virtual_machine.toml`` for the default machine,
``figure2_machine.toml`` for the Figure 2 look-alike, or any file of the same schema) is
grouped in tables (``[actuator]``, ``[valve]``, ``[supply]``, ``[frame]``, ``[sensors]``,
``[test]``); every key name is unique across the tables, so the parameters are held flat in
:class:`MachineTruth`. Nothing outside the machine package reads this module or the
file: identification and learning only see :class:`~hrt_gui.record.Record` objects and
the operator's datasheet (a test enforces the boundary).

Every number is checked against :data:`TRUTH_RANGES` (SI units), wide enough for any
servo-hydraulic machine of the high-rate class, narrow enough that a typo like
``B = 1e-300`` or ``internal_step = 1e-12`` is refused by name before the simulator
turns it into an overflow or a run that never ends.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from hrt_gui.errors import InputError
from hrt_gui.record import FloatArray
from hrt_gui.validation import check_known_keys, check_number, loads_toml

#: A truth file is a few kB; anything much larger is not one.
_MAX_TOML_BYTES = 1024**2

SECTIONS = ("actuator", "valve", "supply", "frame", "sensors", "test")
_BOOLEAN = {"accelerometer", "velocity_sensor"}
_MAY_BE_ZERO = {
    "cl",
    "coulomb_friction",
    "viscous_friction",
    "hysteresis",
    "overlap",
    "centre_leakage",
    "pump_flow",
    "min_pressure",
    "lvdt_noise",
    "lvdt_resolution",
    "load_cell_noise",
    "load_cell_resolution",
    "accelerometer_noise",
    "velocity_noise",
    "delay",
    "load_cell_damping",
    "frame_damping",
    "bump_stop_damping",
}
_MAY_BE_NEGATIVE = {"start_position"}

#: ``key -> (low, high, unit)``: plausible range of each truth parameter.
TRUTH_RANGES: dict[str, tuple[float, float, str]] = {
    # actuator
    "A1": (1e-6, 1.0, "m^2"),
    "A2": (1e-6, 1.0, "m^2"),
    "M": (1e-3, 1e5, "kg"),
    "B": (1e6, 1e11, "Pa"),
    "half_stroke": (1e-3, 10.0, "m"),
    "V10": (1e-9, 10.0, "m^3"),
    "V20": (1e-9, 10.0, "m^3"),
    "cl": (0.0, 1e-6, "m^3/(s Pa)"),
    "coulomb_friction": (0.0, 1e6, "N"),
    "viscous_friction": (0.0, 1e8, "N s/m"),
    "friction_velocity": (1e-6, 10.0, "m/s"),
    "bump_stop_start": (1e-4, 10.0, "m"),
    "bump_stop_stiffness": (1.0, 1e12, "N/m"),
    "bump_stop_damping": (0.0, 1e9, "N s/m"),
    # valve
    "Kv": (1e-10, 1.0, "m^3/(s sqrt(Pa))"),
    "drive_full_scale": (1e-3, 1000.0, "V"),
    "delay": (0.0, 0.1, "s"),
    "omega1": (1.0, 1e6, "rad/s"),
    "zeta1": (1e-3, 100.0, "1"),
    "slew_rate": (1e-3, 1e6, "1/s"),
    "hysteresis": (0.0, 0.5, "1"),
    "overlap": (0.0, 0.5, "1"),
    "travel_limit": (1e-3, 10.0, "1"),
    "centre_leakage": (0.0, 1e-6, "m^3/(s Pa)"),
    "laminar_pressure": (1.0, 1e8, "Pa"),
    # supply
    "Ps0": (1e5, 1e9, "Pa"),
    "Pr": (0.0, 1e8, "Pa"),
    "gas_volume": (1e-6, 100.0, "m^3"),
    "polytropic_exponent": (1.0, 2.0, "1"),
    "pump_flow": (0.0, 10.0, "m^3/s"),
    "pump_band": (1.0, 1e8, "Pa"),
    "min_pressure": (0.0, 1e7, "Pa"),
    # load cell, grip and frame
    "grip_mass": (1e-3, 1e5, "kg"),
    "load_cell_stiffness": (1e3, 1e13, "N/m"),
    "load_cell_damping": (0.0, 1e10, "N s/m"),
    "frame_mass": (1e-3, 1e7, "kg"),
    "frame_stiffness": (1e3, 1e13, "N/m"),
    "frame_damping": (0.0, 1e11, "N s/m"),
    # sensors
    "lvdt_noise": (0.0, 0.1, "m"),
    "lvdt_resolution": (0.0, 0.1, "m"),
    "load_cell_noise": (0.0, 1e5, "N"),
    "load_cell_resolution": (0.0, 1e5, "N"),
    "accelerometer_noise": (0.0, 1e6, "m/s^2"),
    "velocity_noise": (0.0, 100.0, "m/s"),
    # test set-up and numerics: the RK4 step bounds the simulation's cost per second
    "start_position": (-10.0, 10.0, "m"),
    "internal_step": (1e-7, 1e-3, "s"),
}


@dataclass(frozen=True)
class MachineTruth:
    """All physical parameters of the virtual machine (SI units, see the truth file)."""

    name: str
    # actuator (eq. 1, 2, 29, 30) + friction + bump stops
    A1: float
    A2: float
    M: float
    B: float
    half_stroke: float
    V10: float
    V20: float
    cl: float
    coulomb_friction: float
    viscous_friction: float
    friction_velocity: float
    bump_stop_start: float
    bump_stop_stiffness: float
    bump_stop_damping: float
    # valve (eq. 3, 4) + slew, hysteresis, overlap, travel limit, leakage
    Kv: float
    drive_full_scale: float
    delay: float
    omega1: float
    zeta1: float
    slew_rate: float
    hysteresis: float
    overlap: float
    travel_limit: float
    centre_leakage: float
    laminar_pressure: float
    # supply: adiabatic accumulator (replaces the linear eq. 31)
    Ps0: float
    Pr: float
    gas_volume: float
    polytropic_exponent: float
    pump_flow: float
    pump_band: float
    min_pressure: float
    # load cell, grip and frame
    grip_mass: float
    load_cell_stiffness: float
    load_cell_damping: float
    frame_mass: float
    frame_stiffness: float
    frame_damping: float
    # sensors
    lvdt_noise: float
    lvdt_resolution: float
    load_cell_noise: float
    load_cell_resolution: float
    accelerometer: bool
    accelerometer_noise: float
    velocity_sensor: bool
    velocity_noise: float
    # test set-up and numerics
    start_position: float
    internal_step: float

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "name":
                continue
            value = getattr(self, f.name)
            if f.name in _BOOLEAN:
                if not isinstance(value, bool):
                    raise InputError("must be true or false", location=f"key '{f.name}'")
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"must be a number, got {value!r}", location=f"key '{f.name}'")
            if not math.isfinite(value):
                raise InputError("must be finite", location=f"key '{f.name}'")
            if f.name not in _MAY_BE_NEGATIVE and (
                value < 0 or (value == 0 and f.name not in _MAY_BE_ZERO)
            ):
                raise InputError(f"must be positive, got {value}", location=f"key '{f.name}'")
            low, high, unit = TRUTH_RANGES[f.name]
            check_number(value, low, high, unit, location=f"key '{f.name}'")
        if self.Ps0 <= self.Pr:
            raise InputError("Ps0 must exceed Pr", location="key 'Ps0'")
        if not 0 < self.bump_stop_start < self.half_stroke:
            raise InputError("must lie inside the half stroke", location="key 'bump_stop_start'")
        if abs(self.start_position) >= self.bump_stop_start:
            raise InputError(
                "start position must lie between the bump stops", location="key 'start_position'"
            )
        if self.overlap >= 0.5:
            raise InputError("overlap must be below 0.5", location="key 'overlap'")

    @property
    def area(self) -> float:
        """Mean piston area, m²."""
        return 0.5 * (self.A1 + self.A2)

    def to_dict(self) -> dict[str, Any]:
        """Flat ``{key: value}`` copy."""
        return asdict(self)

    def replace(self, **changes: Any) -> MachineTruth:
        """A copy with some parameters changed (validated)."""
        data = self.to_dict()
        unknown = sorted(set(changes) - set(data))
        if unknown:
            raise InputError("unknown machine parameter", location=f"key '{unknown[0]}'")
        data.update(changes)
        return MachineTruth(**data)

    @classmethod
    def from_toml(cls, path: str | Path) -> MachineTruth:
        """Load a truth file (tables of :data:`SECTIONS`, unique key names)."""
        path = Path(path)
        try:
            if path.stat().st_size > _MAX_TOML_BYTES:
                raise InputError(f"file is larger than the {_MAX_TOML_BYTES} bytes allowed", path)
            data = loads_toml(path.read_text(encoding="utf-8"), path)
        except FileNotFoundError:
            raise InputError("file not found", path) from None
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read file ({exc})", path) from None
        flat: dict[str, Any] = {"name": str(data.pop("name", path.stem))}
        # Catalogue keys (machine class, held-out flag): read by machine_catalogue_entry,
        # not physical parameters.
        for key in CATALOGUE_KEYS:
            data.pop(key, None)
        for section, table in data.items():
            if section not in SECTIONS or not isinstance(table, dict):
                raise InputError(
                    f"unknown table (expected one of {', '.join(SECTIONS)})",
                    path,
                    f"table '{section}'",
                )
            for key, value in table.items():
                if key in flat:
                    raise InputError("key given twice", path, f"key '{key}'")
                flat[key] = value
        names = {f.name for f in fields(cls)}
        check_known_keys(flat, sorted(names), "the machine truth file", path)
        missing = sorted(names - set(flat))
        if missing:
            raise InputError("missing machine parameter", path, f"key '{missing[0]}'")
        for key in names - _BOOLEAN - {"name"}:
            if isinstance(flat[key], int) and not isinstance(flat[key], bool):
                flat[key] = float(flat[key])
        try:
            return cls(**flat)
        except InputError as exc:
            raise InputError(exc.reason, path, exc.location) from None


#: Top-level keys of a truth file that describe the machine in the family catalogue
#: (``class`` a short description, ``held_out`` whether tuning may use it), not its physics.
CATALOGUE_KEYS = ("class", "held_out")

#: Truth files shipped in ``hrt_gui/machine/data/``, by machine name: ``"table1"`` (alias
#: ``"default"``) the 100 kN / 20 m/s machine calibrated to the paper's Section 6
#: simulator (Table 1), ``"figure2"`` a real-machine look-alike of the paper's
#: experimental Figure 2, and six further members of the machine family
#: (:mod:`hrt_gui.machine.family`, docs/machine.md).
SHIPPED_MACHINES: dict[str, str] = {
    "default": "virtual_machine.toml",
    "table1": "virtual_machine.toml",
    "figure2": "figure2_machine.toml",
    "compact25": "compact25_machine.toml",
    "medium50": "medium50_machine.toml",
    "seal80": "seal80_machine.toml",
    "slowvalve": "slowvalve_machine.toml",
    "heavy45": "heavy45_machine.toml",
    "longhose": "longhose_machine.toml",
}
#: Names of :data:`SHIPPED_MACHINES` that are aliases of another name.
MACHINE_ALIASES: dict[str, str] = {"default": "table1"}


def shipped_truth_path(name: str) -> Path:
    """Path of the shipped truth file of machine ``name`` (a key of :data:`SHIPPED_MACHINES`)."""
    try:
        filename = SHIPPED_MACHINES[name]
    except KeyError:
        known = ", ".join(sorted(SHIPPED_MACHINES))
        raise InputError(f"no shipped machine {name!r} (known: {known})") from None
    return Path(str(resources.files("hrt_gui.machine") / "data" / filename))


def machine_catalogue_entry(path: str | Path) -> tuple[str, bool]:
    """The catalogue keys of a truth file: its machine class and its held-out flag.

    A file without them (an operator's own truth file) is of class ``""`` and not held out.

    Raises
    ------
    InputError
        If ``class`` is not a string or ``held_out`` not a boolean.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read truth file ({exc})", path) from None
    data = loads_toml(text, path)
    machine_class = data.get("class", "")
    held_out = data.get("held_out", False)
    if not isinstance(machine_class, str):
        raise InputError("must be a string", path, "key 'class'")
    if not isinstance(held_out, bool):
        raise InputError("must be true or false", path, "key 'held_out'")
    return machine_class, held_out


def default_truth_path() -> Path:
    """Path of the shipped truth file of the default virtual machine."""
    return shipped_truth_path("default")


# -- packing for the compiled integrator ------------------------------------------------
# Index constants of the machine parameter vector used by hrt_gui.machine.plant. They are
# module-level ints so numba treats them as compile-time constants.
(
    P_A1,
    P_A2,
    P_M,
    P_B,
    P_V10,
    P_V20,
    P_PR,
    P_CL,
    P_KV,
    P_OVERLAP,
    P_CVL,
    P_PLAM,
    P_FS,
    P_DELAY,
    P_W1,
    P_Z1,
    P_SLEW,
    P_HYST,
    P_XMAX,
    P_TAUH,
    P_PS0,
    P_VG0,
    P_KAPPA,
    P_QPUMP,
    P_PBAND,
    P_FC,
    P_BVISC,
    P_VEPS,
    P_YSTOP,
    P_KBS,
    P_CBS,
    P_MG,
    P_KLC,
    P_CLC,
    P_MF,
    P_KF,
    P_CF,
    P_PMIN,
    N_MACHINE,
) = range(39)

#: Time constant of the play operator's ODE form (spool hysteresis), s: fast against the
#: valve (125 Hz) yet a few integrator steps long, so the element stays smooth.
HYSTERESIS_TIME_CONSTANT_S = 2.0e-5


def pack_machine(truth: MachineTruth, delay_s: float | None = None) -> FloatArray:
    """The parameter vector of :func:`hrt_gui.machine.plant.rhs` (``delay_s`` overrides)."""
    p = np.zeros(N_MACHINE)
    p[P_A1], p[P_A2], p[P_M], p[P_B] = truth.A1, truth.A2, truth.M, truth.B
    p[P_V10], p[P_V20], p[P_PR], p[P_CL] = truth.V10, truth.V20, truth.Pr, truth.cl
    p[P_KV], p[P_OVERLAP], p[P_CVL] = truth.Kv, truth.overlap, truth.centre_leakage
    p[P_PLAM], p[P_FS] = truth.laminar_pressure, truth.drive_full_scale
    p[P_DELAY] = truth.delay if delay_s is None else max(0.0, delay_s)
    p[P_W1], p[P_Z1], p[P_SLEW] = truth.omega1, truth.zeta1, truth.slew_rate
    p[P_HYST], p[P_XMAX], p[P_TAUH] = (
        truth.hysteresis,
        truth.travel_limit,
        HYSTERESIS_TIME_CONSTANT_S,
    )
    p[P_PS0], p[P_VG0], p[P_KAPPA] = truth.Ps0, truth.gas_volume, truth.polytropic_exponent
    p[P_QPUMP], p[P_PBAND] = truth.pump_flow, truth.pump_band
    p[P_FC], p[P_BVISC], p[P_VEPS] = (
        truth.coulomb_friction,
        truth.viscous_friction,
        truth.friction_velocity,
    )
    p[P_YSTOP], p[P_KBS], p[P_CBS] = (
        truth.bump_stop_start,
        truth.bump_stop_stiffness,
        truth.bump_stop_damping,
    )
    p[P_MG], p[P_KLC], p[P_CLC] = (
        truth.grip_mass,
        truth.load_cell_stiffness,
        truth.load_cell_damping,
    )
    p[P_MF], p[P_KF], p[P_CF] = truth.frame_mass, truth.frame_stiffness, truth.frame_damping
    p[P_PMIN] = truth.min_pressure
    return p
