"""The model-based method beside linear c₁ = 1 on the virtual machine's Table 1.

Two scenarios (:mod:`hrt_gui.experiments.beyond`): nominal (the paper's Section 6
conditions) and with test-to-test variation (±5 % specimen strength, ±1 ms run-up jitter,
the virtual machine's grip and start tolerances). The model is identified from the
virtual machine's simulated identification records, never its truth. Each scenario
prints the tables of e_max over the test (hit → break), e_max and e_mean (eq. 35 as
written), and returns the worst case over the four cases after each iteration, in % of
the initial run, by both metrics; the baseline of each figure is linear c₁ = 1 measured
in the same run. Goals (on eq. 35 as written): nominal ≤ 25 / 10 / 5 % after iterations
1 / 2 / 3; with variation ≤ 15 % after three. A third
benchmark repeats the variation scenario over several draws of the scatter (one draw per
shot makes a single run noisy) and reports the median worst case.
"""

from __future__ import annotations

from benchmarks.common import Result
from hrt_gui.experiments.beyond import (
    NOMINAL_GOAL_PERCENT,
    VARIATION_GOAL_PERCENT,
    BeyondConfig,
    run_beyond,
    worst_case_summary,
)
from hrt_gui.experiments.identified import identified_model

_MODEL = []


def _model():
    if not _MODEL:
        _MODEL.append(identified_model(seed=0))
    return _MODEL[0]


#: The metrics each benchmark reports, headline first; the goals are on eq. 35 as written.
METRICS = (("e_max_test", "e_max over the test"), ("e_max", "e_max (eq. 35)"))


def _goal(variation: bool, k: int, metric: str) -> float | None:
    """The model-based method's goal after iteration ``k`` (eq. 35 only), or None."""
    if metric != "e_max":
        return None
    if variation:
        return VARIATION_GOAL_PERCENT if k == 3 else None
    return NOMINAL_GOAL_PERCENT[k - 1] if k <= 3 else None


def _scenario(variation: bool) -> list[Result]:
    result = run_beyond(BeyondConfig(variation=variation), model=_model())
    print(result.markdown("e_max_test"))
    print(result.markdown("e_max"))
    print(result.markdown("e_mean"))
    print(worst_case_summary(result))
    name = "variation" if variation else "nominal"
    out = []
    for metric, label in METRICS:
        ours = result.worst_percent("model-based", metric)
        base = result.worst_percent("linear_c1_1", metric)
        for k in range(1, len(ours)):
            goal = _goal(variation, k, metric)
            out.append(
                Result(
                    name=f"table1 {name}: worst {label} after iteration {k}, model-based",
                    value=ours[k],
                    unit="%",
                    baseline_name="linear c1=1",
                    baseline_value=base[k],
                    goal=None if goal is None else f"<= {goal:g} %",
                    met=None if goal is None else ours[k] <= goal,
                )
            )
    return out


def bench_table1_nominal() -> list[Result]:
    """Table 1 without variation."""
    return _scenario(False)


def bench_table1_variation() -> list[Result]:
    """Table 1 with specimen, timing and mounting scatter."""
    return _scenario(True)


#: Base seeds of the repeated variation scenario (seed 0 is the one above; 10 apart so
#: that no two draws share a shot: a run uses base seed + 1000 (case + 1) + iteration).
VARIATION_SEEDS = (0, 10, 20, 30, 40)


def bench_table1_variation_seeds() -> list[Result]:
    """The variation scenario over several draws of the scatter: one draw is noisy."""
    import numpy as np

    methods = ("model-based", "linear_c1_1")
    worst = {(metric, m): [] for metric, _ in METRICS for m in methods}
    for seed in VARIATION_SEEDS:
        # Same identified model; only the scatter draws (and sensor noise) change.
        result = run_beyond(BeyondConfig(variation=True, seed=seed), model=_model())
        for metric, method in worst:
            worst[metric, method].append(result.worst_percent(method, metric))
    draws = len(VARIATION_SEEDS)
    out = []
    for metric, label in METRICS:
        ours, base = (np.array(worst[metric, m]) for m in methods)
        for k in range(1, ours.shape[1]):
            goal = _goal(True, k, metric)
            median = float(np.median(ours[:, k]))
            out.append(
                Result(
                    name=f"table1 variation, {draws} draws: median worst {label}, it. {k}",
                    value=median,
                    unit="%",
                    baseline_name="linear c1=1 (median)",
                    baseline_value=float(np.median(base[:, k])),
                    goal=None if goal is None else f"<= {goal:g} %",
                    met=None if goal is None else bool(median <= goal),
                    note=f"model-based per draw: {', '.join(f'{v:.0f}' for v in ours[:, k])} %;"
                    f" linear c1=1: {', '.join(f'{v:.0f}' for v in base[:, k])} %",
                )
            )
    return out


BENCHMARKS = [bench_table1_nominal, bench_table1_variation, bench_table1_variation_seeds]
