"""The physical bound of each machine × case of the family, and the goal rule built on it.

``benchmarks/bench_family_limits.py`` searches, per shipped machine and specimen case, the
best fixed drive it can find with many shots on the same specimen (every shot made safe
by the methods' projection), and writes ``hrt_gui/data/family_bounds.json``: per row the
lowest e_max over the test (hit to break) in m/s and in % of the case's initial run (the
same initial run as ``hrt bench machines``), eq. 35 of that drive, the shots used, and the
command and date of the run. It is an *upper* bound on what the best drive reaches: a
better search could go lower, no learning method with a few shots lower than the truly
best drive.

``benchmarks/bench_family_scatter_limits.py`` adds to each row its *scatter-robust* bound
(key :data:`SCATTER_BOUND_KEY`): the best fixed drive found on average over scattered
specimens (the scatter of ``hrt bench machines --scatter``), judged on other draws: the
median over those draws of e_max over the test in % of the nominal initial run, the worst
draw, the draws, budget, command and date. A file of format :data:`BOUNDS_FORMAT` has it in
every row; one of :data:`BOUNDS_FORMAT_NOMINAL` (the nominal search alone) may lack it.

The goal rule (:func:`row_goal`): the physical limit stays in view. Where a row's bound is
itself above two thirds of a goal, that row's goal becomes 1.5× its bound (scatter goals:
1.25× its scatter-robust bound, :data:`SCATTER_BOUND_GOAL_FACTOR`, but never below the
goal); other rows keep the goal. :func:`hrt_gui.experiments.family_tables.goals` judges
the worst-case goals per row with it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from hrt_gui.errors import InputError

#: ``format`` of a bound file with the scatter-robust bound in every row.
BOUNDS_FORMAT = "hrt-family-bounds-2"
#: ``format`` of a bound file of the nominal search alone (scatter bounds optional).
BOUNDS_FORMAT_NOMINAL = "hrt-family-bounds-1"
#: Row key of the scatter-robust bound.
SCATTER_BOUND_KEY = "scatter_bound"
#: Fields of every row's scatter-robust bound.
SCATTER_FIELDS = (
    "percent_of_initial_test",
    "worst_draw_percent_of_initial_test",
    "held_out_draws",
    "training_draws",
    "budget_shots",
    "command",
    "date",
)
#: A row's goal is adapted when its bound is above this share of the goal ...
BOUND_SHARE_OF_GOAL = 2.0 / 3.0
#: ... and then becomes this multiple of its bound ...
BOUND_GOAL_FACTOR = 1.5
#: ... or, for the scatter goals, this multiple of its scatter-robust bound.
SCATTER_BOUND_GOAL_FACTOR = 1.25
#: Fields every row of the bound file has.
ROW_FIELDS = (
    "machine",
    "case",
    "initial_e_max_test_m_s",
    "bound_e_max_test_m_s",
    "bound_percent_of_initial_test",
    "bound_e_max_eq35_m_s",
    "shots",
    "budget_shots",
)


def shipped_bounds_path() -> Path:
    """Path of the bound file shipped with hrt_gui."""
    return Path(str(resources.files("hrt_gui") / "data" / "family_bounds.json"))


@dataclass(frozen=True)
class FamilyBounds:
    """The rows of a bound file.

    Attributes
    ----------
    rows
        One dictionary per machine × case (:data:`ROW_FIELDS` and more).
    command, date
        How and when the search was run.
    budget_shots
        Shots per case of the search.
    """

    rows: list[dict[str, Any]] = field(default_factory=list)
    command: str = ""
    date: str = ""
    budget_shots: int = 0

    def row(self, machine: str, case: str) -> dict[str, Any] | None:
        """The row of ``machine`` × ``case``, or ``None``."""
        for r in self.rows:
            if r["machine"] == machine and r["case"] == case:
                return r
        return None

    def percent(self, machine: str, case: str) -> float | None:
        """Bound e_max over the test, % of the initial run, or ``None`` without a row."""
        r = self.row(machine, case)
        return None if r is None else float(r["bound_percent_of_initial_test"])

    def scatter_percent(self, machine: str, case: str) -> float | None:
        """Scatter-robust bound (median over held-out draws), % of the initial run, or None."""
        r = self.row(machine, case)
        if r is None or SCATTER_BOUND_KEY not in r:
            return None
        return float(r[SCATTER_BOUND_KEY]["percent_of_initial_test"])


def row_goal(
    goal_percent: float, bound_percent: float | None, factor: float = BOUND_GOAL_FACTOR
) -> float:
    """The goal of one row: ``factor``× its bound where the bound exceeds 2/3 of the goal.

    Parameters
    ----------
    goal_percent
        The goal for every row, % of the initial run.
    bound_percent
        The row's physical bound, same unit; ``None`` (no bound known) keeps the goal.
    factor
        1.5 (:data:`BOUND_GOAL_FACTOR`) for the nominal bound, 1.25
        (:data:`SCATTER_BOUND_GOAL_FACTOR`) for the scatter-robust one.

    Notes
    -----
    A goal adapted to what the machine allows is never stricter than the goal itself:
    with 1.25, a bound between 2/3 and 4/5 of the goal would give a lower goal
    (1.25 × 2/3 = 5/6), so the row keeps the goal there. With 1.5 this never binds.
    """
    if bound_percent is None or bound_percent <= BOUND_SHARE_OF_GOAL * goal_percent:
        return goal_percent
    return max(goal_percent, factor * bound_percent)


def _check_percent(value: Any, path: Path, where: str, what: str) -> None:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value < 0
    ):
        raise InputError(f"{what} is not a finite percentage: {value!r}", path, where)


def load_bounds(path: str | Path | None = None) -> FamilyBounds:
    """Read a bound file (default the shipped one; without it, no bounds).

    Raises
    ------
    InputError
        If the file is not a bound file or a row lacks a field or has a non-finite bound.
    """
    if path is None:
        path = shipped_bounds_path()
        if not path.is_file():
            return FamilyBounds()
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"cannot read the bound file: {exc}", path) from None
    formats = (BOUNDS_FORMAT, BOUNDS_FORMAT_NOMINAL)
    if not isinstance(data, dict) or data.get("format") not in formats:
        raise InputError(f"not a bound file (format is not one of {formats})", path)
    scatter_required = data["format"] == BOUNDS_FORMAT
    rows = data.get("rows")
    if not isinstance(rows, list):
        raise InputError("no list of rows", path, "key 'rows'")
    for i, r in enumerate(rows):
        missing = [k for k in ROW_FIELDS if not isinstance(r, dict) or k not in r]
        if missing:
            raise InputError(f"missing field {missing[0]!r}", path, f"row {i}")
        _check_percent(r["bound_percent_of_initial_test"], path, f"row {i}", "bound")
        scatter = r.get(SCATTER_BOUND_KEY)
        if scatter is None:
            if scatter_required:
                raise InputError(f"missing field {SCATTER_BOUND_KEY!r}", path, f"row {i}")
            continue
        where = f"row {i}, key {SCATTER_BOUND_KEY!r}"
        missing = [k for k in SCATTER_FIELDS if not isinstance(scatter, dict) or k not in scatter]
        if missing:
            raise InputError(f"missing field {missing[0]!r}", path, where)
        for key in ("percent_of_initial_test", "worst_draw_percent_of_initial_test"):
            _check_percent(scatter[key], path, where, f"scatter bound {key!r}")
    return FamilyBounds(
        rows,
        str(data.get("command", "")),
        str(data.get("date", "")),
        int(data.get("budget_shots", 0)),
    )
