"""The interface every coupled forecast plant offers the model-based method.

Two plants forecast the next test: the identified linear model of Figure 3
(:class:`~.coupled_linear.CoupledModel`) and the nonlinear model of eq. 1–4, 29–31
(:class:`~.coupled_nonlinear.CoupledNonlinear`), each coupled to the specimen as a
function of position. The problem, the solver and the robust choice use them only
through :class:`CoupledPlant`, never by type or by the index of a packed parameter.
"""

from __future__ import annotations

from typing import Protocol, Self

from hrt_gui.learning.alignment.events import SpecimenMap
from hrt_gui.record import FloatArray


class CoupledPlant(Protocol):
    """A discrete forecast plant coupled to a displacement-indexed specimen."""

    #: Dead time of the valve in samples (eq. 24–25): a drive change shows this much later.
    td: int

    @property
    def c1(self) -> float:
        """The load influence factor of eq. 19 the plant uses."""
        ...

    @property
    def spool_rate_V_s(self) -> float:
        """The plant's spool rate limit in drive volts per second (``inf``: none)."""
        ...

    def with_parameters(self, *, c1: float, spool_rate_V_s: float) -> Self:
        """The same plant with another c₁ (where it has one) and spool rate limit (V/s)."""
        ...

    def with_specimen(self, specimen: SpecimenMap) -> Self:
        """The same plant with another specimen map."""
        ...

    def with_delay_shift(self, samples: int, sample_time_s: float) -> Self:
        """The same plant with its valve dead time moved by ``samples`` samples."""
        ...

    def run(
        self,
        drive_V: FloatArray,
        y_base: FloatArray,
        *,
        prescribed_N: FloatArray | None = None,
        start: int = 0,
        stop: int | None = None,
        state0: FloatArray | None = None,
        keep_states: bool = False,
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """Simulate; returns (position m, force N, the state before each sample or None)."""
        ...
