"""Pinocchio on the URDF (wmm.Robot) against the SymPy derivation (wmm.verification.symbolic).

The parameters are ``robot.params`` of ``wmm.load_paper_robot()`` (read from
urdf/paper_wmm.toml, from which the URDF is generated). Tolerances:

* 1e-10 absolute for every matrix (entries are O(100) at most; the observed worst is ~1e-12,
  for C, which Pinocchio assembles from spatial quantities);
* 1e-7 for J̇ and J̇ v against a central finite difference of J along q̇ with step 1e-6
  (truncation O(h²) ~ 1e-12, round-off ~ 1e-16 / h ~ 1e-10).
"""

from __future__ import annotations

import numpy as np
import pytest

from wmm import load_paper_robot
from wmm.verification import paper
from wmm.verification.symbolic import symbolic_model

N_STATES = 128
TOL = 1e-10
FD_STEP = 1e-6
FD_TOL = 1e-7

ROBOT = load_paper_robot()
P = ROBOT.params
MODEL = symbolic_model()


def _states() -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(q, an arbitrary q̇, reduced velocities v) with q inside the joint limits."""
    rng = np.random.default_rng(7)
    return [(ROBOT.random_configuration(rng), rng.uniform(-2.0, 2.0, 5),
             rng.uniform(-2.0, 2.0, 4)) for _ in range(N_STATES)]


STATES = _states()


def _worst(pairs: list[tuple[np.ndarray, np.ndarray]]) -> float:
    return max(float(np.max(np.abs(a - b))) for a, b in pairs)


def test_mass_matrix() -> None:
    assert _worst([(ROBOT.mass_matrix(q), MODEL.mass_matrix(q, P)) for q, _, _ in STATES]) <= TOL


def test_coriolis_matrix_equals_christoffel_entrywise() -> None:
    """computeCoriolisMatrix is the Christoffel factorisation here, not merely C q̇."""
    assert _worst([(ROBOT.coriolis_matrix(q, qd), MODEL.coriolis_matrix(q, qd, P))
                   for q, qd, _ in STATES]) <= TOL


def test_pinocchio_mdot_minus_2c_is_skew() -> None:
    for q, qd, _ in STATES:
        N = MODEL.mass_matrix_dot(q, qd, P) - 2.0 * ROBOT.coriolis_matrix(q, qd)
        assert np.max(np.abs(N + N.T)) <= TOL


def test_gravity() -> None:
    assert _worst([(ROBOT.gravity(q), MODEL.gravity(q, P)) for q, _, _ in STATES]) <= TOL


def test_constraint_and_null_space() -> None:
    for q, _, _ in STATES:
        A, S = ROBOT.constraint_matrix(q), ROBOT.null_space(q)
        assert np.max(np.abs(A - MODEL.constraint_matrix(q, P))) <= TOL
        assert np.max(np.abs(S - MODEL.selection_matrix(q, P))) <= TOL
        assert np.max(np.abs(A @ S)) <= TOL
        assert np.linalg.matrix_rank(S) == 4


def test_task_and_task_jacobian() -> None:
    for q, _, _ in STATES:
        assert np.max(np.abs(ROBOT.task(q) - MODEL.task(q, P))) <= TOL
        assert np.max(np.abs(ROBOT.task_jacobian(q) - MODEL.task_jacobian(q, P))) <= TOL


@pytest.mark.parametrize("reference", ["symbolic", "corrected paper"])
def test_input_matrix(reference: str) -> None:
    other = {"symbolic": lambda q: MODEL.input_matrix(q, P),
             "corrected paper": lambda q: paper.input_matrix(q, P, printed=False)}[reference]
    assert _worst([(ROBOT.input_matrix(q), other(q)) for q, _, _ in STATES]) <= TOL


def test_printed_input_matrix_differs_from_pinocchio() -> None:
    """Control: the as-printed B (1/r on the joint rows, whole track) is far from the URDF's."""
    q = STATES[0][0]
    assert np.max(np.abs(ROBOT.input_matrix(q) - paper.input_matrix(q, P, printed=True))) > 1.0


def test_jacobian_determinant() -> None:
    for q, _, _ in STATES:
        expected = P["l2"] ** 2 * np.cos(q[4]) ** 2 * np.cos(q[3])
        assert abs(np.linalg.det(ROBOT.task_jacobian(q)) - expected) <= TOL


def _jacobian_rate_fd(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """dJ/dt along q̇ = S v, central difference (J depends on q only)."""
    qdot = ROBOT.null_space(q) @ v
    return (ROBOT.task_jacobian(q + FD_STEP * qdot)
            - ROBOT.task_jacobian(q - FD_STEP * qdot)) / (2 * FD_STEP)


def test_task_jacobian_rate_against_finite_differences() -> None:
    for q, _, v in STATES:
        assert np.max(np.abs(ROBOT.task_jacobian_rate(q, v) - _jacobian_rate_fd(q, v))) <= FD_TOL


def test_task_drift_against_finite_differences() -> None:
    for q, _, v in STATES:
        drift = ROBOT.task_drift(q, v)
        assert np.max(np.abs(drift - _jacobian_rate_fd(q, v) @ v)) <= FD_TOL
        assert np.max(np.abs(drift - ROBOT.task_jacobian_rate(q, v) @ v)) <= TOL
