"""The model every experiment uses: identified from the virtual machine's simulated records.

The standard identification tests (:func:`hrt_gui.machine.procedures.standard_identification_set`)
are simulated and the model is identified from those records alone
(:func:`hrt_gui.identification.pipeline.identify`, Section 4.3, with the operator's
datasheet); the virtual machine's true parameters are never read.
"""

from __future__ import annotations

from hrt_gui.identification.pipeline import identify
from hrt_gui.machine import VirtualMachine, standard_identification_set
from hrt_gui.machine.procedures import TABLE1_CASES
from hrt_gui.model.parameters import load_reference_machine
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report


def identified_model(
    seed: int = 0,
    *,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> PlantModel:
    """The model identified from the virtual machine's simulated identification tests.

    Parameters
    ----------
    seed
        Seed of the sensor noise of the simulated tests.
    progress, cancel
        Progress callback (fraction, message) and cancel token.
    """
    report(progress, 0.0, "simulating identification tests")
    tests = standard_identification_set(VirtualMachine.default(), seed)
    check(cancel)
    result = identify(
        load_reference_machine(),
        tests["calibration"],
        tests["shut_valve"],
        tests["square_wave"],
        tests["specimen"],
        specimen_velocities_m_s=[v for v, _ in TABLE1_CASES],
        progress=None if progress is None else lambda f, m: report(progress, f, m),
        cancel=cancel,
    )
    return result.model


def family_identified_model(
    name: str,
    seed: int = 0,
    *,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> PlantModel:
    """The model of the shipped machine ``name``, identified from its simulated records.

    The machine's Section 4.3 tests (:func:`hrt_gui.machine.family.identification_set`:
    calibration, shut valve, square waves and its own four specimen cases) go through
    :func:`~hrt_gui.identification.pipeline.identify` with the operator's datasheet
    (:func:`hrt_gui.datasheets.load_datasheet`); the truth file is never read.

    Parameters
    ----------
    name
        Shipped machine name (:func:`hrt_gui.machine.family.members`).
    seed
        Seed of the sensor noise of the simulated tests.
    progress, cancel
        Progress callback (fraction, message) and cancel token.
    """
    from hrt_gui.datasheets import load_datasheet
    from hrt_gui.machine import family

    report(progress, 0.0, f"{name}: simulating identification tests")
    records = family.identification_set(name, seed)
    check(cancel)
    result = identify(
        load_datasheet(family.member(name).name),
        records["calibration"],
        records["shut_valve"],
        records["square_wave"],
        records["specimen"],
        specimen_velocities_m_s=records["specimen_velocities"],
        progress=None if progress is None else lambda f, m: report(progress, f, m),
        cancel=cancel,
    )
    return result.model
