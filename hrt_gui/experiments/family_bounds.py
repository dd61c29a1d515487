"""The physical bound of each machine × case of the family, and the goal rule built on it.

``benchmarks/bench_family_limits.py`` searches, per shipped machine and specimen case, the
best fixed drive it can find with many shots on the same specimen (every shot made safe
by the methods' projection), and writes ``hrt_gui/data/family_bounds.json``: per row the
lowest e_max over the test (hit to break) in m/s and in % of the case's initial run (the
same initial run as ``hrt bench machines``), eq. 35 of that drive, the shots used, and the
command and date of the run. It is an *upper* bound on what the best drive reaches: a
better search could go lower, no learning method with a few shots lower than the truly
best drive.

The goal rule (:func:`row_goal`): the physical limit stays in view. Where a row's bound is
itself above two thirds of a goal, that row's goal becomes 1.5× its bound; other rows keep
the goal. :func:`hrt_gui.experiments.family_tables.goals` judges the worst-case goals per
row with it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from hrt_gui.errors import InputError

#: ``format`` of the bound file.
BOUNDS_FORMAT = "hrt-family-bounds-1"
#: A row's goal is adapted when its bound is above this share of the goal ...
BOUND_SHARE_OF_GOAL = 2.0 / 3.0
#: ... and then becomes this multiple of its bound.
BOUND_GOAL_FACTOR = 1.5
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


def row_goal(goal_percent: float, bound_percent: float | None) -> float:
    """The goal of one row: 1.5× its bound where the bound exceeds two thirds of the goal.

    Parameters
    ----------
    goal_percent
        The goal for every row, % of the initial run.
    bound_percent
        The row's physical bound, same unit; ``None`` (no bound known) keeps the goal.
    """
    if bound_percent is None or bound_percent <= BOUND_SHARE_OF_GOAL * goal_percent:
        return goal_percent
    return BOUND_GOAL_FACTOR * bound_percent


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
    if not isinstance(data, dict) or data.get("format") != BOUNDS_FORMAT:
        raise InputError(f"not a bound file (format is not {BOUNDS_FORMAT!r})", path)
    rows = data.get("rows")
    if not isinstance(rows, list):
        raise InputError("no list of rows", path, "key 'rows'")
    for i, r in enumerate(rows):
        missing = [k for k in ROW_FIELDS if not isinstance(r, dict) or k not in r]
        if missing:
            raise InputError(f"missing field {missing[0]!r}", path, f"row {i}")
        value = r["bound_percent_of_initial_test"]
        if not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
            raise InputError(f"bound is not a finite percentage: {value!r}", path, f"row {i}")
    return FamilyBounds(
        rows,
        str(data.get("command", "")),
        str(data.get("date", "")),
        int(data.get("budget_shots", 0)),
    )
