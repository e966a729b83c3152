"""The closed loop's state derivative (wmm.dynamics.reduced.state_derivative) against its
readable formulation: [q̇, reduced_acceleration(robot, terms, τ)], numpy's concatenation of q̇
and LAPACK's solve of Sᵀ M S v̇ = Sᵀ B τ − Sᵀ h, bit for bit (tolerance 0: the same products and
the same LAPACK call)."""

from __future__ import annotations

import numpy as np
import pytest

import wmm
from wmm.dynamics.reduced import reduced_acceleration, state_derivative


@pytest.mark.parametrize("robot", [wmm.load_paper_robot(), wmm.Robot.from_config("tiago_pro")],
                         ids=["paper", "tiago_pro"])
def test_the_state_derivative_is_q_dot_then_the_reduced_acceleration(robot: wmm.Robot) -> None:
    """Random states and torques; tiago_pro has more wheel torques than base velocities."""
    rng = np.random.default_rng(5)
    for _ in range(300):
        q = robot.random_configuration(rng)
        terms = robot.terms(q, rng.uniform(-0.5, 0.5, robot.n_reduced))
        tau = rng.uniform(-5.0, 5.0, robot.n_inputs)
        expected = np.concatenate((terms.qdot, reduced_acceleration(robot, terms, tau)))
        assert state_derivative(robot, terms, tau).tobytes() == expected.tobytes()
        assert state_derivative(robot, terms, list(tau)).tobytes() == expected.tobytes()


def test_a_reduced_mass_matrix_not_positive_definite_is_refused() -> None:
    robot = wmm.load_paper_robot()
    terms = robot.terms(robot.random_configuration(np.random.default_rng(2)),
                        np.zeros(robot.n_reduced))
    terms.reduced_mass = -terms.reduced_mass
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        state_derivative(robot, terms, np.zeros(robot.n_inputs))


def test_lapacks_dposv_from_numba_is_scipys_bit_for_bit() -> None:
    """The compiled solve (wmm.dynamics.multiplier_kernel's dposv call, used by
    reduced_kernel.state_rate) against scipy's lapack.dposv on random symmetric positive
    definite matrices of the sizes here (and matrices off symmetry by round-off: the same
    triangle is read), tolerance 0."""
    from scipy.linalg import lapack

    from wmm.dynamics.reduced import state_rate_kernel
    from wmm.dynamics.reduced_kernel import state_rate

    _, dposv = state_rate_kernel()
    rng = np.random.default_rng(9)
    for trial in range(400):
        n = int(rng.integers(1, 12))
        root = rng.standard_normal((n, n))
        mass = root @ root.T + 0.1 * np.eye(n) + 1e-15 * (trial % 2) * rng.standard_normal((n, n))
        rhs = rng.standard_normal(n)
        rate = np.empty(1 + n)
        info = state_rate(dposv, np.array([0.5]), np.eye(n), rhs, np.zeros(n), mass, rate)
        _, expected, expected_info = lapack.dposv(mass, rhs)
        assert info == expected_info == 0 and rate[1:].tobytes() == expected.tobytes()
