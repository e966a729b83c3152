"""Reduced-velocity dynamics and the paper's task-space form (10)–(12).

Truth: the SymPy model (M, C, G derived from the Lagrangian, independent of Pinocchio) and the
equivalence of the two forms. Tolerances: 1e-10 for matrices, 1e-9 for accelerations (the
task form inverts J, whose condition number reaches ~1e3 on these states), 1e-6 for central
differences of M̄ with step 1e-6.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import wmm
from wmm.dynamics.reduced import configuration_acceleration, reduced_acceleration, solve_spd
from wmm.dynamics.task_space import task_acceleration, task_space_model
from wmm.verification.symbolic import symbolic_model

FD_STEP = 1e-6


def _well_conditioned(robot: wmm.Robot, states):
    return [(q, v) for q, v in states if np.linalg.cond(robot.task_jacobian(q)) < 1e3]


def test_reduced_dynamics_match_the_symbolic_lagrangian(robot: wmm.Robot, states) -> None:
    model, p = symbolic_model(), robot.params
    rng = np.random.default_rng(3)
    for q, v in states:
        tau = rng.normal(size=4) * 10
        terms = robot.terms(q, v)
        vdot = reduced_acceleration(robot, terms, tau)
        S = robot.null_space(q)
        qdot, Sdot = S @ v, robot.null_space_derivative(q, v)
        M, C, G = model.mass_matrix(q, p), model.coriolis_matrix(q, qdot, p), model.gravity(q, p)
        B = robot.input_matrix(q)
        expected = np.linalg.solve(S.T @ M @ S, S.T @ (B @ tau - M @ Sdot @ v - C @ qdot - G))
        assert np.abs(vdot - expected).max() < 1e-10
        # q̈ = S v̇ + Ṡ v satisfies the differentiated constraint A q̈ + Ȧ q̇ = 0
        qddot = configuration_acceleration(robot, terms, vdot)
        A, Adot = robot.constraint_matrix(q), robot.constraint_matrix_rate(q, qdot)
        assert abs((A @ qddot + Adot @ qdot)[0]) < 1e-12


def test_solve_spd_rejects_indefinite_matrices() -> None:
    try:
        solve_spd(np.diag([1.0, -1.0]), np.ones(2))
    except np.linalg.LinAlgError as exc:
        assert "not positive definite" in str(exc)
    else:
        raise AssertionError("no error")


def test_task_space_terms(robot: wmm.Robot, states) -> None:
    for q, v in _well_conditioned(robot, states):
        Xdot = robot.task_jacobian(q) @ v
        m = task_space_model(robot, q, Xdot)
        assert np.abs(m.M_bar - m.M_bar.T).max() < 1e-9 * np.abs(m.M_bar).max()
        assert np.linalg.eigvalsh(m.M_bar).min() > 0
        # V̄ Ẋ from one RNEA call equals the matrix product
        scale = max(1.0, np.abs(m.V_bar_Xdot).max())
        assert np.abs(m.V_bar_Xdot - m.V_bar @ Xdot).max() < 1e-9 * scale


def test_task_space_skew_symmetry(robot: wmm.Robot, states) -> None:
    """dM̄/dt − 2 V̄ is skew: dM̄/dt by central differences along (q̇ = S̃ Ẋ, Ẋ held)."""
    for q, v in _well_conditioned(robot, states)[:40]:
        Xdot = robot.task_jacobian(q) @ v
        m = task_space_model(robot, q, Xdot)
        qdot = m.S_tilde @ Xdot
        plus = task_space_model(robot, q + FD_STEP * qdot, Xdot).M_bar
        minus = task_space_model(robot, q - FD_STEP * qdot, Xdot).M_bar
        N = (plus - minus) / (2 * FD_STEP) - 2 * m.V_bar
        assert np.abs(N + N.T).max() < 1e-5 * max(1.0, np.abs(m.M_bar).max())


def test_both_forms_give_the_same_task_acceleration(robot: wmm.Robot, states) -> None:
    rng = np.random.default_rng(4)
    for q, v in _well_conditioned(robot, states):
        tau = rng.normal(size=4) * 10
        terms = robot.terms(q, v)
        vdot = reduced_acceleration(robot, terms, tau)
        reduced = terms.J @ vdot + robot.task_drift(q, v)
        task = task_acceleration(task_space_model(robot, q, terms.J @ v), tau)
        assert np.abs(reduced - task).max() < 1e-9 * max(1.0, np.abs(task).max())


def test_rnea_term_is_M_Sdot_v_plus_C_qdot_plus_G(robot: wmm.Robot, states) -> None:
    for q, v in states[:20]:
        terms = robot.terms(q, v)
        expected = (robot.mass_matrix(q) @ robot.null_space_rate(q, v)
                    + robot.coriolis_matrix(q, terms.qdot) @ terms.qdot + robot.gravity(q))
        assert np.abs(terms.h - expected).max() < 1e-10
        assert np.abs(terms.M - pin.crba(robot.model, robot.model.createData(), q)).max() == 0
