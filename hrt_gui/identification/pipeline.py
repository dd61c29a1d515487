"""The identification procedure of Section 4.3, all five steps in order.

1. physical estimates from the machine description (:mod:`.physical`),
2. the velocity calibration table (:mod:`.calibration`),
3. ω₂ and ζ₂₀ from the shut-valve oscillation (:mod:`.shut_valve`),
4. ζ₂₁ and the valve from square-wave tests (:mod:`.square_wave`), and the valve's spool
   rate limit from the run-ups of the calibration runs (:mod:`.spool_rate`; none where
   they show none),
5. c₁ from specimen tests (:mod:`.specimen`), if any are given.

Each step starts from the model the previous steps produced. The result holds the
final :class:`~hrt_gui.model.plant_model.PlantModel` (with every step's fit quality
and the records' SHA-256 in its ``fits`` and ``provenance``) and the full result
objects for plots.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Sequence
from dataclasses import dataclass, field

from hrt_gui import __version__
from hrt_gui.errors import InputError
from hrt_gui.identification._records import record_sha256
from hrt_gui.identification.calibration import CalibrationFit, fit_calibration
from hrt_gui.identification.physical import initial_model, physical_estimates
from hrt_gui.identification.plausibility import check_identification_records, model_findings
from hrt_gui.identification.results import FitResult
from hrt_gui.identification.shut_valve import ShutValveFit, fit_shut_valve
from hrt_gui.identification.specimen import C1Fit, fit_c1
from hrt_gui.identification.spool_rate import SpoolRateFit, fit_spool_rate
from hrt_gui.identification.square_wave import SquareWaveFit, fit_square_wave
from hrt_gui.model.parameters import MachineParameters
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import Record
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report

#: Share of the total progress bar per step (the square-wave fit dominates).
_SPANS = {
    "calibration": (0.0, 0.1),
    "shut_valve": (0.1, 0.2),
    "square_wave": (0.2, 0.75),
    "spool_rate": (0.75, 0.8),
    "specimen": (0.8, 1.0),
}


@dataclass(frozen=True)
class Identification:
    """Outcome of :func:`identify`.

    Attributes
    ----------
    model
        The identified model.
    fits
        Result object of each step that ran, by step name ("calibration",
        "shut_valve", "square_wave", "spool_rate", "specimen").
    initial
        The physical-estimate model of step 1.
    warnings
        Plausibility doubts about the model (:func:`~.plausibility.model_findings`), also
        in its ``provenance["plausibility_warnings"]``.
    """

    model: PlantModel
    fits: dict[str, FitResult] = field(default_factory=dict)
    initial: PlantModel | None = None
    warnings: list[str] = field(default_factory=list)


def _sub_progress(progress: ProgressCallback | None, step: str) -> ProgressCallback | None:
    if progress is None:
        return None
    lo, hi = _SPANS[step]

    def scaled(fraction: float, message: str) -> None:
        report(progress, lo + (hi - lo) * fraction, message)

    return scaled


def identify(
    machine: MachineParameters,
    calibration: Sequence[Record],
    shut_valve: Record | Sequence[Record],
    square_wave: Sequence[Record],
    specimen: Sequence[Record] = (),
    *,
    specimen_velocities_m_s: Sequence[float | None] | float | None = None,
    calibration_windows: Sequence[tuple[float, float] | None] | None = None,
    shut_time_s: float | None = None,
    fit_mass: bool | None = None,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> Identification:
    """Run the five identification steps of Section 4.3 in order.

    Parameters
    ----------
    machine
        The operator's machine description (data sheet values).
    calibration
        Constant-drive runs without specimen (step 2).
    shut_valve
        The shut-valve run (step 3); a one-element sequence is accepted too.
    square_wave
        Square-wave runs without specimen around several mean velocities (step 4).
    specimen
        Specimen tests (step 5); skipped when empty, c₁ then stays at its start value.
    specimen_velocities_m_s
        Test velocity of each specimen record (or one for all); ``None`` uses the
        measured velocity before loading.
    calibration_windows
        Overrides of the automatic steady-state windows, per calibration record.
    shut_time_s
        Override of the automatically found shut instant.
    fit_mass
        Let step 5 fine-tune the effective moving mass of the force path: ``True``,
        ``False``, or ``None`` to decide from the data (see
        :func:`~hrt_gui.identification.specimen.fit_c1`). A tuned mass goes into the
        model's machine description; ``provenance["machine_datasheet"]`` keeps the
        description as given.
    progress, cancel
        Progress callback and cancel token.

    Raises
    ------
    ImplausibleInputError
        When a record does not look like its step's procedure (the message names the
        record and the reason), checked before any fit.
    RecordContentError
        When a record lacks what its step needs (the message names the record).
    """
    if isinstance(shut_valve, Record):
        shut_record = shut_valve
    else:
        shut_list = list(shut_valve)
        if len(shut_list) != 1:
            raise InputError(f"one shut-valve record is needed, got {len(shut_list)}")
        shut_record = shut_list[0]
    # Each record list is used twice (fit, provenance): iterables become lists.
    calibration, square_wave, specimen = list(calibration), list(square_wave), list(specimen)
    fits: dict[str, FitResult] = {}
    check_identification_records(
        machine,
        calibration,
        shut_record,
        square_wave,
        specimen,
        calibration_windows=calibration_windows,
        shut_time_given=shut_time_s is not None,
    )

    # Step 1: physical estimates (eq. 4, 7, 13, 15).
    report(progress, 0.0, "physical estimates")
    initial = initial_model(machine)
    model = initial

    # Step 2: calibration table.
    check(cancel)
    cal: CalibrationFit = fit_calibration(
        calibration,
        calibration_windows,
        progress=_sub_progress(progress, "calibration"),
        cancel=cancel,
    )
    assert cal.table is not None
    model = model.with_updates(calibration=cal.table)
    fits["calibration"] = cal

    # Step 3: shut-valve oscillation -> ω₂, ζ₂₀.
    check(cancel)
    shut: ShutValveFit = fit_shut_valve(
        shut_record,
        model,
        shut_time_s=shut_time_s,
        progress=_sub_progress(progress, "shut_valve"),
        cancel=cancel,
    )
    model = model.with_updates(omega2=shut.omega2, zeta20=shut.zeta20)
    fits["shut_valve"] = shut

    # Step 4: square waves -> ζ₂₁ and the valve.
    check(cancel)
    square: SquareWaveFit = fit_square_wave(
        square_wave, model, progress=_sub_progress(progress, "square_wave"), cancel=cancel
    )
    model = model.with_updates(
        zeta21=square.zeta21, omega1=square.omega1, zeta1=square.zeta1, delay=square.delay
    )
    fits["square_wave"] = square
    check(cancel)
    rate: SpoolRateFit = fit_spool_rate(
        calibration, model, progress=_sub_progress(progress, "spool_rate"), cancel=cancel
    )
    model = model.with_updates(spool_rate_per_s=rate.spool_rate_per_s)
    fits["spool_rate"] = rate

    # Step 5: specimen tests -> c₁ (and its dependence on velocity).
    if specimen:
        check(cancel)
        c1: C1Fit = fit_c1(
            specimen,
            model,
            specimen_velocities_m_s,
            fit_mass=fit_mass,
            progress=_sub_progress(progress, "specimen"),
            cancel=cancel,
        )
        assert c1.model is not None
        model = c1.model
        fits["specimen"] = c1

    roles = {
        "calibration": calibration,
        "shut_valve": [shut_record],
        "square_wave": square_wave,
        "specimen": specimen,
    }
    model = model.with_updates(
        fits={"physical": {"parameters": physical_estimates(machine)}}
        | {name: result.summary() for name, result in fits.items()},
        provenance={
            "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "software": f"hrt_gui {__version__}",
            "procedure": "Section 4.3 steps 1-5" if specimen else "Section 4.3 steps 1-4",
            "machine_datasheet": machine.to_dict(),
            "machine_adjusted": {
                key: [value, model.machine.to_dict()[key]]
                for key, value in machine.to_dict().items()
                if model.machine.to_dict()[key] != value
            },
            "records": {
                role: [record_sha256(r) for r in records] for role, records in roles.items()
            },
        },
    )
    # Every doubt is a warning here: the fit is what the records say, and the operator
    # may know the datasheet is wrong. Learning refuses what is beyond the factors.
    doubts = [
        f.message + (" (learning will refuse this model)" if f.severity == "refusal" else "")
        for f in model_findings(model)
    ]
    if doubts:
        model = model.with_updates(provenance={**model.provenance, "plausibility_warnings": doubts})
    report(progress, 1.0, "identification done")
    return Identification(model=model, fits=fits, initial=initial, warnings=doubts)
