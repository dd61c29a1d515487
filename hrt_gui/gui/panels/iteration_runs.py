"""Which runs of the iteration history the panel works with (mixin of the iteration panel).

The newest measured run, the pending drive, and the run the next drive learns from
(:mod:`hrt_gui.learning.base_run`: the latest, or the best so far).
"""

from __future__ import annotations

from typing import Any

from hrt_gui.errors import InputError
from hrt_gui.gui.state import IterationRun
from hrt_gui.learning.base_run import base_run_index


class RunLookups:
    """History lookups; the panel provides ``session`` and ``values()`` (its settings)."""

    session: Any

    def latest_measured(self) -> IterationRun | None:
        """The newest run that has a record."""
        runs = [r for r in self.session.iterations if r.record is not None]
        return runs[-1] if runs else None

    def base_run(self) -> IterationRun | None:
        """The measured run the next drive learns from (the ``learn from`` setting)."""
        runs = self.session.iterations
        errors = [None if r.record is None else r.e_max_m_s for r in runs]
        parents = [r.settings.get("learned_from") for r in runs]
        # Runs are listed in index order; parents name runs by index.
        position = {r.index: k for k, r in enumerate(runs)}
        parents = [None if q is None else position.get(int(q)) for q in parents]
        policy = str(self.values()["learn_from"])  # type: ignore[attr-defined]
        try:
            return runs[base_run_index(errors, policy, parents)]
        except InputError:  # no run with a test yet: the newest one explains what is missing
            return self.latest_measured()

    def source_run(self, pending: IterationRun | None) -> IterationRun | None:
        """The run a pending drive was learnt from (else :meth:`base_run`)."""
        parent = None if pending is None else pending.settings.get("learned_from")
        found = [r for r in self.session.iterations if parent is not None and r.index == parent]
        return found[0] if found else self.base_run()

    def next_index(self) -> int:
        """Index of a drive appended to the history now."""
        runs = self.session.iterations
        return runs[-1].index + 1 if runs else 0

    def pending(self) -> IterationRun | None:
        """The newest run if its drive has not been played yet."""
        runs = self.session.iterations
        return runs[-1] if runs and runs[-1].record is None else None
