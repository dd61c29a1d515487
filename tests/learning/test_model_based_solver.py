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
from hrt_gui.learning.model_based.solver import GN_TOLERANCE, solve_update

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


class _Forecast:
    def __init__(self, velocity_m_s: np.ndarray) -> None:
        self.velocity_m_s = velocity_m_s


class _KinkedProblem:
    """One window sample whose forecast follows the drive with slope 1 up to ``knee`` and
    with slope ``1/flat`` beyond it: the first linearisation sees only the steep part."""

    emphasis = None

    def __init__(self, knee: float, flat: float, target: float = 1.0) -> None:
        self.knee, self.flat, self.target = knee, flat, target
        self.rows = np.arange(1)
        self.scenario_weights = [1.0]
        self.options = SimpleNamespace(gauss_newton_steps=10, minimax=0.0)
        self.inputs = SimpleNamespace(target_m_s=np.full(1, target))

    def _velocity(self, p: np.ndarray) -> np.ndarray:
        p = np.atleast_1d(p)
        return np.where(p < self.knee, p, self.knee + (p - self.knee) / self.flat)

    def cost(self, p, fixed=None):
        v = self._velocity(p)
        return float(np.sum((self.target - v) ** 2)), [_Forecast(v)]

    def row_weights(self, forecast):
        return np.ones(1)

    def jacobian(self, p, scenario):
        slope = 1.0 if np.atleast_1d(p)[0] < self.knee else 1.0 / self.flat
        return np.array([[slope]])

    def _penalty_matrix(self):
        return np.zeros((1, 1)), np.zeros(1)


def test_a_small_first_step_does_not_end_the_solve() -> None:
    """The first Gauss–Newton step lowers the objective by only ~1.2 % (less than the
    tolerance); the next Jacobian, taken where it landed, reaches the target. Closed
    form: the second step is (1 − v₁)·flat, so the solve ends at the target."""
    problem = _KinkedProblem(knee=0.005, flat=1000.0)
    start, _ = problem.cost(np.zeros(1))
    after_first, _ = problem.cost(np.ones(1))  # the full first step δ = 1
    assert after_first > (1.0 - GN_TOLERANCE) * start  # a "small" first step
    p, info = solve_update(problem)
    assert info["gauss_newton_steps_taken"] >= 2
    assert info["objective_end"] < 1e-6 * info["objective_start"]
    assert abs(problem._velocity(p)[0] - 1.0) < 1e-3
