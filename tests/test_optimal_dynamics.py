"""The optimal-control model's derivatives against finite differences, at random states.

Truth from outside the code under test: central differences (step 1e-6) of f(x, τ) itself, of
the RK4 node's x⁺ and of its cost (the analytic Jacobians of wmm.optimal.dynamics and
wmm.optimal.action must agree within 1e-6 relative to the largest entry, the issue's bound;
truncation ~1e-12·|f'''| and round-off ~1e-10 are far below it), and f against the simulator's
reduced acceleration (wmm.dynamics.reduced, 1e-12). Three robots: the paper's (massless wheels,
p = (−d, 0)), TIAGo (10 reduced velocities) and TIAGo with wheel joints (m = 3).
"""

from __future__ import annotations

import numpy as np
import pytest

import wmm
from wmm.dynamics.reduced import reduced_acceleration
from wmm.optimal.action import NodeModel
from wmm.optimal.costs import NodeCost
from wmm.optimal.dynamics import ReducedDynamics

FD_STEP, FD_TOL, TOL = 1e-6, 1e-6, 1e-12
STATES = 5


@pytest.fixture(scope="module", params=["paper", "tiago", "tiago_wheels"])
def robot(request) -> wmm.Robot:
    if request.param == "paper":
        return wmm.load_paper_robot()
    return wmm.Robot.from_config(request.param)


def _random_states(robot: wmm.Robot, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(np.concatenate((robot.random_configuration(rng), rng.normal(size=robot.n_reduced))),
             rng.normal(scale=3.0, size=robot.n_reduced)) for _ in range(STATES)]


def _jacobian(f, point: np.ndarray) -> np.ndarray:
    columns = [(f(point + FD_STEP * e) - f(point - FD_STEP * e)) / (2 * FD_STEP)
               for e in np.eye(len(point))]
    return np.column_stack(columns) if np.ndim(columns[0]) else np.array(columns)


def _relative(analytic: np.ndarray, numeric: np.ndarray) -> float:
    return float(np.abs(analytic - numeric).max() / max(np.abs(numeric).max(), 1.0))


def test_f_is_the_simulators_reduced_dynamics(robot: wmm.Robot) -> None:
    dynamics = ReducedDynamics(robot)
    data = dynamics.create_data()
    for x, tau in _random_states(robot, 1):
        q, v = x[:robot.nq], x[robot.nq:]
        xdot = dynamics.calc(data, x, tau)
        terms = robot.terms(q, v)
        assert np.allclose(xdot[:robot.nq], terms.qdot, rtol=0, atol=TOL)
        expected = reduced_acceleration(robot, terms, tau)
        assert np.abs(xdot[robot.nq:] - expected).max() <= TOL * max(1, np.abs(expected).max())


def _dynamics_differences(dynamics: ReducedDynamics, x: np.ndarray, tau: np.ndarray):
    def in_x(y: np.ndarray) -> np.ndarray:
        return dynamics.calc(dynamics.create_data(), y, tau).copy()

    def in_u(u: np.ndarray) -> np.ndarray:
        return dynamics.calc(dynamics.create_data(), x, u).copy()

    return _jacobian(in_x, x), _jacobian(in_u, tau)


def test_dynamics_jacobians_match_finite_differences(robot: wmm.Robot) -> None:
    dynamics = ReducedDynamics(robot)
    data = dynamics.create_data()
    for x, tau in _random_states(robot, 2):
        dynamics.calc_diff(data, x, tau)
        Fx, Fu = _dynamics_differences(dynamics, x, tau)
        assert _relative(data.Fx, Fx) <= FD_TOL
        assert _relative(data.Fu, Fu) <= FD_TOL


def _node(robot: wmm.Robot, dt: float, seed: int) -> NodeModel:
    rng = np.random.default_rng(seed)
    bound = rng.uniform(1.0, 10.0, size=robot.n_reduced)
    cost = NodeCost(goal=rng.normal(size=4), task=rng.uniform(0.5, 2.0, size=4), velocity=0.3,
                    torque=0.2, torque_scale=bound, dt=dt)
    return NodeModel(ReducedDynamics(robot), cost, bound)


def _node_differences(model: NodeModel, x: np.ndarray, u: np.ndarray | None):
    """Central differences of x⁺ and of the cost in x, and in u (None for the terminal node)."""
    def evaluate(y: np.ndarray, w: np.ndarray | None) -> np.ndarray:
        data = model.createData()
        model.calc(data, y, w)
        return np.append(data.xnext, data.cost)

    in_x = _jacobian(lambda y: evaluate(y, u), x)
    in_u = None if u is None else _jacobian(lambda w: evaluate(x, w), u)
    return in_x, in_u


def test_rk4_node_derivatives_match_finite_differences(robot: wmm.Robot) -> None:
    model = _node(robot, 0.05, 3)
    data = model.createData()
    for x, u in _random_states(robot, 4):
        model.calc(data, x, u)
        model.calcDiff(data, x, u)
        in_x, in_u = _node_differences(model, x, u)
        assert _relative(data.Fx, in_x[:-1]) <= FD_TOL
        assert _relative(data.Fu, in_u[:-1]) <= FD_TOL
        assert _relative(data.Lx, in_x[-1]) <= FD_TOL
        assert _relative(data.Lu, in_u[-1]) <= FD_TOL


def test_terminal_node_cost_gradient_and_no_step(robot: wmm.Robot) -> None:
    model = _node(robot, 0.0, 5)
    data = model.createData()
    for x, _ in _random_states(robot, 6):
        model.calc(data, x)
        assert np.array_equal(data.xnext, x)
        model.calcDiff(data, x)
        assert np.array_equal(data.Fx, np.eye(len(x)))
        assert np.array_equal(data.Fu, np.zeros_like(data.Fu))
        assert _relative(data.Lx, _node_differences(model, x, None)[0][-1]) <= FD_TOL


def test_a_trial_state_off_the_finite_ones_costs_infinity(robot: wmm.Robot) -> None:
    """What box-FDDP's line search needs to reject a diverged rollout, and its backward pass
    to fail there instead of an exception aborting from C++ (wmm.optimal.action)."""
    for dt in (0.05, 0.0):
        model = _node(robot, dt, 7)
        data = model.createData()
        x, u = _random_states(robot, 8)[0]
        x[robot.nq] = np.nan
        model.calc(data, x, u if dt else None)
        assert data.cost == np.inf
    model = _node(robot, 0.05, 9)
    data = model.createData()
    model.calcDiff(data, x, u)
    assert np.isnan(data.Fx).all() and np.isnan(data.Fu).all()
