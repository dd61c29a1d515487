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
import pytest

from hrt_gui.learning.model_based.options import ModelBasedOptions
from hrt_gui.learning.model_based.problem import REPLAY_MISMATCH
from hrt_gui.learning.model_based.solver import (
    GN_TOLERANCE,
    STALL_MINIMAX_GAIN,
    emphasis_on_test,
    solve_update,
)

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
    coupled: list[SimpleNamespace] = field(default_factory=list)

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
        self.coupled: list[SimpleNamespace] = []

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


@dataclass
class StalledLeastSquares:
    """Three window samples that all follow the mean of the three parameters: a run-up
    sample with target −2 and a test of two samples (1, 2) with targets 0 and 2. The
    least squares sit at the drive as it is (the mean error is zero), while the test's
    largest error (2 m/s on sample 2) could be lowered at the run-up's expense."""

    measured_e_max_test_m_s: float = 2.0
    options: ModelBasedOptions = field(default_factory=ModelBasedOptions)
    rows: np.ndarray = field(default_factory=lambda: np.arange(3))
    scenario_weights: list[float] = field(default_factory=lambda: [1.0])
    emphasis: np.ndarray | None = None
    #: One sample per second: the two-sample test is no short test (``short_test_s``).
    sample_rate_Hz: float = 1.0
    coupled: list[SimpleNamespace] = field(
        default_factory=lambda: [SimpleNamespace(spool_rate_V_s=np.inf)]
    )

    def __post_init__(self) -> None:
        self.inputs = SimpleNamespace(
            target_m_s=np.array([-2.0, 0.0, 2.0]),
            metrics={"e_max_test_m_s": self.measured_e_max_test_m_s},
        )

    def forecast(self, p: np.ndarray) -> SimpleNamespace:
        return SimpleNamespace(
            velocity_m_s=np.full(3, float(np.mean(p))),
            weights=np.ones(3),
            test_span=(1, 2),
            counted=np.ones(3, dtype=bool),
        )

    def row_weights(self, forecast: SimpleNamespace) -> np.ndarray:
        q = forecast.weights.copy()
        return q if self.emphasis is None else q * self.emphasis

    def cost(self, p: np.ndarray, row_weights: list[np.ndarray] | None = None):
        fc = self.forecast(p)
        q = self.row_weights(fc) if row_weights is None else row_weights[0]
        e = self.inputs.target_m_s - fc.velocity_m_s
        return float(q @ (e * e) / q.sum()), [fc]

    def _penalty_matrix(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros((3, 3)), np.zeros(3)

    def jacobian(self, p: np.ndarray, scenario: int) -> np.ndarray:
        return np.ones((3, 3)) / 3.0


def test_a_stalled_update_is_solved_again_towards_the_tests_largest_error() -> None:
    """The plain Gauss–Newton step is zero (closed form: the mean error is zero); the
    re-solve with the test's samples emphasised lowers the forecast e_max over the test
    by more than ``STALL_MINIMAX_GAIN`` and is taken."""
    problem = StalledLeastSquares()
    p, info = solve_update(problem)
    assert info["stall_minimax"] == "used"
    assert "solved again towards the test's largest error" in info["stall_note"]
    velocity = problem.forecast(p).velocity_m_s
    e_max_test = float(np.max(np.abs(problem.inputs.target_m_s[1:] - velocity[1:])))
    assert e_max_test < (1.0 - STALL_MINIMAX_GAIN) * 2.0
    assert np.mean(p) > 0.0  # towards the test sample with the largest error
    assert info["objective_end"] > info["objective_start"]  # the mean trades for the max
    assert problem.emphasis is None


def test_a_stalled_update_is_left_alone_when_the_model_does_not_reproduce_the_last_test() -> None:
    """The forecast of the last drive reads 2 m/s over the test, the measured test 1 m/s
    (off by more than ``REPLAY_MISMATCH``): the model's view of the test is not trusted,
    and the update stays the last drive (which the check before the shot says)."""
    problem = StalledLeastSquares(measured_e_max_test_m_s=1.0)
    assert abs(2.0 - 1.0) > REPLAY_MISMATCH * 1.0
    p, info = solve_update(problem)
    assert info["stall_minimax"] == "not tried"
    assert "does not reproduce the last test" in info["stall_note"]
    assert not np.any(p)


def test_a_stalled_update_is_left_alone_with_stall_minimax_off() -> None:
    p, info = solve_update(StalledLeastSquares(options=ModelBasedOptions(stall_minimax=0.0)))
    assert info["gauss_newton_steps_taken"] == 0 and "stall_minimax" not in info
    assert not np.any(p)


def test_theemphasis_on_test_is_the_lawson_weight_on_the_test_and_one_elsewhere() -> None:
    """Closed form: ``(0.25 + |e_i| / max_test |e|)^k`` on the forecast test's samples."""
    problem = StalledLeastSquares()
    forecast = problem.forecast(np.full(3, 0.5))  # errors −2.5, −0.5, 1.5
    emphasis = emphasis_on_test(problem, forecast, 2.0)
    expected = [1.0, (0.25 + 0.5 / 1.5) ** 2, (0.25 + 1.0) ** 2]
    np.testing.assert_allclose(emphasis, expected, rtol=1e-12)


@dataclass(frozen=True)
class _SpoolPlant:
    """A plant that is only its spool rate limit (what the solver reads of a plant)."""

    spool_rate_V_s: float
    c1: float = 1.0

    def with_parameters(self, *, c1: float, spool_rate_V_s: float) -> _SpoolPlant:
        return _SpoolPlant(spool_rate_V_s, c1)


class _SaturatedSpool(_KinkedProblem):
    """One sample whose forecast is ``p`` without a spool limit; with it the drive change
    is lost up to ``dead`` (the spool already at its rate limit there) and passed on
    beyond: ``max(p − dead, 0) + dead·[p ≥ dead]`` — at the last drive the limited plant's
    Jacobian is zero, and Gauss–Newton from there takes no step."""

    def __init__(self, limited: bool, dead: float = 0.5, target: float = 2.0) -> None:
        super().__init__(knee=0.0, flat=1.0, target=target)
        self.dead = dead
        self.options = SimpleNamespace(gauss_newton_steps=10, minimax=0.0, stall_minimax=0.0)
        self.coupled = [_SpoolPlant(900.0 if limited else np.inf)]

    def _limited(self) -> bool:
        return np.isfinite(self.coupled[0].spool_rate_V_s)

    def _velocity(self, p: np.ndarray) -> np.ndarray:
        p = np.atleast_1d(p)
        return np.where(p < self.dead, 0.0, p) if self._limited() else p

    def jacobian(self, p, scenario):
        lost = self._limited() and np.atleast_1d(p)[0] < self.dead
        return np.array([[0.0 if lost else 1.0]])

    def _penalty_matrix(self):
        return 1e-9 * np.eye(1), np.zeros(1)  # λ_c: the normal equations stay regular


def test_a_drive_change_a_saturated_spool_hides_is_found_from_the_unlimited_optimum() -> None:
    """Closed form: without the limit the optimum is p = target = 2; the limited plant
    passes p = 2 on unchanged (beyond the dead part), so the update reaches the target,
    where Gauss–Newton from the last drive alone stays at p = 0 (objective 4)."""
    problem = _SaturatedSpool(limited=True)
    p, info = solve_update(problem)
    assert info["spool_limit_second_start"] == "used"
    assert p[0] == pytest.approx(2.0, abs=1e-6)
    assert info["objective_end"] < 1e-9
    assert info["objective_start"] == pytest.approx(4.0)
    assert problem.coupled[0].spool_rate_V_s == 900.0  # the problem's own plants again


def test_without_a_spool_limit_the_solve_is_the_plain_gauss_newton() -> None:
    problem = _SaturatedSpool(limited=False)
    p, info = solve_update(problem)
    assert "spool_limit_second_start" not in info
    assert p[0] == pytest.approx(2.0, abs=1e-6)
