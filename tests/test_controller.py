"""The APF controller (eq. 17–19) and its Lyapunov function (Appendix B).

Tolerances: 1e-9 relative for torques between the J⁻¹-free form and eq. (19) (which inverts J,
cond ≤ 1e3 here); 1e-9 for dV/dt against −ẊᵀK_DẊ, with d(SᵀMS)/dt built from the symbolic Ṁ.
"""

from __future__ import annotations

import numpy as np
import pytest

import wmm
from wmm.control.apf import APFController
from wmm.dynamics.reduced import reduced_acceleration
from wmm.verification.symbolic import symbolic_model

GOAL = np.array([3.0, 3.463, 3.0, np.radians(30)])


@pytest.fixture(scope="module")
def controller() -> APFController:
    return APFController.create(GOAL, [1.0, 2.0, 3.0, 0.5], [2.0, 2.0, 2.0, 1.0])


def test_torque_equals_equation_19(robot: wmm.Robot, states, controller) -> None:
    checked = 0
    for q, v in states:
        if np.linalg.cond(robot.task_jacobian(q)) > 1e3:
            continue
        tau = controller.torque(robot, robot.terms(q, v))
        paper = controller.paper_torque(robot, q, v)
        assert np.abs(tau - paper).max() < 1e-9 * max(1.0, np.abs(paper).max())
        checked += 1
    assert checked > 50


def test_lyapunov_derivative_is_minus_damping_power(robot: wmm.Robot, states, controller) -> None:
    model = symbolic_model()
    for q, v in states:
        terms = robot.terms(q, v)
        vdot = reduced_acceleration(robot, terms, controller.torque(robot, terms))
        S, Sdot = terms.S, robot.null_space_derivative(q, v)
        Mdot = model.mass_matrix_dot(q, terms.qdot, robot.params)
        reduced_mass_rate = Sdot.T @ terms.M @ S + S.T @ Mdot @ S + S.T @ terms.M @ Sdot
        Xdot = terms.J @ v
        dV = (-controller.error(terms.X) @ controller.K @ Xdot
              + v @ terms.reduced_mass @ vdot + 0.5 * v @ reduced_mass_rate @ v)
        assert dV == pytest.approx(-Xdot @ controller.KD @ Xdot, abs=1e-9)


def test_gains_and_goal_are_validated() -> None:
    with pytest.raises(wmm.InputError, match="KD must be symmetric positive definite"):
        APFController.create(GOAL, [1, 1, 1, 1], [2, 2, -1, 1])
    with pytest.raises(wmm.InputError, match="K must be 4 finite numbers"):
        APFController.create(GOAL, [1, 1, 1], [2, 2, 2, 1])
    with pytest.raises(wmm.InputError, match="goal must be 4 finite numbers"):
        APFController.create([1, 2, np.nan, 0], [1, 1, 1, 1], [2, 2, 2, 1])
