"""The paper's Table 1 on the virtual machine, with a model identified from its records.

What runs (Section 6 of the paper, with this project's virtual machine in place of the
paper's "very detailed model"):

1. The standard identification tests are simulated
   (:func:`hrt_gui.machine.procedures.standard_identification_set`) and the model is
   identified from those records alone (:func:`hrt_gui.identification.pipeline.identify`
   with the operator's datasheet); the virtual machine's truth is never read.
2. For each case (target velocity, breaking force): the initial drive is the constant
   calibration-table drive of the *identified* model (:func:`constant_drive`); the
   specimen slack is set once, as an operator would, so that the grips take the specimen
   at 42 ms; the initial run is shared by all methods.
3. Each method iterates three times, each run with fresh sensor noise. Every method keeps
   the drive limits inside its update (the paper's methods: the projection after eq. 28),
   so nothing is clipped; a drive the safety gate refuses, or an update that fails, is
   not played — the last drive played is shot again — and the refusal is counted
   (``refused_runs`` in the JSON).
4. e_max and e_mean (eq. 35, force > 1 kN, velocity from the LVDT by the 500 Hz zero-phase
   filter) of every run, beside the paper's values.

Method schedules (the paper's Table 1 rows):

========================= ==================================================
key                       iterations 1, 2, 3
========================= ==================================================
linear_c1_0               linear c₁ = 0, 0, 0
linear_c1_0.5             linear c₁ = 0.5, 0.5, 0.5
linear_c1_1               linear c₁ = 1, 1, 1
nonlinear                 nonlinear, nonlinear, nonlinear
nonlinear_with_velocity   nonlinear, nonlinear, nonlinear with velocity error
nonlinear_then_linear     nonlinear, nonlinear, linear c₁ = 0.5
========================= ==================================================

As diagnostics each run also reports ``e_max_to_fracture``: the maximum error over the test
samples up to the fracture (``velocity_errors(..., until_fracture=True)``: the last
sample at which the load cell's force, its ringing taken out by a running median, still
holds half its peak), and ``fracture_s``, its instant. They separate tracking
during loading from what happens after a fracture that moved in time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrt_gui.errors import HrtError
from hrt_gui.experiments.identified import identified_model
from hrt_gui.experiments.paper_table1 import CASE_LABELS, CASES, METHOD_KEYS, paper_value
from hrt_gui.learning.methods import iterate
from hrt_gui.learning.paper.initial import constant_drive
from hrt_gui.learning.settings import IterationSettings
from hrt_gui.model.plant_model import PlantModel
from hrt_gui.record import DriveSignal, FloatArray, Record
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.metrics import fracture_index, record_errors
from hrt_gui.tasks import CancelToken, ProgressCallback, check, report

#: Per method: (method name, c₁) for iterations 1, 2, 3, ... (the last entry repeats).
SCHEDULES: dict[str, tuple[tuple[str, float | None], ...]] = {
    "linear_c1_0": (("linear", 0.0),),
    "linear_c1_0.5": (("linear", 0.5),),
    "linear_c1_1": (("linear", 1.0),),
    "nonlinear": (("nonlinear", None),),
    "nonlinear_with_velocity": (
        ("nonlinear", None),
        ("nonlinear", None),
        ("nonlinear-velocity", None),
    ),
    "nonlinear_then_linear": (("nonlinear", None), ("nonlinear", None), ("linear", 0.5)),
}

#: Human-readable row labels.
METHOD_LABELS = {
    "linear_c1_0": "linear, c1 = 0",
    "linear_c1_0.5": "linear, c1 = 0.5",
    "linear_c1_1": "linear, c1 = 1",
    "nonlinear": "nonlinear",
    "nonlinear_with_velocity": "nonlin. w/ vel. (3rd)",
    "nonlinear_then_linear": "nonlin. w/ lin. (3rd, c1 = 0.5)",
}


@dataclass(frozen=True)
class Table1Config:
    """What the benchmark runs.

    Attributes
    ----------
    iterations
        Iterations after the initial run (the paper: 3).
    methods
        Method keys of :data:`SCHEDULES` to run.
    cases
        (velocity m/s, breaking force N) pairs; default the paper's four.
    seed
        Base seed of the identification tests and of the runs' sensor noise.
    rate_Hz, duration_s, hit_time_s
        Drive rate, drive length, and when the grips take the specimen in the initial run.
    settings
        Iteration settings shared by all methods (method and c₁ are set per schedule).
    """

    iterations: int = 3
    methods: tuple[str, ...] = METHOD_KEYS
    cases: tuple[tuple[float, float], ...] = CASES
    seed: int = 0
    rate_Hz: float = 10_000.0
    duration_s: float = 0.075
    hit_time_s: float = 0.042
    settings: IterationSettings = field(default_factory=IterationSettings)


@dataclass
class Run:
    """One simulated test of the benchmark."""

    drive: DriveSignal
    record: Record
    velocity_m_s: FloatArray
    e_max: float
    e_mean: float
    e_max_to_fracture: float
    fracture_s: float
    #: Why the iteration's drive was not played (None: it was).
    refusal: str | None = None
    method: str = "initial"


@dataclass
class Table1Result:
    """All runs: ``runs[method][case]`` is the list [initial, iteration 1, ...]."""

    config: Table1Config
    model: PlantModel
    runs: dict[str, list[list[Run]]]

    def values(self, method: str, metric: str) -> list[list[float]]:
        """``[[case values] per run]`` of a metric: a :class:`Run` attribute name."""
        per_case = self.runs[method]
        rows = len(per_case[0])
        return [
            [float(getattr(per_case[c][k], metric)) for c in range(len(per_case))]
            for k in range(rows)
        ]

    def to_json(self) -> dict[str, Any]:
        """``{"cases": [...], "methods": {NAME: {"e_max": [[...]], "e_mean": [[...]]}}}``.

        Row 0 of each method is the initial run (the same for all methods), rows 1..n the
        iterations. Percentages are relative to row 0; ``paper`` holds Table 1's values
        (``None`` where the paper has no row).
        """
        methods: dict[str, Any] = {}
        for key in self.runs:
            entry: dict[str, Any] = {"label": METHOD_LABELS.get(key, key)}
            for metric in ("e_max", "e_mean"):
                rows = self.values(key, metric)
                entry[metric] = rows
                entry[f"{metric}_percent"] = [
                    [100.0 * v / rows[0][c] for c, v in enumerate(row)] for row in rows
                ]
                entry[f"paper_{metric}"] = [
                    _list(paper_value(metric, key, k)) for k in range(len(rows))
                ]
            entry["e_max_to_fracture"] = self.values(key, "e_max_to_fracture")
            entry["fracture_s"] = self.values(key, "fracture_s")
            entry["refused_runs"] = [
                [self.runs[key][c][k].refusal is not None for c in range(len(self.runs[key]))]
                for k in range(len(self.runs[key][0]))
            ]
            methods[key] = entry
        return {
            "cases": [case_label(v, f) for v, f in self.config.cases],
            "rows": ["initial"] + [f"iteration {k}" for k in range(1, self.config.iterations + 1)],
            "methods": methods,
            "model": {
                **self.model.parameters(),
                "c1_by_velocity": {str(k): v for k, v in self.model.c1_by_velocity.items()},
            },
            "source": "hrt_gui.experiments.table1 on the virtual machine; paper values from"
            " Table 1 of the seed paper (hrt_gui.experiments.paper_table1)",
        }


def _list(values: tuple[float, ...] | None) -> list[float] | None:
    return None if values is None else list(values)


def case_label(velocity: float, force: float) -> str:
    for (v, f), label in zip(CASES, CASE_LABELS, strict=True):
        if v == velocity and f == force:
            return label
    return f"{velocity:g} m/s, {force / 1e3:g} kN"


def measure(record: Record, target_m_s: float, drive: DriveSignal, method: str) -> Run:
    """e_max, e_mean (eq. 35), and the e_max up to the fracture, of a run."""
    velocity = record_velocity(record)
    metrics, loading = record_errors(record.time_s, velocity, target_m_s, record.force_N)
    fracture = fracture_index(record.force_N, record.sample_rate_Hz)
    return Run(
        drive,
        record,
        velocity,
        metrics.e_max_m_s,
        metrics.e_mean_m_s,
        loading.e_max_m_s,
        float(record.time_s[fracture]),
        method=method,
    )


def run_table1(
    config: Table1Config | None = None,
    *,
    model: PlantModel | None = None,
    progress: ProgressCallback | None = None,
    cancel: CancelToken | None = None,
) -> Table1Result:
    """Run the benchmark (see the module docstring).

    Parameters
    ----------
    config
        What to run; default the paper's full table.
    model
        A model to use instead of identifying one (it must come from records too).
    progress, cancel
        Progress callback (fraction, message) and cancel token.
    """
    from hrt_gui.machine import VirtualMachine
    from hrt_gui.machine.procedures import slack_for_hit_time, specimen_test, table1_specimen

    config = config or Table1Config()
    unknown = [m for m in config.methods if m not in SCHEDULES]
    if unknown:
        from hrt_gui.errors import InputError

        raise InputError(
            f"unknown Table 1 method {unknown[0]!r} (choose from {', '.join(SCHEDULES)})"
        )
    identification_share = 0.15 if model is None else 0.0
    if model is None:
        model = identified_model(
            config.seed,
            progress=_scaled(progress, 0.0, identification_share),
            cancel=cancel,
        )
    vm = VirtualMachine.default()
    total = len(config.cases) * (1 + len(config.methods) * config.iterations)
    done = 0
    runs: dict[str, list[list[Run]]] = {m: [] for m in config.methods}

    def step(message: str) -> None:
        nonlocal done
        done += 1
        check(cancel)
        report(progress, identification_share + (1 - identification_share) * done / total, message)

    for case_index, (velocity, force) in enumerate(config.cases):
        label = case_label(velocity, force)
        drive0 = constant_drive(model, velocity, config.duration_s, config.rate_Hz)
        specimen = table1_specimen(force, slack_for_hit_time(vm, drive0, config.hit_time_s))
        seed = config.seed + 10_000 + 100 * case_index
        initial = measure(
            specimen_test(vm, drive0, specimen, seed=seed), velocity, drive0, "initial"
        )
        step(f"{label}: initial run")
        for key in config.methods:
            schedule = SCHEDULES[key]
            history = [initial]
            drive = drive0
            for k in range(config.iterations):
                name, c1 = schedule[min(k, len(schedule) - 1)]
                settings = config.settings.with_updates(method=name, c1=c1)
                refusal = None
                try:
                    result = iterate(name, model, drive, history[-1].record, velocity, settings)
                    if result.safety.ok:
                        drive = result.drive
                    else:
                        refusal = "unsafe drive: " + "; ".join(result.safety.problems)
                except HrtError as exc:
                    refusal = f"{type(exc).__name__}: {exc}"
                # The same noise realisation for iteration k of every method, so that the
                # methods differ by what they do, not by their sensor noise.
                run_seed = seed + 1 + k
                record = specimen_test(vm, drive, specimen, seed=run_seed)
                run = measure(record, velocity, drive, name)
                run.refusal = refusal
                history.append(run)
                step(f"{label}: {METHOD_LABELS[key]} iteration {k + 1}")
            runs[key].append(history)
    return Table1Result(config=config, model=model, runs=runs)


def _scaled(progress: ProgressCallback | None, lo: float, hi: float) -> ProgressCallback | None:
    if progress is None:
        return None
    return lambda fraction, message: report(progress, lo + (hi - lo) * fraction, message)


def markdown_table(result: Table1Result, metric: str = "e_max") -> str:
    """The measured table beside the paper's, as Markdown (absolute m/s and % of initial)."""
    cases = [case_label(v, f) for v, f in result.config.cases]
    lines = [
        f"| {metric} (m/s) | " + " | ".join(cases) + " |",
        "|---|" + "---|" * len(cases),
    ]
    first = next(iter(result.runs))
    initial = result.values(first, metric)[0]
    paper0 = paper_value(metric, first, 0)
    lines.append(
        "| initial run | "
        + " | ".join(
            _cell(v, 100.0, None if paper0 is None else paper0[c], 100.0)
            for c, v in enumerate(initial)
        )
        + " |"
    )
    for k in range(1, result.config.iterations + 1):
        for key in result.runs:
            row = result.values(key, metric)[k]
            paper = paper_value(metric, key, k)
            cells = []
            for c, v in enumerate(row):
                paper_abs = None if paper is None else paper[c]
                paper_pct = None if paper is None or paper0 is None else 100 * paper[c] / paper0[c]
                cells.append(_cell(v, 100 * v / initial[c], paper_abs, paper_pct))
            lines.append(f"| it. {k} {METHOD_LABELS[key]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _cell(value: float, percent: float, paper: float | None, paper_percent: float | None) -> str:
    text = f"{value:.2f} ({percent:.0f} %)"
    if paper is not None and paper_percent is not None:
        text += f" · paper {paper:.2f} ({paper_percent:.0f} %)"
    return text


def curves(result: Table1Result, method: str, case_index: int) -> dict[str, FloatArray]:
    """Figure 6-like curves: time, then velocity and force of every run of one method/case."""
    runs = result.runs[method][case_index]
    out: dict[str, FloatArray] = {"time_s": runs[0].record.time_s}
    for k, run in enumerate(runs):
        out[f"velocity_m_s_run{k}"] = np.interp(out["time_s"], run.record.time_s, run.velocity_m_s)
        out[f"force_N_run{k}"] = np.interp(out["time_s"], run.record.time_s, run.record.force_N)
        out[f"drive_V_run{k}"] = np.interp(out["time_s"], run.drive.time_s, run.drive.drive_V)
    return out


__all__ = [
    "SCHEDULES",
    "Run",
    "Table1Config",
    "Table1Result",
    "curves",
    "markdown_table",
    "measure",
    "run_table1",
]
