"""How well the identified model foresees what a drive change does to the test.

For each machine × case of ``hrt bench machines`` (nominal, the machines' identified
models), the default method's series is played as the bench plays it
(:func:`hrt_gui.experiments.series_run.learn_series`). For each update, the velocity
change it forecast (its forecast minus the run it learnt from) is set against the change
the shot measured (the shot minus that run), over the samples of the test
(:func:`hrt_gui.learning.model_based.change_agreement.change_agreement`: the later of
the two hits to the earlier of the two breaks, without the last 0.3 ms, into which the
surge after the break reaches through the velocity filter):

* **relative residual** ``‖Δv_measured − Δv_forecast‖ / ‖Δv_measured‖``: 0 is a
  perfect forecast of the change, 1 is as good as forecasting no change at all, above 1
  worse than that;
* **ratio** ``⟨Δv_measured, Δv_forecast⟩ / ‖Δv_forecast‖²``: the share of the forecast
  change the machine delivered (1: as forecast; below 1 the model overrates its effect).

The forecast is on the drive's clock, on which the virtual machine records too. An update
whose compared span has fewer than ten samples (the short tests once their dip is
corrected: 0.5–1 ms from hit to break) is not rated ("—").

Run: ``python -m benchmarks.bench_family_changes [--machines NAME ...] [--seed N]``
(the development machines by default; about 10 s per machine).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from benchmarks.common import add_family_arguments, family_case_tasks, family_machines
from hrt_gui.experiments.family_bench import (
    DEFAULT_METHOD,
    measure,
)
from hrt_gui.experiments.series_run import learn_series
from hrt_gui.learning.model_based.change_agreement import ChangeAgreement, change_agreement


def run(machines: tuple[str, ...], seed: int) -> list[dict[str, object]]:
    """One row per case: the agreement of each update and the shots' e_max (% of initial)."""
    rows = []
    for rig, task in family_case_tasks(machines, seed):
        target = task.case.velocity_m_s
        first = rig.shot(rig.initial_drive, 0)
        records = [first]
        agreements: list[ChangeAgreement | None] = []
        percents = []
        initial = measure(first, target)["e_max_test_m_s"]
        for step in learn_series(
            DEFAULT_METHOD,
            task.model,
            rig.initial_drive,
            first,
            rig.shot,
            lambda record, target=target: measure(record, target),
            target,
            task.config.settings,
            task.config.iterations,
            task.config.learn_from,
        ):
            base = records[step.base]
            records.append(step.record)
            percents.append(100.0 * step.figures["e_max_test_m_s"] / initial)
            forecast = step.forecast_velocity_m_s
            agreements.append(
                None
                if forecast is None
                else change_agreement(base, step.record, step.drive.time_s, forecast)
            )
        rows.append(
            {
                "machine": task.machine,
                "case": task.case.name,
                "agreements": agreements,
                "percent_of_initial": percents,
            }
        )
    return rows


def report_lines(rows: list[dict[str, object]]) -> list[str]:
    """The table and the summary the command prints."""
    lines = [
        "forecast change against measured change over the test, per update:"
        " relative residual (ratio delivered/forecast); e_max over the test, % of initial",
        "",
        "| machine | case | update 1 | update 2 | update 3 | e_max % it. 1/2/3 |",
        "|---|---|---|---|---|---|",
    ]
    by_update: dict[int, list[float]] = {}
    for row in rows:
        cells = []
        for k, agreement in enumerate(row["agreements"], start=1):
            if agreement is None or np.isnan(agreement.relative_residual):
                cells.append("—")
                continue
            cells.append(f"{agreement.relative_residual:.2f} ({agreement.ratio:.2f})")
            by_update.setdefault(k, []).append(agreement.relative_residual)
        pct = " / ".join(f"{p:.0f}" for p in row["percent_of_initial"])
        lines.append(f"| {row['machine']} | {row['case']} | " + " | ".join(cells) + f" | {pct} |")
    lines.append("")
    for k in sorted(by_update):
        values = np.asarray(by_update[k])
        lines.append(
            f"update {k}: relative residual median {np.median(values):.2f}, above 1 (worse"
            f" than no change) in {int(np.sum(values > 1.0))} of {values.size}"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_family_changes")
    add_family_arguments(parser)
    args = parser.parse_args(argv)
    machines = family_machines(parser, args.machines)
    for line in report_lines(run(machines, args.seed)):
        print(line)
    return 0


#: Run on demand only (``python -m benchmarks.bench_family_changes``).
BENCHMARKS: list[object] = []


if __name__ == "__main__":
    sys.exit(main())
