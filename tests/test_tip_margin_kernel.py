"""The tip margin's compiled arithmetic (wmm.dynamics.tip_margin_kernel) against the readable
formulas it replaces, in Python floats, bit for bit (==), on random centroidal rates, poses and
supports (random edges, F_z of either sign), and tipping_test on the paper's robot against them."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.dynamics.contact import robot_support, tipping_test
from wmm.dynamics.reduced import configuration_acceleration, reduced_acceleration
from wmm.dynamics.tip_margin_kernel import tip_margin
from wmm.scenario.scenario import load_scenario


def _readable(rate: list[float], com: list[float], q: list[float], weight: list[float],
              floor: float, edges: list[tuple[float, float, float]]) -> float:
    gx, gy, gz = weight
    cx, cy, cz = com
    x, y, phi = q[:3]
    fx, fy, fz = rate[0] - gx, rate[1] - gy, rate[2] - gz
    if not fz > 0:
        return -math.inf
    ax, ay, az = cx - x, cy - y, cz - floor
    nx, ny = rate[3] + ay * fz - az * fy, rate[4] + az * fx - ax * fz
    cos, sin = math.cos(phi), math.sin(phi)
    px, py = (cos * -ny + sin * nx) / fz, (-sin * -ny + cos * nx) / fz
    return min(ux * px + uy * py - c for ux, uy, c in edges)


@pytest.mark.parametrize("seed", range(50))
def test_the_kernel_is_the_readable_formula(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rate, com = rng.standard_normal(6) * 50, rng.standard_normal(3)
    q = np.concatenate((rng.uniform(-5, 5, 2), rng.uniform(-10, 10, 1), rng.standard_normal(4)))
    weight = np.array([0.0, 0.0, -9.81 * rng.uniform(10, 100)])
    floor = float(rng.uniform(-0.1, 0.1))
    angles = rng.uniform(0, 2 * math.pi, rng.integers(3, 7))
    edges = np.column_stack((np.cos(angles), np.sin(angles), rng.uniform(0.1, 1, len(angles))))
    truth = _readable(rate.tolist(), com.tolist(), q.tolist(), weight.tolist(), floor,
                      [tuple(edge) for edge in edges.tolist()])
    assert tip_margin(rate, com, q, weight, floor, edges) == truth


def test_tipping_test_is_the_readable_formula(robot: wmm.Robot) -> None:
    margin = tipping_test(robot)
    model, data = robot.model, robot.model.createData()
    support = robot_support(robot)
    normals, offsets = support.edges
    edges = list(zip(normals[:, 0].tolist(), normals[:, 1].tolist(), offsets.tolist(),
                     strict=True))
    weight = (pin.computeTotalMass(model) * model.gravity.linear).tolist()
    start, rng = load_scenario(None, robot).start_configuration(robot), np.random.default_rng(3)
    for _ in range(20):
        q = start + rng.uniform(-0.5, 0.5, len(start))
        terms = robot.terms(q, rng.standard_normal(robot.n_reduced))
        tau = rng.standard_normal(robot.n_inputs) * 5
        qddot = configuration_acceleration(robot, terms, reduced_acceleration(robot, terms, tau))
        rate = pin.computeCentroidalMomentumTimeVariation(model, data, terms.q, terms.qdot,
                                                          qddot).vector.tolist()
        truth = _readable(rate, data.com[0].tolist(), terms.q.tolist(), weight, support.floor,
                          edges)
        assert margin(terms, tau) == truth
