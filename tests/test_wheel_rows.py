"""A(q)'s rows and B(q)'s wheel columns, compiled (wmm.model.wheel_rows), and the wheel speeds,
against the numpy formulation they replace, bit for bit, on massless wheels (the paper's robot)
and wheels as joints (TIAGo, a composed rover)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import wmm


@pytest.fixture(scope="module", params=["paper", "tiago_wheels", "rover_panda", "skid_ur5"])
def robot(request) -> wmm.Robot:
    if request.param == "paper":
        return wmm.load_paper_robot()
    return wmm.Robot.from_config(request.param)


def _readable(robot: wmm.Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A(q) and B(q) as Robot computed them in numpy."""
    right, left = robot._wheel_jacobians(q)
    c, s = math.cos(q[2]), math.sin(q[2])
    forward, lateral = np.array([c, s, 0.0]), np.array([-s, c, 0.0])
    rows = [lateral @ (right[:3] + left[:3]) / 2]
    B = robot._input_template.copy()
    if robot.wheel_indices:
        r = robot.axle.wheel_radius
        rows += [forward @ J[:3] - r * lateral @ J[3:] for J in (right, left)]
    else:
        for column, jacobian in enumerate((right, left)):
            B[:, column] = forward @ jacobian[:3] / robot.axle.wheel_radius
    return np.array(rows), B


def test_rows_and_columns_are_the_numpy_formulation_bit_for_bit(robot: wmm.Robot) -> None:
    rng = np.random.default_rng(11)
    for _ in range(200):
        q = robot.random_configuration(rng)
        A, B = robot.constraint_matrix(q), robot.input_matrix(q)
        expected_A, expected_B = _readable(robot, q)
        np.testing.assert_array_equal(A, expected_A)
        np.testing.assert_array_equal(B, expected_B)
        assert A.shape == (robot.n_constraints, robot.nv)


def test_wheel_jacobians_are_pinocchio_s_full_pass_bit_for_bit(robot: wmm.Robot) -> None:
    """Without updateFramePlacements, on a Data whose frames were placed at another q: the
    Jacobians of computeJointJacobians + updateFramePlacements + getFrameJacobian on a fresh
    Data (getFrameJacobian places the frame itself)."""
    rng = np.random.default_rng(13)
    model, world = robot.model, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for _ in range(100):
        q = robot.random_configuration(rng)
        pin.framesForwardKinematics(model, robot.data, robot.random_configuration(rng))
        fresh = model.createData()
        pin.computeJointJacobians(model, fresh, q)
        pin.updateFramePlacements(model, fresh)
        for got, frame in zip(robot._wheel_jacobians(q), robot.wheel_ids, strict=True):
            np.testing.assert_array_equal(got, pin.getFrameJacobian(model, fresh, frame, world))


def test_shared_matrices_are_read_only_and_the_copies_are_the_callers(robot: wmm.Robot) -> None:
    """constraint_and_input's A and B (the records') are constraint_matrix's and input_matrix's
    values, read-only; the public methods' copies can be written without changing them."""
    q = robot.random_configuration(np.random.default_rng(14))
    A, B = robot.constraint_matrix(q), robot.input_matrix(q)
    shared_A, shared_B = robot.constraint_and_input(q)
    np.testing.assert_array_equal(shared_A, A)
    np.testing.assert_array_equal(shared_B, B)
    assert not shared_A.flags.writeable and not shared_B.flags.writeable
    A[...], B[...] = np.nan, np.nan
    np.testing.assert_array_equal(robot.constraint_matrix(q), shared_A)
    np.testing.assert_array_equal(robot.input_matrix(q), shared_B)
    assert robot.constraint_and_input(q)[0] is shared_A
    other = robot.random_configuration(np.random.default_rng(15))
    np.testing.assert_array_equal(robot.constraint_and_input(other)[0], _readable(robot, other)[0])


def test_wheel_speeds_are_the_numpy_formulation_bit_for_bit(robot: wmm.Robot) -> None:
    rng = np.random.default_rng(12)
    r, b = robot.axle.wheel_radius, robot.axle.half_track
    for _ in range(200):
        v = rng.normal(size=robot.n_reduced)
        expected = np.array([(v[0] + b * v[1]) / r, (v[0] - b * v[1]) / r])
        np.testing.assert_array_equal(robot.wheel_speeds(robot.random_configuration(rng), v),
                                      expected)
