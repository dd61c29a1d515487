"""Tables, summary and goals of ``hrt bench machines`` (:mod:`.family_bench`).

Every figure is e_max in % of the same case's initial run (of the same draw in scatter
mode), over the test itself (hit → break, :func:`~hrt_gui.signals.metrics.trial_errors`)
as the headline and eq. 35 as written beside it.

* **Nominal**: per machine and method the worst case over the cases after each iteration;
  the summary gives the worst case and the median over all rows of an iteration, and the
  largest post-break overshoot (m/s).
* **Scatter**: per draw the worst case over the cases (per machine) or over all machines
  and cases (summary); the median of that over the draws; and how many shots after the
  initial run were worse than it.

Goals of the default method (:data:`NOMINAL_WORST_GOAL_PERCENT` and the others), judged
on the headline metric, on the held-out machines as on the others, are reported as met or
not; nothing here tunes anything. The nominal worst-case goals are judged per row against
the physical bound of that machine × case (:mod:`.family_bounds`): where even the best
drive a direct search found is above two thirds of the goal, the row's goal is 1.5× its
bound, and the rows so adapted are printed with their bound. The scatter goals are judged
so against the scatter-robust bound (the best fixed drive on average over scattered
specimens), with 1.25× that bound.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable
from typing import Any

from hrt_gui.experiments.family_bench import METHOD_LABELS, METHODS, MachinesResult
from hrt_gui.experiments.family_bounds import (
    BOUND_GOAL_FACTOR,
    SCATTER_BOUND_GOAL_FACTOR,
    FamilyBounds,
    load_bounds,
    row_goal,
)
from hrt_gui.learning.settings import DEFAULT_METHOD

#: Goals of the default method, nominal: worst case over machines × cases after
#: iterations 1, 2, 3, % of the initial run.
NOMINAL_WORST_GOAL_PERCENT = (30.0, 15.0, 10.0)
#: ... and the median over machines × cases.
NOMINAL_MEDIAN_GOAL_PERCENT = (20.0, 10.0, 6.0)
#: Scatter: the median over the draws of the worst case, after iterations 1, 2, 3.
SCATTER_GOAL_PERCENT = (40.0, 30.0, 25.0)
#: Row keys of the two metrics, headline first.
METRICS = {"test": "percent_of_initial_test", "eq35": "percent_of_initial_eq35"}


def _worst(rows: Iterable[dict[str, Any]], key: str) -> float:
    values = [r[key] for r in rows]
    return max(values) if values else float("nan")


def _worst_finite(values: list[float]) -> float:
    """Largest of the finite ``values`` (a run without a break has no overshoot)."""
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return max(finite) if finite else float("nan")


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def _draw_worsts(rows: list[dict[str, Any]], key: str) -> list[float]:
    """Per draw, the worst of ``rows`` (nominal: one 'draw')."""
    draws = sorted({r["draw"] for r in rows}, key=lambda d: -1 if d is None else d)
    return [_worst([r for r in rows if r["draw"] == d], key) for d in draws]


def _figure(rows: list[dict[str, Any]], key: str, scatter: bool) -> float:
    """Worst case of ``rows``; in scatter mode the median over draws of the worst case."""
    worsts = _draw_worsts(rows, key)
    return _median(worsts) if scatter else (worsts[0] if worsts else float("nan"))


def _select(rows: list[dict[str, Any]], **match: Any) -> list[dict[str, Any]]:
    return [r for r in rows if all(r[k] == v for k, v in match.items())]


def summary(result: MachinesResult) -> dict[str, Any]:
    """Per method and iteration: worst case, median, refused; in scatter mode per draw."""
    rows, iterations = result.rows, result.config.iterations
    scatter = result.config.scatter > 0
    out: dict[str, Any] = {"scenario": "scatter" if scatter else "nominal", "methods": {}}
    for method in METHODS:
        entry: dict[str, Any] = {"label": METHOD_LABELS[method]}
        for group, held in (("all", None), ("development", False), ("held_out", True)):
            selected = _select(rows, method=method)
            if held is not None:
                selected = _select(selected, held_out=held)
            figures: dict[str, Any] = {}
            for name, key in METRICS.items():
                per_it = [_select(selected, iteration=k) for k in range(1, iterations + 1)]
                figures[f"worst_{name}"] = [_worst(r, key) for r in per_it]
                figures[f"median_{name}"] = [_median([x[key] for x in r]) for r in per_it]
                if scatter:
                    figures[f"median_over_draws_of_worst_{name}"] = [
                        _median(_draw_worsts(r, key)) for r in per_it
                    ]
            overshoots = [
                [x["overshoot_m_s"] for x in _select(selected, iteration=k)]
                for k in range(1, iterations + 1)
            ]
            figures["worst_overshoot_m_s"] = [_worst_finite(v) for v in overshoots]
            later = [r for r in selected if r["iteration"] >= 1]
            figures["refused"] = sum(r["refused"] for r in later)
            figures["shots"] = len(later)
            figures["worse_than_initial"] = sum(r["percent_of_initial_test"] > 100.0 for r in later)
            # The scatter goal exempts iteration 1: its drive rests on the model and one run;
            # from the second on, a worse shot has a better earlier run to fall back on.
            after_first = [r for r in later if r["iteration"] >= 2]
            figures["shots_after_first"] = len(after_first)
            figures["worse_than_initial_after_first"] = sum(
                r["percent_of_initial_test"] > 100.0 for r in after_first
            )
            entry[group] = figures
        out["methods"][method] = entry
    out["goals"] = goals(result, out)
    return out


def result_json(result: MachinesResult) -> dict[str, Any]:
    """The JSON of ``hrt bench machines --json``: rows, models and the summary with goals."""
    return {**result.to_json(), "summary": _json_safe(summary(result))}


def _json_safe(value: Any) -> Any:
    """``value`` with NaN as ``None`` (JSON has no NaN)."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return None if isinstance(value, float) and value != value else value


def goals(
    result: MachinesResult,
    table: dict[str, Any] | None = None,
    bounds: FamilyBounds | None = None,
) -> list[dict[str, Any]]:
    """The default method's goals, each ``{goal, group, iteration, measured, limit, met}``.

    The nominal worst-case goals are judged per row (machine × case) against the row's
    goal of :func:`~hrt_gui.experiments.family_bounds.row_goal`: a row whose physical bound
    (``bounds``, default the shipped :func:`~hrt_gui.experiments.family_bounds.load_bounds`)
    is above two thirds of the goal gets 1.5× its bound. The scatter goals (median over
    draws of the worst case) are judged so with 1.25× the row's scatter-robust bound.
    Such a goal also holds ``margin`` (nominal: the largest row figure minus row goal;
    scatter: its median over draws; met when at most 0) and ``rows`` (per row: figure,
    goal, bound, factor, adapted, met). ``measured`` and ``limit`` stay the plain figure
    and goal. The median goals are unchanged.
    """
    table = table or summary(result)
    entry = table["methods"][DEFAULT_METHOD]
    scatter = result.config.scatter > 0
    if bounds is None:
        bounds = load_bounds()
    out = []
    groups = [g for g in ("development", "held_out") if entry[g]["shots"]]
    for group in groups:
        figures = entry[group]
        if scatter:
            checks = [
                (
                    "median over draws of the worst case",
                    "median_over_draws_of_worst_test",
                    SCATTER_GOAL_PERCENT,
                )
            ]
        else:
            checks = [
                ("worst case", "worst_test", NOMINAL_WORST_GOAL_PERCENT),
                ("median", "median_test", NOMINAL_MEDIAN_GOAL_PERCENT),
            ]
        for name, key, limits in checks:
            for k, (value, limit) in enumerate(zip(figures[key], limits, strict=False), 1):
                goal = _goal(f"{name} after iteration {k}", group, k, value, limit)
                if key in ("worst_test", "median_over_draws_of_worst_test") and bounds is not None:
                    held = group == "held_out"
                    rows = _select(result.rows, method=DEFAULT_METHOD, iteration=k, held_out=held)
                    goal.update(_row_goals(rows, limit, bounds, scatter))
                out.append(goal)
        if scatter:
            out.append(
                _goal(
                    "shots after the first worse than the initial run",
                    group,
                    None,
                    figures["worse_than_initial_after_first"],
                    0,
                )
            )
        out.append(_goal("refused drives", group, None, figures["refused"], 0))
    return out


def _row_goals(
    rows: list[dict[str, Any]], limit: float, bounds: FamilyBounds, scatter: bool = False
) -> dict[str, Any]:
    """A worst-case goal judged per row against its bound-aware goal (see :func:`goals`).

    Nominal: each row's figure against 1.5× its bound where adapted; the margin is the
    largest figure minus goal. Scatter: each machine × case against 1.25× its
    scatter-robust bound; the margin is the median over draws of the largest figure minus
    goal of the draw (so without adapted rows it is the plain figure minus the goal), and
    each row shows the median over draws of its figure.
    """
    judged = []
    cells: dict[tuple[str, str], list[float]] = {}
    for r in rows:
        cells.setdefault((r["machine"], r["case"]), []).append(r[METRICS["test"]])
    factor = SCATTER_BOUND_GOAL_FACTOR if scatter else BOUND_GOAL_FACTOR
    row_goals = {}
    for (machine, case), figures in cells.items():
        bound = bounds.scatter_percent(machine, case) if scatter else bounds.percent(machine, case)
        goal = row_goals[machine, case] = row_goal(limit, bound, factor)
        figure = _median(figures)
        judged.append(
            {
                "machine": machine,
                "case": case,
                "figure": figure,
                "goal": goal,
                "bound": bound,
                "factor": factor,
                "adapted": goal != limit,
                "met": bool(figure <= goal),
            }
        )
    by_draw: dict[Any, float] = {}
    for r in rows:
        excess = r[METRICS["test"]] - row_goals[r["machine"], r["case"]]
        by_draw[r["draw"]] = max(by_draw.get(r["draw"], -math.inf), excess)
    margin = _median(list(by_draw.values()))
    return {"margin": margin, "rows": judged, "met": bool(margin <= 0.0)}


def _goal(name: str, group: str, k: int | None, value: float, limit: float) -> dict[str, Any]:
    return {
        "goal": name,
        "group": group,
        "iteration": k,
        "measured": value,
        "limit": limit,
        "met": bool(value <= limit),
    }


def _cells(values: list[float]) -> str:
    return " / ".join(f"{v:.0f}" for v in values)


def text_tables(result: MachinesResult) -> str:
    """The per-machine table (held-out machines in their own, marked block) and summary."""
    config, rows = result.config, result.rows
    scatter = config.scatter > 0
    its = "/".join(str(k) for k in range(1, config.iterations + 1))
    what = (
        f"median over {config.scatter} draws of the worst case over the cases"
        if scatter
        else "worst case over the cases"
    )
    lines = [
        f"e_max after iterations {its}, % of the initial run ({what});"
        " 'test' = hit to break (headline), 'eq. 35' = eq. 35 as written",
        "",
        f"| machine | method | test % it. {its} | eq. 35 % it. {its} | refused |",
        "|---|---|---|---|---|",
    ]
    names = list(dict.fromkeys(r["machine"] for r in rows))
    for held in (False, True):
        block = [n for n in names if _select(rows, machine=n)[0]["held_out"] == held]
        if not block:
            continue
        if held:
            lines.append("| **held-out machines** (never tuned on) | | | | |")
        for name in block:
            mark = f"{name} (held out)" if held else name
            for method in METHODS:
                mine = _select(rows, machine=name, method=method)
                test = [
                    _figure(_select(mine, iteration=k), METRICS["test"], scatter)
                    for k in range(1, config.iterations + 1)
                ]
                eq35 = [
                    _figure(_select(mine, iteration=k), METRICS["eq35"], scatter)
                    for k in range(1, config.iterations + 1)
                ]
                refused = sum(r["refused"] for r in mine if r["iteration"] >= 1)
                lines.append(
                    f"| {mark} | {METHOD_LABELS[method]} | {_cells(test)} | {_cells(eq35)}"
                    f" | {refused} |"
                )
    lines += ["", summary_lines(result)]
    return "\n".join(lines)


def summary_lines(result: MachinesResult) -> str:
    """The summary: per method and group the worst case and median (or scatter figures)."""
    table = summary(result)
    scatter = result.config.scatter > 0
    lines = []
    for method in METHODS:
        entry = table["methods"][method]
        for group in ("all", "development", "held_out"):
            f = entry[group]
            if not f["shots"]:
                continue
            if scatter:
                body = (
                    "median over draws of worst test"
                    f" {_cells(f['median_over_draws_of_worst_test'])} %, eq. 35"
                    f" {_cells(f['median_over_draws_of_worst_eq35'])} %;"
                    f" shots worse than the initial run {f['worse_than_initial']} of {f['shots']}"
                    f" ({f['worse_than_initial_after_first']} of {f['shots_after_first']}"
                    " after the first)"
                )
            else:
                body = (
                    f"worst test {_cells(f['worst_test'])} %, eq. 35 {_cells(f['worst_eq35'])} %;"
                    f" median test {_cells(f['median_test'])} %, eq. 35"
                    f" {_cells(f['median_eq35'])} %"
                )
            overshoot = " / ".join(f"{v:.2f}" for v in f["worst_overshoot_m_s"])
            lines.append(
                f"summary {METHOD_LABELS[method]}, {group.replace('_', '-')} machines: {body};"
                f" post-break overshoot worst {overshoot} m/s;"
                f" refused {f['refused']} of {f['shots']}"
            )
    for g in table["goals"]:
        state = "met" if g["met"] else "NOT met"
        unit = "" if g["iteration"] is None else " %"
        per_row = ""
        if any(j["adapted"] for j in g.get("rows", ())):
            per_row = f"; per row with bound-aware goals, worst margin {g['margin']:+.0f} %"
        lines.append(
            f"goal ({g['group'].replace('_', '-')}) {g['goal']}: {g['measured']:.0f}{unit}"
            f" (at most {g['limit']:g}{unit}{per_row}): {state}"
        )
        lines += _row_goal_lines(g)
    return "\n".join(lines)


def _row_goal_lines(goal: dict[str, Any]) -> list[str]:
    """One line per adapted row (with its bound), one listing the other rows that miss."""
    lines = []
    missed = []
    bound_name = "scatter-robust bound" if "draws" in goal["goal"] else "bound"
    for j in goal.get("rows", ()):
        if j["adapted"]:
            lines.append(
                f"  row {j['machine']} {j['case']}: {j['figure']:.0f} % ({bound_name}"
                f" {j['bound']:.1f} %, goal {j.get('factor', 1.5):g}x bound: at most"
                f" {j['goal']:.0f} %): {'met' if j['met'] else 'NOT met'}"
            )
        elif not j["met"]:
            missed.append(f"{j['machine']} {j['case']} {j['figure']:.0f} %")
    if missed and lines:
        lines.append(f"  rows NOT met with the goal unchanged: {', '.join(missed)}")
    return lines
