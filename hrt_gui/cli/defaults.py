"""The defaults and choices the ``hrt`` parsers show, importable without numpy.

``hrt --help`` has to answer at once, so building the parser imports nothing beyond the
standard library (numpy and scipy alone take over a second to import). The values below
are literals; the API (:class:`hrt_gui.learning.settings.IterationSettings`,
:data:`hrt_gui.learning.methods.METHODS`, :mod:`hrt_gui.signals`) stays their one
source: ``tests/cli/test_startup_imports.py`` asserts that every literal equals the
API's value, so a change there fails the tests until it is made here too.
"""

from __future__ import annotations

from dataclasses import dataclass

#: The learning methods in registry order (:data:`hrt_gui.learning.methods.METHODS`).
METHODS: tuple[str, ...] = (
    "model-based",
    "linear",
    "nonlinear",
    "nonlinear-velocity",
    "nonlinear-then-linear",
)

#: Force threshold of the test window, N
#: (:data:`hrt_gui.signals.metrics.DEFAULT_FORCE_THRESHOLD_N`).
DEFAULT_FORCE_THRESHOLD_N = 1000.0

#: Velocity-from-position filter cut-off, Hz
#: (:data:`hrt_gui.signals.filters.DEFAULT_VELOCITY_CUTOFF_HZ`).
DEFAULT_VELOCITY_CUTOFF_HZ = 500.0


@dataclass(frozen=True)
class IterationDefaults:
    """The defaults of :class:`~hrt_gui.learning.settings.IterationSettings` the CLI shows."""

    method: str = "model-based"
    window_before_s: float = 0.010
    window_after_s: float = 0.005
    force_threshold_N: float = DEFAULT_FORCE_THRESHOLD_N
    p: float = 0.7
    velocity_cutoff_Hz: float | None = None
    velocity_fraction: float = 0.5
    align: str = "time"
    time_offset_s: float = 0.0


#: The iteration defaults of ``hrt iterate``.
ITERATION_DEFAULTS = IterationDefaults()
