"""Plausibility checks of identification inputs and of identified models.

Two kinds of check, both with the reason in the message:

* **Records given to the wrong step** (Section 4.3). Each step's record has a shape the
  procedure gives it (:mod:`hrt_gui.machine.procedures`): a velocity calibration run holds
  one constant drive without specimen and the velocity settles on a plateau (step 2); a
  shut-valve run holds a drive, steps it to 0 V and the piston rings down on the oil
  columns (step 3); a square-wave run switches its drive back and forth (step 4); a
  specimen test shows a force pulse (step 5). A record that lacks its step's shape is
  refused (:class:`ImplausibleInputError`) before any fit can turn it into a model with a
  0 % fit figure.
* **Identified parameters far from the datasheet** (eq. 4 for the valve, eq. 13 for the
  calibration gain, eq. 15 for the actuator) **or with a poor fit figure**.
  :func:`model_findings` returns one :class:`Finding` per doubt: a *warning* where the
  operator may know better (the datasheet may be wrong), a *refusal* where the value
  is beyond what any datasheet error explains, i.e. a typo or a wrong unit, and a drive
  computed from it could hurt the machine.

Factors of :data:`PARAMETER_FACTORS` (warn, refuse), as ratio to the datasheet value in
either direction:

===========  =====  ======  ===========================================================
parameter    warn   refuse  why
===========  =====  ======  ===========================================================
``omega2``   1.5    3       ω₂² = 2kA²/M (eq. 15): effective bulk modulus (hoses, air)
                            at half the oil's and moving mass (oil, bolts, grips) at
                            twice the drawing's compound to ≈ 0.5×; beyond 3× the
                            datasheet's B or M would be 9× off — a typo or a unit
``omega1``   1.5    4       the valve's datasheet −90° point is a small-signal figure;
                            at large strokes it is up to 2× slower
``delay``    2      5       datasheet dead time vs. the valve plus controller latency
``zeta21``   2      10      eq. 15's velocity term follows the linearised flow gain,
                            known only roughly
gain         1.5    3       eq. 13's zero-load velocity per volt: the valve constant Kv
                            from a catalogue is typically within ±30 %; 3× off gives a
                            first drive 3× too large
===========  =====  ======  ===========================================================

ζ₂₀ has no datasheet value (leakage is unknown, eq. 15 gives 0): it is warned about
above :data:`ZETA20_WARN` and refused above :data:`ZETA20_REFUSE` (an overdamped oil
column shows no shut-valve oscillation to fit it from). The fit figures of
:data:`FIT_PERCENT_WARN` are 9-28 points below what the procedure gives on the virtual
machine (calibration 99 %, shut valve 82 %, square wave 90 %, specimen 88 %, see
``hrt_gui/data/demo_model.json``), more room where a real machine's records are
noisier than the virtual one's (the specimen's load-cell ringing).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hrt_gui.errors import InputError, RecordContentError
from hrt_gui.identification._lsq import drive_edges
from hrt_gui.identification._records import measured_velocity
from hrt_gui.identification.physical import physical_estimates
from hrt_gui.identification.steady_state import steady_window
from hrt_gui.model.parameters import MachineParameters
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import Record

#: ``name -> (warn factor, refuse factor)`` against the datasheet estimate (table above).
PARAMETER_FACTORS: dict[str, tuple[float, float]] = {
    "omega2": (1.5, 3.0),
    "omega1": (1.5, 4.0),
    "delay": (2.0, 5.0),
    "zeta21": (2.0, 10.0),
    "gain": (1.5, 3.0),
}
#: ζ₂₀ above which a warning (the oil columns of the paper's machine ring with ζ₂₀ ≈ 0.07).
ZETA20_WARN = 0.3
#: ζ₂₀ above which the model is refused: critically damped, no oscillation to fit.
ZETA20_REFUSE = 1.0
#: c₁ above which a warning: the paper explores 0 ≤ c₁ ≤ 1 (Table 1, eq. 19).
C1_WARN = 1.0
#: Fit figure (%) of each step below which a warning.
FIT_PERCENT_WARN: dict[str, float] = {
    "calibration": 90.0,
    "shut_valve": 70.0,
    "square_wave": 75.0,
    "specimen": 60.0,
}
#: Fewest calibration-table points without a warning: eq. 13's constant gain over
#: ±full scale has 3; 2 are one run and the origin, one direction only (the procedure
#: of Section 4.3 gives 17).
MIN_TABLE_POINTS = 3
#: A drive step counts when it changes the drive by more than this share of its peak.
STEP_FRACTION = 0.02
#: A force pulse must exceed this many noise standard deviations ...
FORCE_PULSE_NOISE_FACTOR = 20.0
#: ... and this share of the actuator's force capacity A·(Ps0 − Pr) (≈ 1.5 kN of 150 kN).
FORCE_PULSE_CAPACITY_FRACTION = 0.01

_STEP_TITLES = {
    "calibration": "a velocity calibration run",
    "shut_valve": "a shut-valve run",
    "square_wave": "a square-wave run",
    "specimen": "a specimen test",
}


class ImplausibleInputError(InputError):
    """A record or model that does not look like what its step needs; the reason is given."""


@dataclass(frozen=True)
class Finding:
    """One doubt about a model: ``severity`` is ``"warning"`` or ``"refusal"``."""

    severity: str
    message: str


# -- records -----------------------------------------------------------------------------
def _name(record: Record, fallback: str) -> str:
    if record.source:
        return str(record.source).replace("\\", "/").rsplit("/", 1)[-1]
    return fallback


def _ms(record: Record, index: int) -> str:
    return f"{(record.time_s[index] - record.time_s[0]) * 1e3:.0f} ms"


def drive_steps(record: Record) -> list[tuple[int, float, float]]:
    """Significant steps of the drive: ``(sample, level before, level after)``.

    A ramped step counts once; steps smaller than :data:`STEP_FRACTION` of the drive's
    peak are noise.
    """
    drive = record.drive_V
    peak = float(np.max(np.abs(drive)))
    steps = []
    for first, last, change in drive_edges(drive):
        if abs(change) > max(STEP_FRACTION * peak, 1e-6):
            steps.append((first + 1, float(drive[first]), float(drive[last])))
    return steps


def _describe_drive(record: Record, steps: list[tuple[int, float, float]]) -> str:
    if not steps:
        return f"the drive is constant at {float(np.median(record.drive_V)):.3g} V"
    index, before, after = steps[0]
    text = f"steps from {before:.3g} V to {after:.3g} V at {_ms(record, index)}"
    if len(steps) > 1:
        text += f", {len(steps)} steps in all"
    return text


def force_pulse(record: Record, machine: MachineParameters) -> tuple[float, int] | None:
    """``(peak force N, sample)`` of a force pulse above the noise, or ``None``.

    The noise is the robust standard deviation of the sample-to-sample change; the pulse
    must exceed :data:`FORCE_PULSE_NOISE_FACTOR` of it and
    :data:`FORCE_PULSE_CAPACITY_FRACTION` of the actuator's force A·(Ps0 − Pr) (eq. 1, 3).
    """
    force = record.force_N - float(np.median(record.force_N[: max(10, record.n_samples // 10)]))
    diff = np.diff(record.force_N)
    noise = 1.4826 * float(np.median(np.abs(diff - np.median(diff)))) / math.sqrt(2.0)
    capacity = machine.area * machine.pressure_drop
    floor = max(FORCE_PULSE_NOISE_FACTOR * noise, FORCE_PULSE_CAPACITY_FRACTION * capacity)
    index = int(np.argmax(np.abs(force)))
    peak = float(abs(force[index]))
    return (peak, index) if peak > floor else None


def _refuse(record: Record, fallback: str, step: str, reason: str) -> ImplausibleInputError:
    return ImplausibleInputError(
        f"{_name(record, fallback)} does not look like {_STEP_TITLES[step]}: {reason}"
    )


def _no_specimen(record: Record, fallback: str, step: str, machine: MachineParameters) -> None:
    pulse = force_pulse(record, machine)
    if pulse is not None:
        peak, index = pulse
        raise _refuse(
            record,
            fallback,
            step,
            f"a force pulse of {peak / 1e3:.3g} kN at {_ms(record, index)}"
            " (this step is run without specimen)",
        )


def check_calibration_record(
    record: Record,
    machine: MachineParameters,
    fallback: str = "calibration record",
    *,
    check_plateau: bool = True,
) -> None:
    """Refuse a record that is not a constant-drive run without specimen (step 2).

    A lead-in at 0 V before the drive is switched on is accepted. ``check_plateau``
    also requires the automatic steady-state window (off when the window is given).

    Raises
    ------
    ImplausibleInputError
        With the reason, e.g. "the drive is not constant (steps from 2 V to 0 V at 41 ms)".
    """
    steps = drive_steps(record)
    peak = float(np.max(np.abs(record.drive_V)))
    if steps and abs(steps[0][1]) <= STEP_FRACTION * peak:
        steps = steps[1:]  # switched on from rest
    if steps:
        raise _refuse(
            record,
            fallback,
            "calibration",
            f"the drive is not constant ({_describe_drive(record, steps)})",
        )
    if peak == 0.0:
        raise _refuse(record, fallback, "calibration", "the drive is 0 V throughout")
    _no_specimen(record, fallback, "calibration", machine)
    if check_plateau:
        try:
            steady_window(
                record.drive_V, measured_velocity(record), record.sample_rate_Hz, fallback
            )
        except RecordContentError as exc:
            raise _refuse(
                record, fallback, "calibration", f"the velocity shows no plateau ({exc.reason})"
            ) from None


def check_shut_valve_record(
    record: Record,
    machine: MachineParameters,
    fallback: str = "shut-valve record",
    *,
    shut_time_given: bool = False,
) -> None:
    """Refuse a record without a drive step to 0 V and a decaying oscillation (step 3).

    With ``shut_time_given`` (the operator names the shut instant) the drive may hide
    the shut; the record must still be made without specimen.

    Raises
    ------
    ImplausibleInputError
        With the reason.
    """
    _no_specimen(record, fallback, "shut_valve", machine)
    if shut_time_given:
        return
    steps = drive_steps(record)
    peak = float(np.max(np.abs(record.drive_V)))
    final = float(np.median(record.drive_V[-max(3, record.n_samples // 20) :]))
    if peak == 0.0:
        raise _refuse(record, fallback, "shut_valve", "the drive is 0 V throughout")
    if not steps or abs(final) > 0.1 * peak:
        raise _refuse(
            record,
            fallback,
            "shut_valve",
            f"the drive does not step to 0 V ({_describe_drive(record, steps)})",
        )
    if len(steps) > 2:
        raise _refuse(
            record,
            fallback,
            "shut_valve",
            f"the drive switches {len(steps)} times (a shut-valve run holds one level"
            " and then steps to 0 V)",
        )
    shut = steps[-1][0]
    after = record.position_m[shut:]
    if after.size < 12:
        raise _refuse(record, fallback, "shut_valve", "the record ends at the drive step")
    third = after.size // 3
    rest = float(np.median(after[third:]))
    swing = after - rest
    early = float(np.max(np.abs(swing[:third])))
    late = float(np.max(np.abs(swing[-third:])))
    crossings = int(np.count_nonzero(np.diff(np.sign(swing[swing != 0])) != 0))
    if crossings < 2 or not early > late:
        raise _refuse(
            record,
            fallback,
            "shut_valve",
            f"no decaying oscillation after the drive steps to 0 V at {_ms(record, shut)}"
            f" (position swing {early * 1e3:.3g} mm early, {late * 1e3:.3g} mm late,"
            f" {crossings} crossings)",
        )


def check_square_wave_record(
    record: Record, machine: MachineParameters, fallback: str = "square-wave record"
) -> None:
    """Refuse a record whose drive does not switch back and forth without specimen (step 4).

    Raises
    ------
    ImplausibleInputError
        With the reason.
    """
    steps = drive_steps(record)
    alternating = sum(1 for a, b in itertools.pairwise(steps) if (a[2] - a[1]) * (b[2] - b[1]) < 0)
    if alternating < 2:
        raise _refuse(
            record,
            fallback,
            "square_wave",
            f"the drive is not a square wave ({_describe_drive(record, steps)})",
        )
    _no_specimen(record, fallback, "square_wave", machine)


def check_specimen_record(
    record: Record, machine: MachineParameters, fallback: str = "specimen record"
) -> None:
    """Refuse a record without a force pulse (step 5).

    Raises
    ------
    ImplausibleInputError
        With the reason and the peak force seen.
    """
    if force_pulse(record, machine) is None:
        peak = float(np.max(np.abs(record.force_N)))
        capacity = machine.area * machine.pressure_drop
        raise _refuse(
            record,
            fallback,
            "specimen",
            f"no force pulse (peak {peak / 1e3:.3g} kN, need more than"
            f" {FORCE_PULSE_CAPACITY_FRACTION * capacity / 1e3:.3g} kN and"
            f" {FORCE_PULSE_NOISE_FACTOR:g}x the noise)",
        )


def check_identification_records(
    machine: MachineParameters,
    calibration: Sequence[Record],
    shut_valve: Record,
    square_wave: Sequence[Record],
    specimen: Sequence[Record] = (),
    *,
    calibration_windows: Sequence[tuple[float, float] | None] | None = None,
    shut_time_given: bool = False,
) -> None:
    """Check every record of :func:`~hrt_gui.identification.pipeline.identify` for its step.

    Raises
    ------
    ImplausibleInputError
        For the first record that does not look like its step's procedure.
    """
    windows = list(calibration_windows or [])
    for i, record in enumerate(calibration):
        given = i < len(windows) and windows[i] is not None
        check_calibration_record(
            record, machine, f"calibration record {i}", check_plateau=not given
        )
    check_shut_valve_record(shut_valve, machine, shut_time_given=shut_time_given)
    for i, record in enumerate(square_wave):
        check_square_wave_record(record, machine, f"square-wave record {i}")
    for i, record in enumerate(specimen):
        check_specimen_record(record, machine, f"specimen record {i}")


# -- models ------------------------------------------------------------------------------
def _ratio_finding(
    symbol: str, unit: str, value: float, estimate: float, factors: tuple[float, float]
) -> Finding | None:
    if not (estimate > 0 and value > 0):
        return None
    ratio = value / estimate
    far = max(ratio, 1.0 / ratio)
    warn, refuse = factors
    if far <= warn:
        return None
    # Three digits near the warning factors, so "1.55×" is not shown as "1.5×".
    digits = 3 if far < 2 else 2
    how = f"{ratio:.{digits}g}×" if ratio >= 1 else f"1/{1.0 / ratio:.{digits}g}"
    message = (
        f"{symbol} = {_figure(value)} {unit} is {how} the datasheet estimate"
        f" {_figure(estimate)} {unit}"
    )
    if far > refuse:
        return Finding(
            "refusal",
            f"{message}, beyond the factor {refuse:g} any datasheet error explains"
            " (a typo or a wrong unit?)",
        )
    return Finding("warning", f"{message} (more than {warn:g}× off; check the datasheet)")


def _figure(value: float) -> str:
    """Value for messages: 4 significant digits, thin-space thousands ("16 356")."""
    if abs(value) >= 1000:
        return f"{value:,.0f}".replace(",", " ")
    return f"{value:.4g}"


def table_gain(model: PlantModel) -> float:
    """Mean velocity per drive volt over the calibration table (the slope of eq. 13)."""
    table = model.calibration
    return float(
        (table.velocity_m_s[-1] - table.velocity_m_s[0]) / (table.drive_V[-1] - table.drive_V[0])
    )


def model_findings(model: PlantModel) -> list[Finding]:
    """Every doubt about ``model``: parameters against the datasheet, fit figures, table.

    The datasheet estimates are :func:`~hrt_gui.identification.physical.physical_estimates`
    of the model's own machine description (eq. 4, 13, 15).
    """
    est = physical_estimates(model.machine)
    findings: list[Finding | None] = [
        _ratio_finding("ω₂", "rad/s", model.omega2, est["omega2"], PARAMETER_FACTORS["omega2"]),
        _ratio_finding("ω₁", "rad/s", model.omega1, est["omega1"], PARAMETER_FACTORS["omega1"]),
        _ratio_finding(
            "δ", "s", max(model.delay, 1e-4), max(est["delay"], 1e-4), PARAMETER_FACTORS["delay"]
        ),
        _ratio_finding("ζ₂₁", "s/m", model.zeta21, est["zeta21"], PARAMETER_FACTORS["zeta21"]),
        _ratio_finding(
            "the calibration gain",
            "m/s per V",
            table_gain(model),
            est["calibration_gain_m_s_per_V"],
            PARAMETER_FACTORS["gain"],
        ),
    ]
    if model.zeta20 > ZETA20_REFUSE:
        findings.append(
            Finding(
                "refusal",
                f"ζ₂₀ = {model.zeta20:.3g} is above {ZETA20_REFUSE:g}: an overdamped oil column"
                " has no shut-valve oscillation it could have been fitted from",
            )
        )
    elif model.zeta20 > ZETA20_WARN:
        findings.append(Finding("warning", f"ζ₂₀ = {model.zeta20:.3g} is above {ZETA20_WARN:g}"))
    if model.c1 > C1_WARN:
        findings.append(
            Finding("warning", f"c₁ = {model.c1:.3g} is above {C1_WARN:g} (eq. 19, Table 1)")
        )
    for step, floor in FIT_PERCENT_WARN.items():
        fit = model.fits.get(step)
        value = fit.get("fit_percent") if isinstance(fit, dict) else None
        if isinstance(value, int | float) and math.isfinite(value) and value < floor:
            findings.append(
                Finding(
                    "warning",
                    f"the {step.replace('_', '-')} fit figure is {value:.1f} % (below {floor:g} %)",
                )
            )
    points = model.calibration.drive_V.size
    if points < MIN_TABLE_POINTS:
        findings.append(
            Finding(
                "warning",
                f"the calibration table has only {points} points (fewer than"
                f" {MIN_TABLE_POINTS}: run more drive levels, both directions)",
            )
        )
    return [f for f in findings if f is not None]


def refusals(findings: Sequence[Finding]) -> list[str]:
    """The messages of the refusals among ``findings``."""
    return [f.message for f in findings if f.severity == "refusal"]


def warnings(findings: Sequence[Finding]) -> list[str]:
    """The messages of the warnings among ``findings``."""
    return [f.message for f in findings if f.severity == "warning"]
