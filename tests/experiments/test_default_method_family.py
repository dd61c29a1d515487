"""The default method's first iteration on a development machine it was tuned on.

``hrt bench machines`` on the development machine "longhose" (never a held-out one), case
"45%-long", one iteration, no scatter: the model identified from the machine's simulated
records, the initial run, then one shot with the drive of the default method.

Reference (``hrt bench machines --machines longhose --cases 45%-long``, measured with the
method as shipped): e_max hit → break after the first iteration is 26 % of the initial
run. Before the held-weight line search of the solver
(:mod:`hrt_gui.learning.model_based.solver`), the hit-to-break weighting made every step
of the first line search look worse and the update was zero: 100 %, the last drive
replayed. Asserted: at most 40 % (a margin of 14 points for builds of the identified model).
"""

from __future__ import annotations

from hrt_gui.experiments.family_bench import MachinesConfig, rows_where, run_machines
from hrt_gui.learning.settings import DEFAULT_METHOD


def test_first_iteration_of_the_default_method_takes_out_most_of_the_error() -> None:
    config = MachinesConfig(machines=("longhose",), cases=("45%-long",), iterations=1, jobs=1)
    rows = run_machines(config).rows
    (row,) = rows_where(rows, method=DEFAULT_METHOD, iteration=1)
    assert row["refused"] is False, row["refusal"]
    assert row["percent_of_initial_test"] <= 40.0, row["percent_of_initial_test"]
