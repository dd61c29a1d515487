"""Table 1 beyond the paper: the model-based method beside linear c₁ = 1, with and without scatter.

Two scenarios on the virtual machine, each with the model *identified* from the
machine's simulated identification records (never its truth):

* **nominal** — the paper's Section 6 conditions: identical specimens, no timing or
  mounting scatter (only sensor noise differs between runs);
* **variation** — every run draws ±5 % specimen strength (one standard deviation), ±1 ms
  run-up timing jitter and the virtual machine's default grip and start-position
  tolerances (:class:`hrt_gui.machine.variation.Variation`), as in a real test series.

For each of the four Table 1 cases the initial run uses the identified model's constant
drive (slack set once so the grips take the specimen at 42 ms on the nominal run); each
method then iterates three times, each from the latest run (``model_based_base="best"``
lets the model-based method learn from the best run so far, :mod:`hrt_gui.learning.base_run`).
e_max/e_mean are eq. 35 as written on the record (force > 1 kN, velocity from the LVDT
through the 500 Hz zero-phase filter), the metric of the paper's Table 1; ``e_max_test``
beside them is e_max over the test itself, hit → break
(:func:`~hrt_gui.signals.metrics.trial_errors`), the headline figure of the family
benchmark. Drives that fail the safety check are clipped (as ``--clip``) and counted.

Goals of the model-based method (eq. 35): nominal, worst case over the cases of e_max
after iterations 1/2/3 at most 25/10/5 % of the initial run; with variation at most 15 %
after three iterations.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrt_gui.experiments.identified import identified_model
from hrt_gui.learning.base_run import base_run_index
from hrt_gui.learning.model_based.iteration import model_based_iteration
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.learning.paper.linear import linear_iteration
from hrt_gui.learning.settings import IterationSettings
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, Record
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import trial_errors
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report

#: Method keys of the comparison.
METHODS = ("model-based", "linear_c1_1")
METHOD_LABELS = {"model-based": "model-based", "linear_c1_1": "linear, c1 = 1"}
#: Goals of the model-based method: worst-case e_max in % of the initial run after
#: iterations 1, 2, 3.
NOMINAL_GOAL_PERCENT = (25.0, 10.0, 5.0)
VARIATION_GOAL_PERCENT = 15.0
#: The paper's best (linear c₁ = 1, Table 1a) worst case over the four cases, % per iteration.
PAPER_BEST_WORST_PERCENT = (46.9, 27.5, 19.6)


def variation_scenario() -> Any:
    """±5 % strength, ±1 ms run-up jitter, default grip/start tolerances (one sigma)."""
    from hrt_gui.machine.variation import Variation

    return Variation(strength_scatter=0.05, runup_jitter_s=1.0e-3)


@dataclass(frozen=True)
class BeyondConfig:
    """What :func:`run_beyond` runs."""

    iterations: int = 3
    cases: tuple[tuple[float, float], ...] = (
        (2.5, 50e3),
        (2.5, 100e3),
        (5.0, 50e3),
        (5.0, 100e3),
    )
    methods: tuple[str, ...] = METHODS
    variation: bool = False
    seed: int = 0
    rate_Hz: float = 10_000.0
    duration_s: float = 0.075
    hit_time_s: float = 0.042
    settings: IterationSettings = field(default_factory=IterationSettings)
    options: ModelBasedOptions = field(default_factory=ModelBasedOptions)
    #: Which run the model-based method learns from (:mod:`hrt_gui.learning.base_run`);
    #: linear c₁ = 1 always learns from the latest run, as in the paper.
    model_based_base: str = "latest"


@dataclass
class BeyondResult:
    """``e_max[method][case]``, ``e_mean[...]`` (eq. 35) and ``e_max_test[...]`` (over the
    test, hit → break): lists [initial, iteration 1, ...]."""

    config: BeyondConfig
    e_max: dict[str, list[list[float]]]
    e_mean: dict[str, list[list[float]]]
    e_max_test: dict[str, list[list[float]]]
    clipped: dict[str, list[list[bool]]]
    model: PlantModel

    def _table(self, metric: str) -> dict[str, list[list[float]]]:
        tables = {"e_max": self.e_max, "e_mean": self.e_mean, "e_max_test": self.e_max_test}
        if metric not in tables:
            raise ValueError(f"unknown metric {metric!r}")
        return tables[metric]

    def percent(self, method: str, metric: str = "e_max") -> list[list[float]]:
        """Per case, each run in % of that case's initial run."""
        table = self._table(metric)
        return [[100.0 * v / row[0] for v in row] for row in table[method]]

    def worst_percent(self, method: str, metric: str = "e_max") -> list[float]:
        """Worst case over the cases, % of the initial run, per iteration (0 = initial)."""
        rows = self.percent(method, metric)
        return [max(r[k] for r in rows) for k in range(len(rows[0]))]

    def goals(self, method: str = "model-based") -> list[tuple[str, float, float, bool]]:
        """``(name, measured %, goal %, met)`` of the model-based method's goals for a method."""
        worst = self.worst_percent(method)
        if self.config.variation:
            k = min(3, len(worst) - 1)
            return [(f"iteration {k}", worst[k], VARIATION_GOAL_PERCENT, worst[k] <= 15.0)]
        return [
            (f"iteration {k}", worst[k], goal, worst[k] <= goal)
            for k, goal in zip(range(1, len(worst)), NOMINAL_GOAL_PERCENT, strict=False)
        ]

    def markdown(self, metric: str = "e_max") -> str:
        """A markdown table: rows runs per method, columns the cases (m/s and %)."""
        table = self._table(metric)
        cases = [f"{v:g} m/s, {f / 1e3:g} kN" for v, f in self.config.cases]
        name = {"e_max": "e_max (eq. 35)", "e_mean": "e_mean (eq. 35)"}.get(
            metric, "e_max over the test"
        )
        head = f"| {name} ({'variation' if self.config.variation else 'nominal'}) | "
        lines = [head + " | ".join(cases) + " | worst |", "|---" * (len(cases) + 2) + "|"]
        first = self.config.methods[0]
        initial = [row[0] for row in table[first]]
        cells = [f"{v:.3f} (100%)" for v in initial]
        lines.append("| initial run | " + " | ".join(cells) + " | 100% |")
        for method in self.config.methods:
            pct = self.percent(method, metric)
            for k in range(1, self.config.iterations + 1):
                cells = [
                    f"{table[method][c][k]:.3f} ({pct[c][k]:.0f}%)"
                    + ("*" if self.clipped[method][c][k] else "")
                    for c in range(len(cases))
                ]
                worst = max(pct[c][k] for c in range(len(cases)))
                label = METHOD_LABELS.get(method, method)
                lines.append(f"| it. {k} {label} | " + " | ".join(cells) + f" | {worst:.0f}% |")
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready: values, percentages, worst cases and goals per method."""
        return {
            "scenario": "variation" if self.config.variation else "nominal",
            "cases": [list(c) for c in self.config.cases],
            "methods": {
                m: {
                    "e_max": self.e_max[m],
                    "e_mean": self.e_mean[m],
                    "e_max_test": self.e_max_test[m],
                    "e_max_percent": self.percent(m),
                    "e_mean_percent": self.percent(m, "e_mean"),
                    "worst_e_max_percent": self.worst_percent(m),
                    "worst_e_max_test_percent": self.worst_percent(m, "e_max_test"),
                    "clipped": self.clipped[m],
                }
                for m in self.config.methods
            },
            "goals": {m: self.goals(m) for m in self.config.methods},
            "model": self.model.parameters(),
        }


def _errors(record: Record, target: float) -> tuple[float, float, float]:
    """e_max, e_mean (eq. 35 as written) and e_max over the test (hit → break), m/s."""
    velocity = record_velocity(record)
    errors = trial_errors(record.time_s, velocity, target, record.force_N)
    return errors.eq35.e_max_m_s, errors.eq35.e_mean_m_s, errors.hit_to_break.e_max_m_s


def _next_drive(
    method: str,
    model: PlantModel,
    drive: DriveSignal,
    record: Record,
    target: float,
    config: BeyondConfig,
) -> tuple[DriveSignal, bool]:
    if method == "model-based":
        result = model_based_iteration(
            model, drive, record, target, config.settings, clip=True, options=config.options
        )
    elif method == "linear_c1_1":
        settings = config.settings.with_updates(method="linear", c1=1.0)
        result = linear_iteration(model, drive, record, target, settings, clip=True)
    else:
        raise ValueError(f"unknown method {method!r}")
    result.safety.raise_if_unsafe(record.source)
    return result.drive, bool(result.safety.clipped)


def run_beyond(
    config: BeyondConfig | None = None,
    *,
    model: PlantModel | None = None,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> BeyondResult:
    """Run one scenario for every method and case (module docstring)."""
    from hrt_gui.machine import VirtualMachine
    from hrt_gui.machine.procedures import slack_for_hit_time, specimen_test, table1_specimen

    config = config or BeyondConfig()
    model = model or identified_model(config.seed)
    vm = VirtualMachine.default()
    variation = variation_scenario() if config.variation else None
    e_max: dict[str, list[list[float]]] = {m: [] for m in config.methods}
    e_mean: dict[str, list[list[float]]] = {m: [] for m in config.methods}
    e_max_test: dict[str, list[list[float]]] = {m: [] for m in config.methods}
    clipped: dict[str, list[list[bool]]] = {m: [] for m in config.methods}
    total = len(config.cases) * len(config.methods) * config.iterations
    done = 0
    for c, (velocity, force) in enumerate(config.cases):
        initial = constant_drive(model, velocity, config.duration_s, config.rate_Hz)
        specimen = table1_specimen(force, slack_for_hit_time(vm, initial, config.hit_time_s))
        base_seed = config.seed + 1000 * (c + 1)
        first = specimen_test(vm, initial, specimen, seed=base_seed, variation=variation)
        first_errors = _errors(first, velocity)
        for method in config.methods:
            drives, records = [initial], [first]
            maxima, means, clips = [first_errors[0]], [first_errors[1]], [False]
            tests = [first_errors[2]]
            parents: list[int | None] = [None]
            policy = config.model_based_base if method == "model-based" else "latest"
            for k in range(1, config.iterations + 1):
                check(cancel)
                base = base_run_index(maxima, policy, parents)
                parents.append(base)
                drive, was_clipped = _next_drive(
                    method, model, drives[base], records[base], velocity, config
                )
                record = specimen_test(vm, drive, specimen, seed=base_seed + k, variation=variation)
                drives.append(drive)
                records.append(record)
                errors = _errors(record, velocity)
                maxima.append(errors[0])
                means.append(errors[1])
                tests.append(errors[2])
                clips.append(was_clipped)
                done += 1
                report(progress, done / total, f"{method}, case {c + 1}, iteration {k}")
            e_max[method].append(maxima)
            e_mean[method].append(means)
            e_max_test[method].append(tests)
            clipped[method].append(clips)
    return BeyondResult(config, e_max, e_mean, e_max_test, clipped, model)


def worst_case_summary(result: BeyondResult) -> str:
    """One line per method: worst-case e_max % per iteration and the goals."""
    lines = []
    for method in result.config.methods:
        worst = result.worst_percent(method)
        goals = ", ".join(
            f"{name}: {value:.0f}% (goal <= {goal:.0f}%: {'met' if ok else 'NOT met'})"
            for name, value, goal, ok in result.goals(method)
        )
        test = result.worst_percent(method, "e_max_test")
        lines.append(
            f"{METHOD_LABELS.get(method, method)}: worst e_max (eq. 35) "
            + " / ".join(f"{w:.0f}%" for w in worst[1:])
            + "; over the test "
            + " / ".join(f"{w:.0f}%" for w in test[1:])
            + f" | {goals}"
        )
    return "\n".join(lines)


def percent_array(values: list[list[float]]) -> np.ndarray:
    """Rows of runs as an array in % of each row's first value (for plots and tests)."""
    array = np.asarray(values, dtype=np.float64)
    return 100.0 * array / array[:, :1]
