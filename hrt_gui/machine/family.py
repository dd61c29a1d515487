"""The family of shipped virtual machines, their held-out members and their specimen cases.

One machine is not evidence: a learning-control method is developed on some machines and
judged also on machines it was never tuned on. hrt_gui ships eight truth files in
``hrt_gui/machine/data/`` (the Table 1 machine, the Figure 2 machine and six more), each
with a top-level ``class`` (a short description) and ``held_out`` flag, and each with an
operator's datasheet (:func:`hrt_gui.datasheets.datasheet_path`) that is off its truth the
way a real datasheet is. Tuning decisions are never to be made on a machine whose
:attr:`FamilyMember.held_out` is true (docs/machine.md says which and why).

Per machine, :data:`SPECIMEN_CASES` names four specimen tests: breaking forces at about
45 % and 90 % of the machine's stall force ``Ps0·A`` (rounded), each with a short and a
long elongation at break, at two velocities in the machine's critical 1-8 m/s range.

Only the catalogue (name, class, held-out flag) and the cases are public; the physics stays
in the truth files, read by :class:`~hrt_gui.machine.virtual_machine.VirtualMachine`.
"""

from __future__ import annotations

from dataclasses import dataclass

from hrt_gui.errors import InputError
from hrt_gui.machine.procedures import (
    DEFAULT_HIT_TIME_S,
    calibration_runs,
    shut_valve_test,
    slack_for_hit_time,
    specimen_test,
    square_wave_tests,
)
from hrt_gui.machine.specimens import ElasticPlasticSpecimen
from hrt_gui.machine.truth import (
    MACHINE_ALIASES,
    SHIPPED_MACHINES,
    machine_catalogue_entry,
    shipped_truth_path,
)
from hrt_gui.machine.virtual_machine import DEFAULT_RATE_HZ, VirtualMachine
from hrt_gui.record import Record

#: Elastic elongation of every family specimen at its breaking force, m: strip plus grip
#: interfaces (the calibrated Table 1 specimens have 0.77 mm and 1.0 mm).
SPECIMEN_ELASTIC_ELONGATION_M = 0.8e-3
#: Yield at this fraction of the breaking force, then linear hardening to fracture (the
#: Table 1 specimens: 0.90-0.93).
SPECIMEN_YIELD_RATIO = 0.9
#: Length of a family specimen test, s: the hit at 42 ms and up to ~30 ms of loading for
#: the long, strong specimen at the low velocity, then the ringing after the break.
FAMILY_SPECIMEN_DURATION_S = 0.09


@dataclass(frozen=True)
class SpecimenCase:
    """A named specimen test of one machine (the table :data:`SPECIMEN_CASES`).

    Attributes
    ----------
    name
        ``"45%-short"``, ``"45%-long"``, ``"90%-short"`` or ``"90%-long"``: the breaking
        force as a share of the stall force and the elongation at break.
    velocity_m_s
        Target velocity, m/s.
    breaking_force_N
        Breaking force, N.
    elongation_at_break_m
        Grip-to-grip elongation at fracture, m.
    """

    name: str
    velocity_m_s: float
    breaking_force_N: float
    elongation_at_break_m: float

    def specimen(self, slack_m: float = 0.1) -> ElasticPlasticSpecimen:
        """The elastic-plastic specimen of this case (stiffness from its breaking force)."""
        return ElasticPlasticSpecimen(
            breaking_force_N=self.breaking_force_N,
            elongation_at_break_m=self.elongation_at_break_m,
            stiffness_N_m=self.breaking_force_N / SPECIMEN_ELASTIC_ELONGATION_M,
            yield_ratio=SPECIMEN_YIELD_RATIO,
            slack_m=slack_m,
        )


def _cases(
    stall_kN: float, low_m_s: float, high_m_s: float, short_m: float, long_m: float
) -> tuple[SpecimenCase, ...]:
    """The four cases of a machine: 45 %/90 % of ``stall_kN`` (rounded to 1 kN)."""
    weak, strong = round(0.45 * stall_kN) * 1e3, round(0.9 * stall_kN) * 1e3
    return (
        SpecimenCase("45%-short", high_m_s, weak, short_m),
        SpecimenCase("45%-long", low_m_s, weak, long_m),
        SpecimenCase("90%-short", high_m_s, strong, short_m),
        SpecimenCase("90%-long", low_m_s, strong, long_m),
    )


#: Specimen cases per machine: (stall force Ps0·A of the truth file in kN, low and high
#: velocity m/s, short and long elongation at break m). The low velocity is the paper's
#: 2.5 m/s (2 m/s on the 15-16 m/s machines), the high one 5 m/s (4 m/s); short is 3 mm
#: (a brittle strip, ~1 ms of loading), long 12 mm (a ductile one).
SPECIMEN_CASES: dict[str, tuple[SpecimenCase, ...]] = {
    "table1": _cases(151.2, 2.5, 5.0, 0.003, 0.012),  # 280 bar x 54 cm^2
    "figure2": _cases(112.0, 2.5, 4.0, 0.003, 0.012),  # 280 bar x 40 cm^2, 15 m/s valve
    "compact25": _cases(42.0, 2.5, 5.0, 0.003, 0.012),  # 210 bar x 20 cm^2
    "medium50": _cases(75.0, 2.5, 5.0, 0.003, 0.012),  # 250 bar x 30 cm^2
    "seal80": _cases(153.6, 2.5, 5.0, 0.003, 0.012),  # 320 bar x 48 cm^2
    "slowvalve": _cases(150.0, 2.0, 4.0, 0.003, 0.012),  # 300 bar x 50 cm^2, 15 m/s valve
    "heavy45": _cases(144.0, 2.0, 4.0, 0.003, 0.012),  # 320 bar x 45 cm^2, 16 m/s valve
    "longhose": _cases(108.0, 2.0, 4.0, 0.003, 0.012),  # 180 bar x 60 cm^2, 15 m/s valve
}


@dataclass(frozen=True)
class FamilyMember:
    """One shipped machine in the family catalogue.

    Attributes
    ----------
    name
        Shipped name (``hrt simulate --machine NAME``).
    machine_class
        Short description of the machine's class.
    held_out
        True: never tune on this machine, only judge on it.
    """

    name: str
    machine_class: str
    held_out: bool

    @property
    def cases(self) -> tuple[SpecimenCase, ...]:
        """The machine's named specimen cases."""
        return SPECIMEN_CASES[self.name]

    def machine(self) -> VirtualMachine:
        """The virtual machine."""
        return VirtualMachine.shipped(self.name)


def members() -> list[FamilyMember]:
    """Every shipped machine, without aliases, in the order of the catalogue."""
    out = []
    for name in SHIPPED_MACHINES:
        if name in MACHINE_ALIASES:
            continue
        machine_class, held_out = machine_catalogue_entry(shipped_truth_path(name))
        out.append(FamilyMember(name, machine_class, held_out))
    return out


def member(name: str) -> FamilyMember:
    """The family member ``name`` (aliases such as ``"default"`` accepted)."""
    name = MACHINE_ALIASES.get(name, name)
    for m in members():
        if m.name == name:
            return m
    known = ", ".join(m.name for m in members())
    raise InputError(f"no shipped machine {name!r} (known: {known})")


def development_members() -> list[FamilyMember]:
    """The machines tuning may use (not held out)."""
    return [m for m in members() if not m.held_out]


def held_out_members() -> list[FamilyMember]:
    """The machines a method is only judged on."""
    return [m for m in members() if m.held_out]


def specimen_case(name: str, case: str) -> SpecimenCase:
    """The specimen case ``case`` (e.g. ``"90%-long"``) of machine ``name``."""
    for c in member(name).cases:
        if c.name == case:
            return c
    known = ", ".join(c.name for c in member(name).cases)
    raise InputError(f"no specimen case {case!r} for machine {name!r} (known: {known})")


def case_drive_and_specimen(
    vm: VirtualMachine,
    case: SpecimenCase,
    *,
    duration_s: float = FAMILY_SPECIMEN_DURATION_S,
    rate_Hz: float = DEFAULT_RATE_HZ,
    hit_time_s: float = DEFAULT_HIT_TIME_S,
):  # -> tuple[DriveSignal, ElasticPlasticSpecimen]
    """The initial-run drive of ``case`` (constant, from the calibration) and its specimen.

    The slack is set so the grips take the specimen at ``hit_time_s``, as for the
    paper's initial runs (:func:`~hrt_gui.machine.procedures.initial_specimen_test`).
    """
    drive = vm.constant_drive(case.velocity_m_s, duration_s, rate_Hz)
    return drive, case.specimen(slack_for_hit_time(vm, drive, hit_time_s))


def case_test(
    vm: VirtualMachine,
    case: SpecimenCase,
    *,
    seed: int = 0,
    duration_s: float = FAMILY_SPECIMEN_DURATION_S,
    rate_Hz: float = DEFAULT_RATE_HZ,
) -> Record:
    """The initial run (constant drive) of a specimen case on ``vm``."""
    drive, specimen = case_drive_and_specimen(vm, case, duration_s=duration_s, rate_Hz=rate_Hz)
    record = specimen_test(vm, drive, specimen, seed=seed)
    record.metadata.update(
        {
            "target_velocity_m_s": f"{case.velocity_m_s:g}",
            "breaking_force_N": f"{case.breaking_force_N:g}",
            "specimen_case": case.name,
            "run": "initial (constant drive)",
        }
    )
    return record


#: Longest calibration run of :func:`identification_set`, s: the lightly damped machines
#: (Figure 2, long hoses) ring for ~40 ms after a small constant drive starts, so their
#: low-drive runs need more than the Table 1 machine's 80 ms to show a steady stretch.
FAMILY_CALIBRATION_DURATION_S = 0.15
#: Calibration drive levels (V, both signs) of machines whose run-up at the smallest
#: standard drives never settles within the stroke: the actuator damping of eq. 15 grows
#: with the velocity (zeta21 U), and on soft oil columns (w2 ~ 100 Hz) a drive of 0.25 or
#: 0.5 V still rings after 150 ms. Their operators calibrate from 1 V up; the table
#: interpolates to zero through the deadband.
CALIBRATION_DRIVES_V: dict[str, tuple[float, ...]] = {
    "figure2": (1.0, 1.5, 2.0, 3.0, 4.0, 6.0),
    "longhose": (1.0, 1.5, 2.0, 3.0, 4.0, 6.0),
}


def identification_set(name: str, seed: int = 0) -> dict[str, list[Record]]:
    """Section 4.3's records of machine ``name``, like ``standard_identification_set``.

    Calibration runs (up to :data:`FAMILY_CALIBRATION_DURATION_S` long, from 1 V up on
    the machines of :data:`CALIBRATION_DRIVES_V`), one shut-valve test and square waves
    around 1, 2.5 and 5 m/s as for the Table 1 machine; the specimen tests are the
    machine's own four cases (a Table 1 100 kN specimen would not break on a 42 kN
    machine). ``"specimen_velocities"`` holds the target velocity of each specimen
    record (as floats, not records).
    """
    m = member(name)
    vm = m.machine()
    levels = CALIBRATION_DRIVES_V.get(m.name)
    drives = None if levels is None else [d for v in levels for d in (v, -v)]
    return {
        "calibration": calibration_runs(
            vm, drives, duration_s=FAMILY_CALIBRATION_DURATION_S, seed=seed
        ),
        "shut_valve": [shut_valve_test(vm, seed=seed + 100)],
        "square_wave": square_wave_tests(vm, seed=seed + 200),
        "specimen": [case_test(vm, c, seed=seed + 300 + i) for i, c in enumerate(m.cases)],
        "specimen_velocities": [c.velocity_m_s for c in m.cases],  # type: ignore[list-item]
    }
