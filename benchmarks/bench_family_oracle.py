"""The default update with the virtual machine itself as its forecast: where the gap lies.

The model-based update (:mod:`hrt_gui.learning.model_based`) forecasts the next test with
the identified model. Here the forecast of a drive is the next shot itself — the same
virtual machine, specimen and sensor-noise seed — and the Jacobian is its finite
differences (``--step`` volts per drive sample; the virtual valve's hysteresis and
overlap make steps below a few tens of millivolts meaningless). Everything else is the
product's: the objective's weights and penalties (:class:`ModelBasedOptions`, the defaults
or ``--option NAME=VALUE``), the Gauss–Newton solver, the drive limits as constraints.
The series learns from the latest shot, three iterations, from the initial run of
``hrt bench machines``.

What it tells: with a perfect forecast, how far the update's own objective takes the
test; against the identified model's figures (``hrt bench machines``) and the direct
search's bounds (``hrt_gui/data/family_bounds.json``) it splits the gap into the model's
part and the objective's. It reads the machine's truth, as the direct searches do: a
diagnostic, never a method — no product path can do this.

With ``--rate-drives BUDGET`` it instead rates drives by the update's objective: from the
second shot of the default method's series (as ``hrt bench machines`` plays it), the
objective's data term (split into the run-up before the impact, the test, and after the
break) and its penalty (the change, and the content above the robustness filter's
cut-off) for the method's own third drive and for the best drive a direct search of
``BUDGET`` shots finds (:func:`benchmarks.bench_family_limits.search_case`), each with the
machine and with the identified model as the forecast.

Run: ``python -m benchmarks.bench_family_oracle [--machines NAME ...] [--seed N]
[--jobs N] [--step V] [--option NAME=VALUE ...] [--rate-drives BUDGET [--cases NAME ...]]``
(the development machines by default; 10–60 s per case).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import types
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks.common import add_family_arguments, family_case_tasks, family_machines
from hrt_gui.errors import RecordContentError
from hrt_gui.experiments.family_bench import measure
from hrt_gui.experiments.series_run import learn_series
from hrt_gui.learning.model_based.full_grid import prepare_full
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.model_based.problem import (
    Forecast,
    ForecastProblem,
    build_problem,
    forecast_metrics,
)
from hrt_gui.learning.model_based.solver import solve_update
from hrt_gui.learning.paper.linear import drive_projection
from hrt_gui.learning.settings import DEFAULT_METHOD, default_limits
from hrt_gui.record import DriveSignal, Record
from hrt_gui.signals.filters import record_velocity
from hrt_gui.signals.fracture import detect_fracture

#: Finite-difference step of the Jacobian, V.
DEFAULT_STEP_V = 0.1
ITERATIONS = 3
CASES = ("45%-short", "45%-long", "90%-short", "90%-long")


def shot_forecaster(
    shoot: Callable[[DriveSignal], Record], time_s: np.ndarray
) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``drive_V → (velocity, specimen force, position)`` of the shot, on the drive's grid.

    The specimen force is the load cell's up to the break and zero after it: the
    forecast's test span (impact → fracture) is read from it as from a model's specimen
    map, not from the ringing after the break.
    """
    cache: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def run(drive_V: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        drive_V = np.asarray(drive_V, dtype=np.float64)
        key = drive_V.tobytes()
        if key not in cache:
            record = shoot(DriveSignal(time_s, drive_V.copy()))
            velocity = np.interp(time_s, record.time_s, record_velocity(record))
            force = np.interp(time_s, record.time_s, record.force_N)
            position = np.interp(time_s, record.time_s, record.position_m)
            try:
                events = detect_fracture(time_s, force)
                last = events.break_index if events.broke else force.size - 1
            except RecordContentError:  # never loaded
                last = -1
            loaded = np.arange(force.size) <= last
            specimen = np.where(loaded, np.maximum(force, 0.0), 0.0)
            if len(cache) > 2000:  # one Gauss-Newton step's columns
                cache.clear()
            cache[key] = (velocity, specimen, position)
        return cache[key]

    return run


def use_machine_as_forecast(
    problem: ForecastProblem,
    run: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
    step_V: float,
) -> None:
    """Make ``problem`` forecast with ``run`` (:func:`shot_forecaster`) and its differences."""

    def forecast(self: ForecastProblem, drive_V: np.ndarray, scenario: int = 0) -> Forecast:
        velocity, specimen, position = run(drive_V)
        return self.forecast_from(velocity.copy(), position, specimen)

    def jacobian(self: ForecastProblem, p: np.ndarray, scenario: int) -> np.ndarray:
        base = self.drive_for(p)
        v0 = run(base)[0][self.rows]
        columns = np.zeros((self.rows.size, self.rows.size))
        unprojected = self.drive_V.copy()
        unprojected[self.rows] += self.taper[self.rows] * p
        for k, j in enumerate(self.rows):
            if self.taper[j] == 0.0:
                continue
            bumped = unprojected.copy()
            bumped[j] += step_V * self.taper[j]
            if self.project is not None:
                bumped = self.project(bumped)
            columns[:, k] = (run(bumped)[0][self.rows] - v0) / step_V
        return columns

    problem.forecast = types.MethodType(forecast, problem)  # type: ignore[method-assign]
    problem.jacobian = types.MethodType(jacobian, problem)  # type: ignore[method-assign]
    # The machine forecasts, not the plants: the solver's second start from the plants
    # without their spool limit would solve the same problem with the machine again.
    problem.coupled = [
        plant.with_parameters(c1=plant.c1, spool_rate_V_s=math.inf) for plant in problem.coupled
    ]


def run_case(item: tuple[str, str, int, float, dict[str, Any]]) -> dict[str, Any]:
    """One case: e_max over the test after each iteration, % of the initial run."""
    machine, case_name, seed, step_V, option_values = item
    options = ModelBasedOptions(**option_values)
    for rig, task in family_case_tasks((machine,), seed):
        if task.case.name != case_name:
            continue
        target = task.case.velocity_m_s
        settings = task.config.settings.for_method("model-based")
        limits = default_limits(task.model.machine.drive_full_scale)
        drive = rig.initial_drive
        record = rig.shot(drive, 0)
        initial = measure(record, target)["e_max_test_m_s"]
        percents = []
        for k in range(1, ITERATIONS + 1):
            # The machine records on the drive's clock: no run-up shift to read it on.
            inputs = prepare_full(
                task.model, drive, record, target, settings, event_alignment=False
            )
            problem = build_problem(task.model, drive, inputs, settings, options)
            problem.project = drive_projection(drive, inputs.window, limits)
            run = shot_forecaster(lambda d, k=k, rig=rig: rig.shot(d, k), drive.time_s)
            use_machine_as_forecast(problem, run, step_V)
            p, _info = solve_update(problem)
            drive = DriveSignal(drive.time_s, problem.drive_for(p))
            record = rig.shot(drive, k)
            percents.append(100.0 * measure(record, target)["e_max_test_m_s"] / initial)
        return {"machine": machine, "case": case_name, "percent_of_initial_test": percents}
    raise ValueError(f"no case {case_name!r} on {machine!r}")


def drive_parameters(problem: ForecastProblem, drive_V: np.ndarray) -> np.ndarray:
    """The window parameters ``p`` whose drive (before projection) is ``drive_V``."""
    taper = problem.taper[problem.rows]
    change = (np.asarray(drive_V, dtype=np.float64) - problem.drive_V)[problem.rows]
    inside = taper > 1e-9
    return np.where(inside, change / np.where(inside, taper, 1.0), 0.0)


def objective_parts(problem: ForecastProblem, p: np.ndarray) -> dict[str, float]:
    """The objective at ``p``: its data term by region and its penalty, and the forecast
    e_max over the test (m/s)."""
    cost, forecasts = problem.cost(p)
    penalty = problem._penalty(p)
    forecast = forecasts[0]
    q = problem.row_weights(forecast)
    error = (problem.inputs.target_m_s - forecast.velocity_m_s)[problem.rows]
    rows = problem.rows
    parts = {"penalty": penalty, "total": cost}
    span = forecast.test_span
    if span is not None:
        regions = {
            "before": rows < span[0],
            "test": (rows >= span[0]) & (rows <= span[1]),
            "after": rows > span[1],
        }
        for name, mask in regions.items():
            parts[name] = float(np.dot(q[mask], error[mask] ** 2)) / float(q.sum())
    e_max = forecast_metrics(forecast, problem.inputs.target_m_s)["forecast_e_max_test_m_s"]
    parts["e_max_test_m_s"] = e_max
    return parts


def searched_drive(
    machine: str, case_name: str, seed: int, budget: int
) -> tuple[np.ndarray, float]:
    """The direct search's best drive of a case (V) and its e_max over the test, % of the
    initial run (:func:`benchmarks.bench_family_limits.search_case`)."""
    from benchmarks import bench_family_limits

    seen: dict[str, DriveSignal] = {}
    check = bench_family_limits.check_drive

    def keep(drive: DriveSignal, *args: Any, **kwargs: Any) -> Any:
        seen["drive"] = drive  # the search's final check sees the drive it found
        return check(drive, *args, **kwargs)

    bench_family_limits.check_drive = keep
    try:
        row = bench_family_limits.search_case((machine, case_name, budget, seed, "best"))
    finally:
        bench_family_limits.check_drive = check
    return seen["drive"].drive_V, float(row["bound_percent_of_initial_test"])


def rate_drives(item: tuple[str, str, int, int, float]) -> list[str]:
    """Lines of the ``--rate-drives`` report for one case."""
    machine, case_name, seed, budget, step_V = item
    for rig, task in family_case_tasks((machine,), seed):
        if task.case.name != case_name:
            continue
        target = task.case.velocity_m_s
        settings = task.config.settings.for_method("model-based")
        first = rig.shot(rig.initial_drive, 0)
        initial = measure(first, target)["e_max_test_m_s"]
        steps = list(
            learn_series(
                DEFAULT_METHOD,
                task.model,
                rig.initial_drive,
                first,
                rig.shot,
                lambda r, t=target: measure(r, t),
                target,
                task.config.settings,
                ITERATIONS,
                task.config.learn_from,
            )
        )
        searched, bound_percent = searched_drive(machine, case_name, seed, budget)
        base_drive, base_record = steps[1].drive, steps[1].record
        options = ModelBasedOptions()
        problems = {}
        inputs = {}
        for label, aligned in (("machine", False), ("model", True)):
            inputs[label] = prepare_full(
                task.model, base_drive, base_record, target, settings, event_alignment=aligned
            )
            problems[label] = build_problem(
                task.model, base_drive, inputs[label], settings, options
            )
        use_machine_as_forecast(
            problems["machine"],
            shot_forecaster(lambda d, rig=rig: rig.shot(d, ITERATIONS), base_drive.time_s),
            step_V,
        )
        change_only = build_problem(
            task.model,
            base_drive,
            inputs["model"],
            settings,
            dataclasses.replace(options, q_penalty=0.0),
        )
        shots = " / ".join(f"{100 * s.figures['e_max_test_m_s'] / initial:.1f}" for s in steps)
        lines = [
            f"{machine} {case_name}: shots {shots} %; the direct search's drive"
            f" {bound_percent:.1f} % ({budget} shots)"
        ]
        drives = {"method's third drive": steps[2].drive.drive_V, "search's drive": searched}
        for name, drive_V in drives.items():
            for label, problem in problems.items():
                p = drive_parameters(problem, drive_V)
                parts = objective_parts(problem, p)
                change = change_only._penalty(drive_parameters(change_only, drive_V))
                data = parts["total"] - parts["penalty"]
                lines.append(
                    f"  {name:21s} forecast by the {label:7s}: data {data:.4f} (before"
                    f" {parts.get('before', np.nan):.4f}, test {parts.get('test', np.nan):.4f},"
                    f" after {parts.get('after', np.nan):.4f}) + penalty {parts['penalty']:.4f}"
                    f" (change {change:.4f}) = {parts['total']:.4f};"
                    f" forecast e_max over the test"
                    f" {100 * parts['e_max_test_m_s'] / initial:.1f} %"
                )
        return lines
    raise ValueError(f"no case {case_name!r} on {machine!r}")


def summary(rows: list[dict[str, Any]]) -> str:
    """Mean / median / worst after each iteration over the rows."""
    values = np.array([r["percent_of_initial_test"] for r in rows])

    def form(v: np.ndarray, digits: int) -> str:
        return "/".join(f"{x:.{digits}f}" for x in v)

    return (
        f"mean / median / worst after iterations 1/2/3: {form(values.mean(0), 1)}, "
        f"{form(np.median(values, 0), 1)}, {form(values.max(0), 0)} %"
    )


def _option(text: str) -> tuple[str, float]:
    name, _, value = text.partition("=")
    if name not in ModelBasedOptions.__dataclass_fields__ or not value:
        raise argparse.ArgumentTypeError(f"{text!r}: use NAME=VALUE with a ModelBasedOptions field")
    return name, float(value)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_family_oracle")
    add_family_arguments(parser)
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument("--step", type=float, default=DEFAULT_STEP_V, help="Jacobian step, V")
    parser.add_argument("--option", type=_option, action="append", default=[])
    parser.add_argument(
        "--rate-drives", type=int, metavar="BUDGET", help="rate drives (module docstring)"
    )
    parser.add_argument("--cases", nargs="+", default=list(CASES))
    args = parser.parse_args(argv)
    machines = family_machines(parser, args.machines)
    cases = tuple(args.cases)
    if args.rate_drives is not None:
        for machine in machines:
            for case in cases:
                for line in rate_drives((machine, case, args.seed, args.rate_drives, args.step)):
                    print(line, flush=True)
        return 0
    items = [(m, c, args.seed, args.step, dict(args.option)) for m in machines for c in cases]
    if args.jobs > 1:
        from multiprocessing import Pool

        with Pool(args.jobs) as pool:
            rows = pool.map(run_case, items)
    else:
        rows = [run_case(item) for item in items]
    for row in rows:
        figures = " / ".join(f"{x:5.1f}" for x in row["percent_of_initial_test"])
        print(f"{row['machine']:10s} {row['case']:10s} {figures} %")
    print(summary(rows))
    return 0


#: Run on demand only (``python -m benchmarks.bench_family_oracle``).
BENCHMARKS: list[object] = []


if __name__ == "__main__":
    sys.exit(main())
