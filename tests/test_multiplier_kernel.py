"""The compiled constraint records (wmm.dynamics.multiplier_kernel) against the numpy formulation
they replace, bit for bit: λ = (A Aᵀ)⁻¹ A (B τ − M S v̇ − h) (wmm.dynamics.kkt) and the
residual max |A q̇|, on robots with one constraint row (the paper's), three (wheels as joints:
TIAGo, a composed rover) and none (TIAGo Pro's omnidirectional base)."""

from __future__ import annotations

import numpy as np
import pytest

import wmm
from wmm.dynamics.kkt import multiplier
from wmm.dynamics.multiplier_kernel import DPOSV, multiplier_values, residual_value
from wmm.dynamics.reduced import solve_spd
from wmm.model.robot import Terms
from wmm.simulation.simulate import constraint_residual


@pytest.fixture(scope="module", params=["paper", "tiago_wheels", "rover_panda", "tiago_pro"])
def robot(request) -> wmm.Robot:
    if request.param == "paper":
        return wmm.load_paper_robot()
    return wmm.Robot.from_config(request.param)


def _states(robot: wmm.Robot, n: int = 40) -> list[tuple[Terms, np.ndarray]]:
    rng = np.random.default_rng(7)
    return [(robot.terms(robot.random_configuration(rng), rng.normal(size=robot.n_reduced)),
             10 * rng.normal(size=robot.n_inputs)) for _ in range(n)]


def _readable_multiplier(robot: wmm.Robot, terms: Terms, tau: np.ndarray) -> np.ndarray:
    """The numpy formulation (kkt.multiplier before it was compiled)."""
    A = robot.constraint_matrix(terms.q)
    if len(A) == 0:
        return np.zeros(0)
    vdot = solve_spd(terms.reduced_mass, robot.reduced_input @ tau - terms.reduced_bias)
    force = robot.input_matrix(terms.q) @ tau - terms.M @ (terms.S @ vdot) - terms.h
    return solve_spd(A @ A.T, A @ force)


def test_multiplier_is_the_numpy_formulation_bit_for_bit(robot: wmm.Robot) -> None:
    for terms, tau in _states(robot):
        expected = _readable_multiplier(robot, terms, tau)
        got = multiplier(robot, terms, tau)
        if robot.n_constraints == 1:
            assert isinstance(got, float)
        np.testing.assert_array_equal(np.atleast_1d(got), expected)


def test_residual_is_the_numpy_formulation_bit_for_bit(robot: wmm.Robot) -> None:
    for terms, _ in _states(robot):
        A = robot.constraint_matrix(terms.q)
        expected = float(np.abs(A @ terms.qdot).max(initial=0.0))
        assert constraint_residual(robot, terms) == expected
        # off the constraint too (q̇ not S v): the same numbers
        qdot = terms.qdot + np.linspace(-1.0, 1.0, robot.nv)
        assert residual_value(A, qdot) == float(np.abs(A @ qdot).max(initial=0.0))


def test_residual_of_a_nan_is_nan() -> None:
    assert np.isnan(residual_value(np.ones((2, 3)), np.array([1.0, np.nan, 0.0])))


def test_a_matrix_not_positive_definite_is_reported() -> None:
    """info ≠ 0 from dposv, as solve_spd raises LinAlgError for it; kkt.multiplier raises too."""
    n = 3
    _, info = multiplier_values(DPOSV, np.ones((1, n)), np.eye(n), np.ones(n), np.eye(n), np.eye(n),
                                np.zeros(n), -np.eye(n), np.zeros(n), np.eye(n))
    assert info != 0
    robot = wmm.load_paper_robot()
    terms, tau = _states(robot, 1)[0]
    terms.reduced_mass = -terms.reduced_mass
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        multiplier(robot, terms, tau)
