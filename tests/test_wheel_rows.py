"""A(q)'s rows and B(q)'s wheel columns, compiled (wmm.model.wheel_rows), and the wheel speeds,
against the numpy formulation they replace, bit for bit, on massless wheels (the paper's robot)
and wheels as joints (TIAGo, a composed rover)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wmm


@pytest.fixture(scope="module", params=["paper", "tiago_wheels", "rover_panda"])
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


def test_wheel_speeds_are_the_numpy_formulation_bit_for_bit(robot: wmm.Robot) -> None:
    rng = np.random.default_rng(12)
    r, b = robot.axle.wheel_radius, robot.axle.half_track
    for _ in range(200):
        v = rng.normal(size=robot.n_reduced)
        expected = np.array([(v[0] + b * v[1]) / r, (v[0] - b * v[1]) / r])
        np.testing.assert_array_equal(robot.wheel_speeds(robot.random_configuration(rng), v),
                                      expected)
