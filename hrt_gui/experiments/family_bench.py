"""The learning methods judged on the family of shipped machines (``hrt bench machines``).

One machine is not evidence (:mod:`hrt_gui.machine.family`): this benchmark runs the default
method (:data:`~hrt_gui.learning.settings.DEFAULT_METHOD`) and the paper's linear c₁ = 1
(Section 4.2, eq. 19) on every shipped machine, the held-out ones judged in their own
rows. Per machine:

1. The model is identified once from the machine's simulated Section 4.3 tests
   (:func:`hrt_gui.experiments.identified.family_identified_model`); its truth is never
   read by the controller.
2. Per specimen case (:data:`hrt_gui.machine.family.SPECIMEN_CASES`) the initial run plays
   the identified model's constant drive (:func:`constant_drive`); the grips are set once,
   as an operator would, so they take the specimen at 42 ms on that drive. The default
   method learns from the run the product's default policy picks
   (:data:`~hrt_gui.learning.settings.DEFAULT_LEARN_FROM`, :mod:`hrt_gui.learning.base_run`,
   the GUI's default too; ``learn_from`` in the configuration), the paper's method from its
   latest run; iteration ``k`` of both methods shares one sensor
   noise seed (and, in scatter mode, one specimen draw), so the methods differ by what
   they do.
3. Every run is measured by :func:`hrt_gui.signals.metrics.trial_errors`: e_max / e_mean
   over the test itself (hit to break, the headline), eq. 35 as written beside it, and
   the post-break overshoot.

A drive the safety gate refuses (:func:`~hrt_gui.learning.safety.checks.check_drive`, no
clipping) or a method that cannot compute one is counted in its row (``refused``, with
the reason) and is never played: the operator replays the last drive that was played, and
that shot's errors fill the row, so the table shows what the operator gets.

**Scatter mode** (``scatter`` draws): every shot has a new specimen and mounting
(:data:`SCATTER`: strength and elongation ±5 %, grip ±0.5 mm, run-up ±0.5 ms, one sigma;
:class:`~hrt_gui.machine.variation.Variation`), each draw an independent series.

The work is split into one task per machine × case × draw, run on a process pool
(``jobs`` workers; ``jobs=1`` runs in this process). Every seed depends only on the
machine's place in the catalogue, the case, the draw and the iteration, so the rows do not
depend on ``jobs`` or on which machines are selected.
"""

from __future__ import annotations

import math
import multiprocessing
import os
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from typing import Any

from hrt_gui.errors import Cancelled, InputError
from hrt_gui.experiments.identified import family_identified_model
from hrt_gui.experiments.series_run import learn_series
from hrt_gui.learning.base_run import POLICIES
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.learning.settings import (
    DEFAULT_LEARN_FROM,
    DEFAULT_METHOD,
    IterationSettings,
)
from hrt_gui.machine import family
from hrt_gui.machine.procedures import slack_for_hit_time, specimen_test
from hrt_gui.machine.specimens import ElasticPlasticSpecimen
from hrt_gui.machine.variation import Variation
from hrt_gui.machine.virtual_machine import VirtualMachine
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, Record
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import trial_errors
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report

#: Method keys of the benchmark: the default method and the paper's linear c₁ = 1.
METHODS = (DEFAULT_METHOD, "linear_c1_1")
METHOD_LABELS = {DEFAULT_METHOD: f"{DEFAULT_METHOD} (default)", "linear_c1_1": "linear, c1 = 1"}
#: The registry method and settings changes behind each key.
_METHOD_CALLS: dict[str, tuple[str, dict[str, Any]]] = {
    DEFAULT_METHOD: (DEFAULT_METHOD, {}),
    "linear_c1_1": ("linear", {"c1": 1.0}),
}
#: Test-to-test scatter of scatter mode (one sigma): a new specimen every shot.
SCATTER = Variation(
    strength_scatter=0.05,
    elongation_scatter=0.05,
    runup_jitter_s=0.5e-3,
    grip_tolerance_m=0.5e-3,
    start_position_tolerance_m=0.0,
)
#: Seed strides: draw, machine (place in the catalogue), case; the iteration adds 0..99.
_DRAW_STRIDE, _MACHINE_STRIDE, _CASE_STRIDE = 1_000_000, 10_000, 100


@dataclass(frozen=True)
class MachinesConfig:
    """What :func:`run_machines` runs.

    Attributes
    ----------
    machines
        Shipped machine names; empty means the whole catalogue.
    cases
        Specimen case names to run (e.g. ``("45%-short",)``); empty means all four.
    iterations
        Iterations after the initial run.
    scatter
        0 for the nominal benchmark, else the number of independent scatter draws.
    jobs
        Worker processes; ``None`` means ``os.cpu_count()``.
    seed
        Base seed of the identification tests and of every shot.
    rate_Hz, duration_s, hit_time_s
        Drive rate, drive length, and when the grips take the specimen on the initial run.
    settings
        Iteration settings shared by both methods (method and c₁ are set per method).
    learn_from
        Which earlier run the default method learns from (:mod:`hrt_gui.learning.base_run`;
        default the product's, :data:`~hrt_gui.learning.settings.DEFAULT_LEARN_FROM`).
        The paper's linear method always learns from its latest run.
    """

    machines: tuple[str, ...] = ()
    cases: tuple[str, ...] = ()
    iterations: int = 3
    scatter: int = 0
    jobs: int | None = None
    seed: int = 0
    rate_Hz: float = 10_000.0
    duration_s: float = family.FAMILY_SPECIMEN_DURATION_S
    hit_time_s: float = 0.042
    settings: IterationSettings = field(default_factory=IterationSettings)
    learn_from: str = DEFAULT_LEARN_FROM

    def __post_init__(self) -> None:
        if self.learn_from not in POLICIES:
            raise InputError(
                f"learn from must be one of {', '.join(POLICIES)}, got {self.learn_from!r}"
            )
        if self.iterations < 1:
            raise InputError(f"iterations must be at least 1, got {self.iterations}")
        if self.scatter < 0:
            raise InputError(f"scatter draws must be 0 (nominal) or more, got {self.scatter}")
        if self.jobs is not None and self.jobs < 1:
            raise InputError(f"jobs must be at least 1, got {self.jobs}")

    def selected(self) -> list[tuple[int, family.FamilyMember]]:
        """``(place in the catalogue, member)`` of the selected machines, catalogue order."""
        catalogue = family.members()
        wanted = {family.member(name).name for name in self.machines}  # names checked here
        return [(i, m) for i, m in enumerate(catalogue) if not wanted or m.name in wanted]

    def selected_cases(self, member: family.FamilyMember) -> list[tuple[int, family.SpecimenCase]]:
        """``(index, case)`` of the selected cases of ``member``."""
        known = [c.name for c in member.cases]
        unknown = [c for c in self.cases if c not in known]
        if unknown:
            raise InputError(
                f"no specimen case {unknown[0]!r} (known: {', '.join(known)})", "--cases"
            )
        return [
            (i, c) for i, c in enumerate(member.cases) if not self.cases or c.name in self.cases
        ]

    def to_json(self) -> dict[str, Any]:
        """The configuration as plain values."""
        return {
            "machines": list(self.machines),
            "cases": list(self.cases),
            "iterations": self.iterations,
            "scatter": self.scatter,
            "seed": self.seed,
            "rate_Hz": self.rate_Hz,
            "duration_s": self.duration_s,
            "hit_time_s": self.hit_time_s,
            "learn_from": {DEFAULT_METHOD: self.learn_from, "linear_c1_1": "latest"},
            "scatter_sigma": asdict(SCATTER) if self.scatter else None,
        }


@dataclass(frozen=True)
class CaseTask:
    """One unit of work: the initial run and both methods' iterations of one case."""

    machine: str
    machine_index: int
    held_out: bool
    case: family.SpecimenCase
    case_index: int
    draw: int | None
    model: PlantModel
    config: MachinesConfig

    def shot_seed(self, iteration: int) -> int:
        """Seed of the shot ``iteration`` (0 = initial run) of this case."""
        return (
            self.config.seed
            + _DRAW_STRIDE * (0 if self.draw is None else self.draw + 1)
            + _MACHINE_STRIDE * (self.machine_index + 1)
            + _CASE_STRIDE * self.case_index
            + iteration
        )


@dataclass
class MachinesResult:
    """The rows of a run (one per machine × case × method × iteration [× draw]).

    ``models`` are the identified models' parameters (JSON), ``identified`` the models.
    """

    config: MachinesConfig
    rows: list[dict[str, Any]]
    models: dict[str, dict[str, float]]
    identified: dict[str, PlantModel] = field(default_factory=dict, repr=False)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready: configuration, identified models and rows.

        :func:`hrt_gui.experiments.family_tables.result_json` adds the summary.
        """
        return {
            "config": self.config.to_json(),
            "methods": {m: METHOD_LABELS[m] for m in METHODS},
            "models": self.models,
            "rows": [_json_row(r) for r in self.rows],
        }


def _json_row(row: dict[str, Any]) -> dict[str, Any]:
    """A row with NaN as ``None`` (JSON has no NaN)."""
    return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in row.items()}


def measure(record: Record, target_m_s: float) -> dict[str, float]:
    """The row's figures of one run: over the test (hit → break), eq. 35, overshoot."""
    velocity = record_velocity(record)
    errors = trial_errors(record.time_s, velocity, target_m_s, record.force_N, source=record.source)
    return {
        "e_max_test_m_s": errors.hit_to_break.e_max_m_s,
        "e_mean_test_m_s": errors.hit_to_break.e_mean_m_s,
        "e_max_eq35_m_s": errors.eq35.e_max_m_s,
        "e_mean_eq35_m_s": errors.eq35.e_mean_m_s,
        "overshoot_m_s": float(errors.post_break_overshoot_m_s),
    }


@dataclass(frozen=True)
class CaseRig:
    """What plays a case's shots: the case, the machine, the initial drive, the specimen."""

    task: CaseTask
    vm: VirtualMachine
    initial_drive: DriveSignal
    specimen: ElasticPlasticSpecimen

    def shot(self, drive: DriveSignal, iteration: int) -> Record:
        """The record of ``drive`` played as the case's shot ``iteration`` (its noise seed;
        a new specimen every shot when the case is a scatter draw)."""
        return specimen_test(
            self.vm,
            drive,
            self.specimen,
            seed=self.task.shot_seed(iteration),
            variation=SCATTER if self.task.draw is not None else None,
        )


def case_rig(task: CaseTask) -> CaseRig:
    """The rig of one case: the identified model's constant drive, grips set to the hit time."""
    config = task.config
    vm = family.member(task.machine).machine()
    initial = constant_drive(task.model, task.case.velocity_m_s, config.duration_s, config.rate_Hz)
    specimen = task.case.specimen(slack_for_hit_time(vm, initial, config.hit_time_s))
    return CaseRig(task, vm, initial, specimen)


def run_case(
    task: CaseTask,
    on_shot: Callable[[str, int, Record], None] | None = None,
    on_drive: Callable[[str, int, DriveSignal], None] | None = None,
) -> list[dict[str, Any]]:
    """The rows of one case: the initial run, then each method's iterations.

    Runs in a worker process; it sees only the identified model and the virtual machine
    that plays the drives.

    Parameters
    ----------
    task
        The case, its draw and its identified model.
    on_shot
        Called in this process with ``(method, iteration, record)`` of every row (the
        initial run once per method), to look at the records themselves.
    on_drive
        Called likewise with ``(method, iteration, drive)``: the drive each row's shot
        played (a refused drive's row played the last one again).
    """
    config = task.config
    target = task.case.velocity_m_s
    rig = case_rig(task)
    initial = rig.initial_drive
    shot = rig.shot
    first = shot(initial, 0)
    first_figures = measure(first, target)
    rows = []
    for method in METHODS:
        name, changes = _METHOD_CALLS[method]
        settings = config.settings.with_updates(**changes)
        policy = config.learn_from if method == DEFAULT_METHOD else "latest"
        rows.append(_row(task, method, 0, first_figures, first_figures, None))
        if on_shot is not None:
            on_shot(method, 0, first)
        if on_drive is not None:
            on_drive(method, 0, initial)
        steps = learn_series(
            name,
            task.model,
            initial,
            first,
            shot,
            lambda record: measure(record, target),
            target,
            settings,
            config.iterations,
            policy,
            first_figures=first_figures,
        )
        for step in steps:
            rows.append(
                _row(task, method, step.iteration, step.figures, first_figures, step.refusal)
            )
            if on_shot is not None:
                on_shot(method, step.iteration, step.record)
            if on_drive is not None:
                on_drive(method, step.iteration, step.drive)
    return rows


def _row(
    task: CaseTask,
    method: str,
    iteration: int,
    figures: Mapping[str, float],
    initial: Mapping[str, float],
    refusal: str | None,
) -> dict[str, Any]:
    def percent(key: str) -> float:
        return 100.0 * figures[key] / initial[key] if initial[key] > 0 else math.nan

    return {
        "machine": task.machine,
        "held_out": task.held_out,
        "case": task.case.name,
        "velocity_m_s": task.case.velocity_m_s,
        "breaking_force_N": task.case.breaking_force_N,
        "draw": task.draw,
        "method": method,
        "iteration": iteration,
        **figures,
        "refused": refusal is not None,
        "refusal": refusal,
        "percent_of_initial_test": percent("e_max_test_m_s"),
        "percent_of_initial_eq35": percent("e_max_eq35_m_s"),
        "e_mean_percent_of_initial_test": percent("e_mean_test_m_s"),
        "e_mean_percent_of_initial_eq35": percent("e_mean_eq35_m_s"),
    }


def _pool_map(
    function: Callable[[Any], Any],
    items: list[Any],
    jobs: int,
    on_done: Callable[[int, Any], None],
    cancel: CancelToken | None,
) -> list[Any]:
    """``[function(item) ...]`` on ``jobs`` processes (in this one for 1), in item order."""
    results: list[Any] = [None] * len(items)
    if jobs == 1 or len(items) <= 1:
        for i, item in enumerate(items):
            check(cancel)
            results[i] = function(item)
            on_done(i, results[i])
        return results
    # spawn: a forked worker would inherit the parent's BLAS and numba threads mid-state.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, len(items)), mp_context=context) as pool:
        futures: dict[Future[Any], int] = {pool.submit(function, x): i for i, x in enumerate(items)}
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            if cancel is not None and cancel.cancelled:
                pool.shutdown(wait=True, cancel_futures=True)
                raise Cancelled("cancelled by the user")
            for future in done:
                i = futures[future]
                results[i] = future.result()
                on_done(i, results[i])
    return results


def run_machines(
    config: MachinesConfig | None = None,
    *,
    models: dict[str, PlantModel] | None = None,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> MachinesResult:
    """Run the benchmark (module docstring).

    Parameters
    ----------
    config
        What to run; default every machine, every case, 3 iterations, nominal.
    models
        Models already identified from the machines' records, by machine name; the
        machines missing here are identified.
    progress, cancel
        Progress callback (fraction, message) and cancel token.
    """
    config = config or MachinesConfig()
    jobs = config.jobs or os.cpu_count() or 1
    selected = config.selected()
    cases = {m.name: config.selected_cases(m) for _, m in selected}
    known = dict(models or {})
    to_identify = [m.name for _, m in selected if m.name not in known]
    draws: list[int | None] = list(range(config.scatter)) if config.scatter else [None]
    n_tasks = sum(len(c) for c in cases.values()) * len(draws)
    # Identification costs about as much as two cases of shots.
    total = 2 * len(to_identify) + n_tasks
    done = 0

    def step(message: str, weight: int = 1) -> None:
        nonlocal done
        done += weight
        report(progress, done / total, message)

    report(progress, 0.0, f"identifying {len(to_identify)} machines")
    models_found = _pool_map(
        _identify_task,
        [(n, config.seed) for n in to_identify],
        jobs,
        lambda i, _: step(f"{to_identify[i]}: model identified", 2),
        cancel,
    )
    known.update(zip(to_identify, models_found, strict=True))
    tasks = [
        CaseTask(m.name, index, m.held_out, case, c, draw, known[m.name], config)
        for draw in draws
        for index, m in selected
        for c, case in cases[m.name]
    ]

    def case_done(i: int, _: Any) -> None:
        t = tasks[i]
        where = "" if t.draw is None else f", draw {t.draw + 1}"
        step(f"{t.machine} {t.case.name}{where}")

    per_task = _pool_map(run_case, tasks, jobs, case_done, cancel)
    rows = [row for task_rows in per_task for row in task_rows]
    return MachinesResult(
        config,
        rows,
        {m.name: known[m.name].parameters() for _, m in selected},
        {m.name: known[m.name] for _, m in selected},
    )


def _identify_task(item: tuple[str, int]) -> PlantModel:
    """Worker entry: the model of machine ``item[0]`` identified from its records."""
    return family_identified_model(*item)


def rows_where(rows: Iterable[dict[str, Any]], **match: Any) -> list[dict[str, Any]]:
    """The rows whose fields equal ``match`` (e.g. ``method="linear_c1_1", iteration=2``)."""
    return [r for r in rows if all(r[k] == v for k, v in match.items())]
