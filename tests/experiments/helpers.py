"""Shared helpers of the experiments tests."""

from __future__ import annotations

from hrt_gui.experiments.family_bench import MachinesConfig, rows_where, run_machines
from hrt_gui.learning.settings import DEFAULT_METHOD
from hrt_gui.model.plant_model import PlantModel


def default_method_figures(
    machine: str, case: str, seed: int = 0, model: PlantModel | None = None
) -> list[float]:
    """e_max over the test in % of the initial run after iterations 1/2/3 of the default
    method on one case of ``hrt bench machines`` (nominal); no drive may be refused.

    ``model``: the machine's model to learn with (default: identified from its records)."""
    config = MachinesConfig(machines=(machine,), cases=(case,), iterations=3, jobs=1, seed=seed)
    rows = run_machines(config, models=None if model is None else {machine: model}).rows
    figures = []
    for k in (1, 2, 3):
        (row,) = rows_where(rows, method=DEFAULT_METHOD, iteration=k)
        assert row["refused"] is False, row["refusal"]
        figures.append(row["percent_of_initial_test"])
    return figures
