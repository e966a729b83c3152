"""Robot.terms (its products in wmm.model.terms_kernel) against its readable formulation.

The readable formulation (numpy and Pinocchio, Robot.terms before its products were compiled)
is kept here as the reference; the kernel does the same operations in the same order (the
products through the same BLAS routines), so the two agree bit for bit, on every bundled robot:
the paper's, TIAGo (with and without wheel joints), the omnidirectional and skid-steer bases,
and the mounted arm. Independently of numpy, every field is also its definition in Robot's
single-purpose methods to 1e-12 (those methods multiply in other shapes: round-off apart).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.model.robot import Robot, Terms

NAMES = ("paper", "tiago", "tiago_wheels", "tiago_pro", "skid_ur5", "omni_ur5", "rover_panda")
TOL = 1e-12
_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.fixture(scope="module", params=NAMES)
def robot(request: pytest.FixtureRequest) -> Robot:
    return wmm.Robot.from_config(request.param)


def _states(robot: Robot, n: int = 20) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(7)
    states = []
    for _ in range(n):
        q = robot.random_configuration(rng)
        q[:2], q[2] = rng.normal(size=2), rng.uniform(-4.0, 4.0)
        states.append((q, rng.normal(size=robot.n_reduced)))
    return states


def _readable_terms(robot: Robot, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
    """Robot.terms' fields by numpy's products (its formulation before wmm.model.terms_kernel).
    """
    model, data = robot.model, robot.model.createData()
    S = robot.null_space(q)
    qdot = S @ v
    drift = robot.null_space_rate(q, v)
    M = pin.crba(model, data, q).copy()
    h = pin.rnea(model, data, q, qdot, drift).copy()
    J = np.empty((4, robot.n_reduced))
    J[:3] = pin.computeFrameJacobian(model, data, q, robot.ee_id, _WORLD)[:3] @ S
    J[3] = S[2]
    X = np.append(data.oMf[robot.ee_id].translation, q[2])
    return {"S": S, "qdot": qdot, "drift": drift, "M": M, "h": h,
            "G": pin.computeGeneralizedGravity(model, data, q).copy(), "X": X, "J": J,
            "reduced_mass": S.T @ M @ S, "reduced_bias": S.T @ h}


def test_the_terms_are_the_readable_formulation_bit_for_bit(robot: Robot) -> None:
    for q, v in _states(robot):
        terms = robot.terms(q, v)
        for name, expected in _readable_terms(robot, q, v).items():
            assert np.array_equal(getattr(terms, name), expected), name


def test_the_terms_are_their_definitions(robot: Robot) -> None:
    for q, v in _states(robot, 5):
        terms = robot.terms(q, v)
        M, S = robot.mass_matrix(q), robot.null_space(q)
        qdot = S @ v
        h = (M @ robot.null_space_rate(q, v) + robot.coriolis_matrix(q, qdot) @ qdot
             + robot.gravity(q))
        expected = {"M": M, "h": h, "G": robot.gravity(q), "X": robot.task(q),
                    "J": robot.task_jacobian(q), "reduced_mass": S.T @ M @ S,
                    "reduced_bias": S.T @ h}
        for name, value in expected.items():
            scale = max(1.0, float(np.abs(value).max()))
            assert np.abs(getattr(terms, name) - value).max() < TOL * scale, name


def test_later_terms_leave_earlier_ones_alone(robot: Robot) -> None:
    """Terms are kept by caches (ClosedLoop, the limit QP): no field is a buffer that the next
    call (or another Pinocchio call on the robot's data) writes into."""
    (q, v), (q2, v2) = _states(robot, 2)
    terms = robot.terms(q, v)
    kept = {name: np.copy(getattr(terms, name)) for name in Terms.__slots__
            if isinstance(getattr(terms, name), np.ndarray)}
    robot.terms(q2, v2)
    robot.task_jacobian_rate(q2, v2)
    for name, value in kept.items():
        assert np.array_equal(getattr(terms, name), value), name
