"""Shared pieces of the benchmark runner.

Every benchmark module ``benchmarks/bench_*.py`` defines ``BENCHMARKS``, a list of
zero-argument callables each returning a :class:`Result`. A result compares the
measured figure with a *baseline measured in the same run* (an independent library call
doing comparable work), so the ratio holds on any machine; the absolute figure is also
printed and compared with its goal where one is given.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import signal

from hrt_gui.model.discrete import pole_mapped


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


def ms_result(
    name: str,
    seconds: float,
    *,
    baseline_name: str | None = None,
    baseline_s: float | None = None,
    goal: str | None = None,
    met: bool | None = None,
    note: str = "",
) -> Result:
    """A timing :class:`Result` in milliseconds from times measured in seconds."""
    return Result(
        name=name,
        value=seconds * 1e3,
        unit="ms",
        baseline_name=baseline_name,
        baseline_value=None if baseline_s is None else baseline_s * 1e3,
        goal=goal,
        met=met,
        note=note,
    )


def lfilter_pass_s(
    omega2: float, zeta2: float, sample_time_s: float, x: np.ndarray, repeat: int = 5
) -> float:
    """Best time (s) of one ``scipy.signal.lfilter`` pass of the actuator model over ``x``.

    The common baseline of the learning and inverse benchmarks: the second-order actuator
    ``A(z)`` of eq. 22 (pole-mapped, :func:`hrt_gui.model.discrete.pole_mapped`).
    """
    actuator = pole_mapped(omega2, zeta2, sample_time_s)
    return best_time(lambda: signal.lfilter([actuator.b], actuator.denominator, x), repeat=repeat)


def add_family_arguments(parser: argparse.ArgumentParser) -> None:
    """``--machines`` (the development machines by default) and ``--seed`` of a family run."""
    from hrt_gui.machine import family

    development = [m.name for m in family.members() if not m.held_out]
    parser.add_argument("--machines", nargs="+", default=development)
    parser.add_argument("--seed", type=int, default=0, help="identification and shot seed")


def family_machines(parser: argparse.ArgumentParser, names: list[str]) -> tuple[str, ...]:
    """The machines named, or the parser's error naming the first unknown one."""
    from hrt_gui.machine import family

    known = {m.name for m in family.members()}
    unknown = [m for m in names if m not in known]
    if unknown:
        parser.error(f"unknown machine {unknown[0]!r} (choose from {', '.join(sorted(known))})")
    return tuple(names)


def family_case_tasks(machines: tuple[str, ...], seed: int) -> Iterator[tuple[Any, Any]]:
    """``(rig, task)`` of every nominal case of ``machines`` as ``hrt bench machines`` runs
    it: three iterations, the model identified from the machine's records of ``seed``."""
    from hrt_gui.experiments.family_bench import CaseTask, MachinesConfig, case_rig
    from hrt_gui.experiments.identified import family_identified_model

    config = MachinesConfig(machines=machines, iterations=3, jobs=1, seed=seed)
    for index, member in config.selected():
        model = family_identified_model(member.name, seed)
        for case_index, case in config.selected_cases(member):
            task = CaseTask(
                member.name, index, member.held_out, case, case_index, None, model, config
            )
            yield case_rig(task), task
