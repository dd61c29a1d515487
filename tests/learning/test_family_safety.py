"""Every shipped machine: the default and the paper's linear method never hand back an unsafe drive.

Per machine of the family (:mod:`hrt_gui.machine.family`, development and held-out alike:
nothing is tuned here, only judged), the model is identified from the machine's own
simulated identification records (:func:`~hrt_gui.machine.family.identification_set`,
Section 4.3; never the truth file), then the initial run and three iterations are
simulated for two of its four specimen cases ("45%-long" and "90%-short": the cases where
the unprojected drives stepped at the window edge or exceeded full scale, sampled to
keep the suite fast; all four cases were measured for the documentation), once with the
default method and once with the paper's linear method at c₁ = 1, without ``--clip``,
learning with the ``"trust"`` policy (:mod:`hrt_gui.learning.base_run`: from the best run,
the change halved per worse shot learnt from it).

Asserted: every drive passes :func:`~hrt_gui.learning.safety.checks.check_drive` against the
drive it improves and no iteration is refused. For the default method also: after the
first shot no run is worse than the initial run (e_max from hit to break,
:func:`~hrt_gui.signals.metrics.trial_errors`). The linear method at c₁ = 1 does not
hold that on every machine (on "longhose" its first shot of "90%-short" comes out worse
and c₁ = 1 stays too aggressive), so it is not asserted there.
"""

from __future__ import annotations

import functools

import pytest

from hrt_gui.datasheets import load_datasheet
from hrt_gui.identification.pipeline import identify
from hrt_gui.learning.base_run import base_run_index, trust_scale
from hrt_gui.learning.methods import iterate
from hrt_gui.learning.safety.checks import check_drive
from hrt_gui.learning.settings import IterationSettings, default_limits
from hrt_gui.learning.trust import shrink_result
from hrt_gui.machine import family
from hrt_gui.machine.procedures import specimen_test
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, Record
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import trial_errors

CASES = ("45%-long", "90%-short")
METHODS = (("model-based", {}), ("linear", {"c1": 1.0}))


@functools.cache
def identified(name: str) -> PlantModel:
    """The model of machine ``name`` identified from its simulated records."""
    records = family.identification_set(name, seed=0)
    return identify(
        load_datasheet(name),
        records["calibration"],
        records["shut_valve"],
        records["square_wave"],
        records["specimen"],
        specimen_velocities_m_s=records["specimen_velocities"],
    ).model


def hit_to_break_e_max(record: Record, target_m_s: float) -> float:
    """e_max (m/s) of a record from hit to break."""
    velocity = record_velocity(record)
    errors = trial_errors(record.time_s, velocity, target_m_s, record.force_N)
    return errors.hit_to_break.e_max_m_s


def learn(
    method: str, settings: IterationSettings, name: str, case_name: str
) -> tuple[list[float], list[str]]:
    """Initial run and three iterations; e_max per run and the refusals (empty if none)."""
    model = identified(name)
    vm = family.member(name).machine()
    case = family.specimen_case(name, case_name)
    drive, specimen = family.case_drive_and_specimen(vm, case)
    limits = default_limits(model.machine.drive_full_scale)
    runs: list[tuple[DriveSignal, Record]] = [(drive, specimen_test(vm, drive, specimen, seed=1))]
    errors = [hit_to_break_e_max(runs[0][1], case.velocity_m_s)]
    parents: list[int | None] = [None]
    refusals = []
    for shot in range(3):
        base = base_run_index(errors, "trust", parents)
        previous, record = runs[base]
        result = iterate(method, model, previous, record, case.velocity_m_s, settings)
        result = shrink_result(result, previous, trust_scale(errors, parents, base), limits)
        if not result.safety.ok:
            refusals.append(result.safety.summary())
            break
        new = result.drive
        report = check_drive(new, previous, result.window, limits)
        if not report.ok:
            refusals.append(report.summary())
            break
        record = specimen_test(vm, new, specimen, seed=2 + shot)
        runs.append((new, record))
        errors.append(hit_to_break_e_max(record, case.velocity_m_s))
        parents.append(base)
    return errors, refusals


@pytest.mark.parametrize("method, overrides", METHODS, ids=[m for m, _ in METHODS])
@pytest.mark.parametrize("case_name", CASES)
@pytest.mark.parametrize("name", [m.name for m in family.members()])
def test_every_drive_is_safe_on_every_machine(
    name: str, case_name: str, method: str, overrides: dict[str, float]
) -> None:
    errors, refusals = learn(method, IterationSettings(**overrides), name, case_name)
    assert refusals == []
    assert len(errors) == 4
    if method == "model-based":
        # After the first shot (errors[1]) no run is worse than the initial run.
        assert max(errors[2:]) <= errors[0], errors
