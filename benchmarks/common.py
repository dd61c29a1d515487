"""Shared pieces of the benchmark runner.

Every benchmark module ``benchmarks/bench_*.py`` defines ``BENCHMARKS``, a list of
zero-argument callables each returning a :class:`Result`. A result compares the
measured figure with a *baseline measured in the same run* (an independent library call
doing comparable work), so the ratio holds on any machine; the absolute figure is also
printed and compared with the issue's goal where one is given.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class Result:
    """One benchmark figure."""

    name: str
    value: float
    unit: str
    baseline_name: str | None = None
    baseline_value: float | None = None
    goal: str | None = None
    met: bool | None = None
    note: str = ""

    @property
    def ratio(self) -> float | None:
        """``baseline / value`` (how many times faster than the baseline), if a baseline exists."""
        if self.baseline_value is None or self.value == 0:
            return None
        return self.baseline_value / self.value


def best_time(func: Callable[[], object], repeat: int = 5, number: int = 1) -> float:
    """Best wall-clock time in seconds of ``number`` calls, over ``repeat`` rounds."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            func()
        best = min(best, (time.perf_counter() - start) / number)
    return best
