"""The default method where its least squares take no step: a development case.

``hrt bench machines`` on the development machine "table1" (never a held-out one), case
"45%-short", three iterations, no scatter, the model identified from the machine's
simulated records.

Reference (this case, sensor-noise seed 0, 2026-12-17): e_max hit → break after
iterations 1/2/3 is 13.8 / 9.7 / 9.7 % of the initial run with ``stall_minimax = 0``:
the third update finds no step that lowers its least-squares objective and replays the
second drive (the same shot again). With the re-solve towards the test's largest error
(the default, :func:`hrt_gui.learning.model_based.solver.solve_update`) the third shot
reads 1.7 %. Asserted: without it the third shot repeats the second (within 0.5 points);
with it the third shot is at most half the second.
"""

from __future__ import annotations

import pytest

from hrt_gui.experiments import family_bench
from hrt_gui.experiments.family_bench import MachinesConfig, rows_where, run_machines
from hrt_gui.learning import methods
from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.settings import DEFAULT_METHOD


def _figures(monkeypatch: pytest.MonkeyPatch, options: ModelBasedOptions | None) -> list[float]:
    monkeypatch.setattr(family_bench, "METHODS", (DEFAULT_METHOD,))
    if options is not None:
        default = methods.REGISTRY[DEFAULT_METHOD]
        method = methods.ModelBasedMethod(default.name, default.description, options=options)
        monkeypatch.setitem(methods.REGISTRY, DEFAULT_METHOD, method)
    config = MachinesConfig(machines=("table1",), cases=("45%-short",), iterations=3, jobs=1)
    rows = run_machines(config).rows
    figures = []
    for k in (1, 2, 3):
        (row,) = rows_where(rows, method=DEFAULT_METHOD, iteration=k)
        assert row["refused"] is False, row["refusal"]
        figures.append(row["percent_of_initial_test"])
    return figures


def test_without_the_re_solve_the_third_update_replays_the_second_drive(monkeypatch) -> None:
    figures = _figures(monkeypatch, ModelBasedOptions(stall_minimax=0.0))
    assert abs(figures[2] - figures[1]) <= 0.5, figures


def test_the_re_solve_towards_the_largest_error_halves_the_third_shot(monkeypatch) -> None:
    figures = _figures(monkeypatch, None)
    assert figures[2] <= 0.5 * figures[1], figures
