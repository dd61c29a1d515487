"""The Gauss–Newton solver of the model-based update on small problems made up here.

The made-up problem has the interface :func:`~hrt_gui.learning.model_based.solver.solve_update`
reads from :class:`~hrt_gui.learning.model_based.problem.ForecastProblem`: a forecast that is
linear in the parameters (``v = J p``) and data weights that depend on the forecast, as the
real ones follow the forecast impact and fracture.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.model_based.solver import solve_update

TARGET = np.ones(3)
JACOBIAN = np.diag([1.0, 1.0, 0.0])  # the third sample cannot be moved


@dataclass
class JumpingWeights:
    """``v = J p``; the weight sits on sample 0 while the forecast is unchanged and jumps to
    sample 2 (which no drive moves) for any change: every step raises the objective with
    its own weights, and lowers it with the weights of the point it was computed at."""

    rows: np.ndarray = field(default_factory=lambda: np.arange(3))
    options: ModelBasedOptions = field(default_factory=ModelBasedOptions)
    scenario_weights: list[float] = field(default_factory=lambda: [1.0])
    inputs: SimpleNamespace = field(default_factory=lambda: SimpleNamespace(target_m_s=TARGET))
    emphasis: None = None

    def forecast(self, p: np.ndarray) -> SimpleNamespace:
        velocity = JACOBIAN @ p
        moved = bool(np.any(p != 0.0))
        weights = np.array([0.0, 0.0, 1.0]) if moved else np.array([1.0, 0.0, 0.0])
        return SimpleNamespace(velocity_m_s=velocity, weights=weights)

    def row_weights(self, forecast: SimpleNamespace) -> np.ndarray:
        return forecast.weights.copy()

    def cost(self, p: np.ndarray, row_weights: list[np.ndarray] | None = None):
        fc = self.forecast(p)
        q = fc.weights if row_weights is None else row_weights[0]
        e = TARGET - fc.velocity_m_s
        return float(np.dot(q, e * e) / max(q.sum(), 1e-12)) + 1e-6 * float(p @ p), [fc]

    def _penalty_matrix(self) -> tuple[np.ndarray, np.ndarray]:
        return 1e-6 * np.eye(3), np.zeros(3)

    def jacobian(self, p: np.ndarray, scenario: int) -> np.ndarray:
        return JACOBIAN


def test_a_first_step_the_jumping_weights_reject_is_taken_with_the_weights_held() -> None:
    """Without the held weights the update would be zero (the last drive played again).

    Reference: the Gauss–Newton step of the held-weight problem, ``p₀ = 1`` (the weighted
    sample reaches its target), ``p₁ = 0`` (weight 0, penalty only).
    """
    # One step: a second one is judged with the jumped weights again and undoes it here.
    p, info = solve_update(JumpingWeights(options=ModelBasedOptions(gauss_newton_steps=1)))
    assert info["gauss_newton_steps_taken"] == 1
    assert info["first_step_held_weights"] is True
    assert abs(p[0] - 1.0) < 1e-3
    assert abs(p[1]) < 1e-9


@dataclass
class SmoothWeights(JumpingWeights):
    """The same forecast with weights that do not depend on it."""

    def forecast(self, p: np.ndarray) -> SimpleNamespace:
        return SimpleNamespace(velocity_m_s=JACOBIAN @ p, weights=np.array([1.0, 1.0, 0.0]))


def test_a_step_the_objective_accepts_does_not_use_the_held_weights() -> None:
    p, info = solve_update(SmoothWeights())
    assert info["first_step_held_weights"] is False
    assert np.allclose(p[:2], 1.0, atol=1e-3)
