"""Test-to-test variation: what makes real repeated tests differ (off by default).

The paper names the reasons real iterations differ from simulations (Section 2 and 6):
"slight differences between specimen", run-up timing ("the drive signal is timed
accurately") and mounting tolerances ("the initial position of the actuator is correct,
the specimen aligned properly"). A :class:`Variation` draws one random realisation of
these per run from the run's seed, so a given seed always gives the same test.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from hrt_gui.errors import InputError


@dataclass(frozen=True)
class Variation:
    """Standard deviations of the test-to-test scatter.

    Parameters
    ----------
    strength_scatter
        Relative scatter of the specimen's breaking (and yield) force, e.g. 0.03 for 3 %.
    elongation_scatter
        Relative scatter of the elongation at break.
    runup_jitter_s
        Timing jitter of the run-up (drive start relative to the logged time base), s.
    grip_tolerance_m
        Mounting tolerance of the grip position (slack length), m.
    start_position_tolerance_m
        Scatter of the actuator's start position, m.
    """

    strength_scatter: float = 0.03
    elongation_scatter: float = 0.05
    runup_jitter_s: float = 3.0e-4
    grip_tolerance_m: float = 5.0e-4
    start_position_tolerance_m: float = 2.0e-4

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
                raise InputError(
                    f"must be a finite number >= 0, got {value!r}",
                    location=f"variation '{f.name}'",
                )

    @classmethod
    def none(cls) -> Variation:
        """No variation at all (what ``variation=None`` means)."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0)

    def describe(self) -> str:
        """``key=value`` list for record metadata."""
        return ", ".join(f"{k}={v:g}" for k, v in asdict(self).items())


@dataclass(frozen=True)
class Realisation:
    """One draw of a :class:`Variation`: multipliers and offsets applied to one run."""

    strength_factor: float = 1.0
    elongation_factor: float = 1.0
    start_delay_s: float = 0.0
    grip_offset_m: float = 0.0
    start_offset_m: float = 0.0


def draw(variation: Variation | None, rng: np.random.Generator) -> Realisation:
    """Draw a realisation; ``None`` gives the nominal one (no random numbers used)."""
    if variation is None:
        return Realisation()
    g = rng.standard_normal(5)
    return Realisation(
        strength_factor=max(0.2, 1.0 + variation.strength_scatter * g[0]),
        elongation_factor=max(0.2, 1.0 + variation.elongation_scatter * g[1]),
        start_delay_s=variation.runup_jitter_s * g[2],
        grip_offset_m=variation.grip_tolerance_m * g[3],
        start_offset_m=variation.start_position_tolerance_m * g[4],
    )
