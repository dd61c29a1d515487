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
method then iterates three times as the product's series does
(:func:`hrt_gui.experiments.series_run.learn_series`): the model-based method from the run
the product's default policy picks (:data:`~hrt_gui.learning.settings.DEFAULT_LEARN_FROM`,
``model_based_base``), with the ratio test and the forecast plant of its series; linear
c₁ = 1 from its latest run, as in the paper.
e_max/e_mean are eq. 35 as written on the record (force > 1 kN, velocity from the LVDT
through the 500 Hz zero-phase filter), the metric of the paper's Table 1; ``e_max_test``
beside them is e_max over the test itself, hit → break
(:func:`~hrt_gui.signals.metrics.trial_errors`), the headline figure of the family
benchmark. Every method keeps the drive limits inside its update, so nothing is clipped: a
drive the safety gate refuses is not played (the latest played one is shot again) and
is counted.

Goals of the model-based method (eq. 35): nominal, worst case over the cases of e_max
after iterations 1/2/3 at most 25/10/5 % of the initial run; with variation at most 15 %
after three iterations.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from hrt_gui.experiments.identified import identified_model
from hrt_gui.experiments.series_run import TEST_KEY, learn_series
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.learning.settings import DEFAULT_LEARN_FROM, IterationSettings
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, Record
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import trial_errors
from hrt_gui.tasks import CancelToken, ProgressCallback, report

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
    #: Which run the model-based method learns from (:mod:`hrt_gui.learning.base_run`);
    #: linear c₁ = 1 always learns from the latest run, as in the paper.
    model_based_base: str = DEFAULT_LEARN_FROM


@dataclass
class BeyondResult:
    """``e_max[method][case]``, ``e_mean[...]`` (eq. 35) and ``e_max_test[...]`` (over the
    test, hit → break): lists [initial, iteration 1, ...]."""

    config: BeyondConfig
    e_max: dict[str, list[list[float]]]
    e_mean: dict[str, list[list[float]]]
    e_max_test: dict[str, list[list[float]]]
    refused: dict[str, list[list[bool]]]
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
                    + (" (refused)" if self.refused[method][c][k] else "")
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
                    "refused": self.refused[m],
                }
                for m in self.config.methods
            },
            "goals": {m: self.goals(m) for m in self.config.methods},
            "model": self.model.parameters(),
        }


def _figures(record: Record, target: float) -> dict[str, float]:
    """e_max, e_mean (eq. 35 as written) and e_max over the test (hit → break), m/s."""
    velocity = record_velocity(record)
    errors = trial_errors(record.time_s, velocity, target, record.force_N)
    return {
        "e_max_m_s": errors.eq35.e_max_m_s,
        "e_mean_m_s": errors.eq35.e_mean_m_s,
        TEST_KEY: errors.hit_to_break.e_max_m_s,
    }


def _shot(
    vm: Any, specimen: Any, base_seed: int, variation: Any, drive: DriveSignal, k: int
) -> Record:
    """Shot ``k`` of a case: its own sensor-noise seed (and scatter draw)."""
    from hrt_gui.machine.procedures import specimen_test

    return specimen_test(vm, drive, specimen, seed=base_seed + k, variation=variation)


#: Registry method and settings changes of each method key.
_METHOD_CALLS: dict[str, tuple[str, dict[str, Any]]] = {
    "model-based": ("model-based", {}),
    "linear_c1_1": ("linear", {"c1": 1.0}),
}


def run_beyond(
    config: BeyondConfig | None = None,
    *,
    model: PlantModel | None = None,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> BeyondResult:
    """Run one scenario for every method and case (module docstring)."""
    from hrt_gui.machine import VirtualMachine
    from hrt_gui.machine.procedures import slack_for_hit_time, table1_specimen

    config = config or BeyondConfig()
    for method in config.methods:
        if method not in _METHOD_CALLS:
            raise ValueError(f"unknown method {method!r}")
    model = model or identified_model(config.seed)
    vm = VirtualMachine.default()
    variation = variation_scenario() if config.variation else None
    tables: dict[str, dict[str, list[list[float]]]] = {
        key: {m: [] for m in config.methods} for key in ("e_max_m_s", "e_mean_m_s", TEST_KEY)
    }
    refused: dict[str, list[list[bool]]] = {m: [] for m in config.methods}
    total = len(config.cases) * len(config.methods) * config.iterations
    done = 0
    for c, (velocity, force) in enumerate(config.cases):
        initial = constant_drive(model, velocity, config.duration_s, config.rate_Hz)
        specimen = table1_specimen(force, slack_for_hit_time(vm, initial, config.hit_time_s))
        base_seed = config.seed + 1000 * (c + 1)

        shot = partial(_shot, vm, specimen, base_seed, variation)
        first = shot(initial, 0)
        first_figures = _figures(first, velocity)
        for method in config.methods:
            name, changes = _METHOD_CALLS[method]
            policy = config.model_based_base if method == "model-based" else "latest"
            runs = [first_figures]
            refusals = [False]
            for step in learn_series(
                name,
                model,
                initial,
                first,
                shot,
                lambda record, target=velocity: _figures(record, target),
                velocity,
                config.settings.with_updates(**changes),
                config.iterations,
                policy,
                cancel,
                first_figures=first_figures,
            ):
                runs.append(dict(step.figures))
                refusals.append(step.refusal is not None)
                done += 1
                report(
                    progress, done / total, f"{method}, case {c + 1}, iteration {step.iteration}"
                )
            for key, table in tables.items():
                table[method].append([run[key] for run in runs])
            refused[method].append(refusals)
    return BeyondResult(
        config,
        tables["e_max_m_s"],
        tables["e_mean_m_s"],
        tables[TEST_KEY],
        refused,
        model,
    )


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
            f"{METHOD_LABELS.get(method, method)}: worst e_max over the test "
            + " / ".join(f"{w:.0f}%" for w in test[1:])
            + "; eq. 35 as written "
            + " / ".join(f"{w:.0f}%" for w in worst[1:])
            + f" | goals on eq. 35 as written: {goals}"
        )
    return "\n".join(lines)


def percent_array(values: list[list[float]]) -> np.ndarray:
    """Rows of runs as an array in % of each row's first value (for plots and tests)."""
    array = np.asarray(values, dtype=np.float64)
    return 100.0 * array / array[:, :1]
