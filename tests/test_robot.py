"""Kinematics and dynamics of the Robot against independent truth.

Truth: the SymPy derivation of the same model (wmm.verification.symbolic), the paper's eq. (5), and
finite differences (tests only). Tolerances: 1e-10 for matrices against the symbolic model (entries
are O(100)); 1e-6 for central differences with step 1e-6 (truncation ~1e-12·|f'''|, round-off
~1e-10/step).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import wmm
from wmm.verification.symbolic import symbolic_model

TOL = 1e-10
FD_STEP, FD_TOL = 1e-6, 1e-6


def test_sizes_and_params(robot: wmm.Robot) -> None:
    assert (robot.nq, robot.nv, robot.n_reduced) == (5, 5, 4)
    assert robot.joint_names == ["x", "y", "phi", "theta1", "theta2"]
    assert set(robot.params) == {"m0", "m1", "m2", "l1", "l2", "r1", "r2", "J0", "J1", "J2",
                                 "d", "r", "R", "g"}
    assert robot.params["d"] == pytest.approx(0.2, abs=1e-15)  # read back from the URDF


def test_random_configuration_within_limits(robot: wmm.Robot) -> None:
    rng = np.random.default_rng(1)
    qs = np.array([robot.random_configuration(rng) for _ in range(200)])
    assert np.all(qs >= robot.model.lowerPositionLimit)
    assert np.all(qs <= robot.model.upperPositionLimit)
    assert np.ptp(qs[:, 4]) > 2.5  # spans most of θ2's ±90°


def test_mass_matrix_spd_and_equal_to_symbolic(robot: wmm.Robot, states) -> None:
    model = symbolic_model()
    for q, _ in states:
        M = robot.mass_matrix(q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0
        assert np.abs(M - model.mass_matrix(q, robot.params)).max() < TOL


def test_coriolis_skew_and_gravity(robot: wmm.Robot, states) -> None:
    model = symbolic_model()
    for q, v in states:
        qdot = robot.null_space(q) @ v
        C = robot.coriolis_matrix(q, qdot)
        N = model.mass_matrix_dot(q, qdot, robot.params) - 2 * C
        assert np.abs(N + N.T).max() < TOL
        assert np.abs(robot.gravity(q) - model.gravity(q, robot.params)).max() < TOL


def test_constraint_and_null_space(robot: wmm.Robot, states) -> None:
    model = symbolic_model()
    for q, v in states:
        A, S = robot.constraint_matrix(q), robot.null_space(q)
        assert A.shape == (1, 5) and S.shape == (5, 4)
        assert np.abs(A @ S).max() < 1e-14
        assert np.linalg.matrix_rank(S) == 4
        assert np.abs(A - model.constraint_matrix(q, robot.params)).max() < TOL
        assert np.abs(S - model.selection_matrix(q, robot.params)).max() < TOL
        Sdot = robot.null_space_derivative(q, v)
        assert np.abs(robot.null_space_rate(q, v) - Sdot @ v).max() < 1e-14
        qdot = S @ v
        fd = (robot.null_space(q + FD_STEP * qdot) - robot.null_space(q - FD_STEP * qdot)) / (
            2 * FD_STEP)
        assert np.abs(Sdot - fd).max() < FD_TOL


def test_input_matrix_from_wheel_geometry(robot: wmm.Robot, states) -> None:
    r, b = robot.params["r"], robot.params["R"] / 2
    expected = np.eye(4)
    expected[:2, :2] = [[1 / r, 1 / r], [b / r, -b / r]]
    for q, v in states:
        B, S = robot.input_matrix(q), robot.null_space(q)
        assert np.abs(S.T @ B - expected).max() < 1e-12
        assert np.abs(robot.reduced_input_matrix() - expected).max() < 1e-12
        # wheel speeds are the wheels' rolling rates: power τᵀψ̇ = τᵀ Bᵀ q̇
        assert np.abs(robot.wheel_speeds(q, v) - B[:, :2].T @ (S @ v)).max() < 1e-12


def test_task_is_equation_5(robot: wmm.Robot, states) -> None:
    p = robot.params
    for q, _ in states:
        x, y, phi, t1, t2 = q
        expected = [x + p["l2"] * math.cos(t2) * math.cos(phi + t1),
                    y + p["l2"] * math.cos(t2) * math.sin(phi + t1),
                    p["l1"] + p["l2"] * math.sin(t2), phi]
        assert np.abs(robot.task(q) - expected).max() < 1e-13


def test_task_jacobian_and_its_rate(robot: wmm.Robot, states) -> None:
    model = symbolic_model()
    for q, v in states:
        S = robot.null_space(q)
        J = robot.task_jacobian(q)
        assert np.abs(J - model.task_jacobian(q, robot.params)).max() < TOL
        qdot = S @ v
        fd = (robot.task(q + FD_STEP * qdot) - robot.task(q - FD_STEP * qdot)) / (2 * FD_STEP)
        assert np.abs(J @ v - fd).max() < FD_TOL
        Jdot = robot.task_jacobian_rate(q, v)
        fd_J = (robot.task_jacobian(q + FD_STEP * qdot)
                - robot.task_jacobian(q - FD_STEP * qdot)) / (2 * FD_STEP)
        assert np.abs(Jdot - fd_J).max() < FD_TOL
        assert np.abs(robot.task_drift(q, v) - Jdot @ v).max() < 1e-12
        terms = robot.terms(q, v)
        assert np.abs(terms.J - J).max() < 1e-14 and np.abs(terms.X - robot.task(q)).max() < 1e-14


def test_det_J_closed_form(robot: wmm.Robot, states) -> None:
    l2 = robot.params["l2"]
    for q, _ in states:
        expected = l2**2 * math.cos(q[4]) ** 2 * math.cos(q[3])
        assert np.linalg.det(robot.task_jacobian(q)) == pytest.approx(expected, abs=1e-12)


def test_inverse_task_reproduces_paper_section_5(robot: wmm.Robot) -> None:
    # The paper prints X to 3 decimals: z_s = 3.732 ≈ 2 + 2 sin 60°; dθ2 = dz / (l2 cos θ2),
    # so its rounding (≤ 5e-4 m) moves θ2 by ≤ 5e-4 rad.
    qs = robot.inverse_task([1, 0, 3.732, 0], {"theta1": 0.0})
    assert qs[3] == 0.0 and math.degrees(qs[4]) == pytest.approx(60, abs=math.degrees(5e-4))
    assert np.abs(robot.task(qs) - [1, 0, 3.732, 0]).max() < 1e-12
    qd = robot.inverse_task([3, 3.463, 3, math.radians(30)], {"theta1": math.radians(60)})
    assert math.degrees(qd[4]) == pytest.approx(30, abs=1e-9)
    # the extra choice θ1 fixes the base: C lies l2 cos θ2 from A, along −(φ + θ1)
    reach = 2 * math.cos(math.radians(30))
    assert qd[:2] == pytest.approx([3.0, 3.463 - reach], abs=1e-10)
    # choosing the base instead gives θ1 back
    qb = robot.inverse_task([3, 3.463, 3, math.radians(30)], {"x": qd[0], "y": qd[1]})
    assert qb[3] == pytest.approx(math.radians(60), abs=1e-10)


def test_unreachable_task_is_an_input_error(robot: wmm.Robot) -> None:
    with pytest.raises(wmm.InputError, match="unreachable"):
        robot.inverse_task([3, 3, 4.5, 0], {})  # z_A > l1 + l2
    with pytest.raises(wmm.InputError, match="unknown joint"):
        robot.inverse_task([3, 3, 3, 0], {"wrist": 0.0})
    with pytest.raises(wmm.InputError, match="4 finite numbers"):
        robot.inverse_task([3, np.nan, 3, 0], {})
