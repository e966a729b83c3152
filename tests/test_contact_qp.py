"""The contact rows of the limit QP (wmm.control.zmp_barrier, friction_barrier) on runs that
would tip over or slip.

The paper robot, arm upright (centre of mass 0.875 m above the floor, over C), pushed forward
by both wheels with τ_w = 20 N m: a = 2 τ_w / (r m) = 3.3 m/s² moves the ZMP h a / g = 0.30 m
back, behind the axle 0.2 m behind C: the caster lifts, the robot tips backward. The ZMP rows
must keep the margin at every sample (to 1e-9 m, the QP's rows being exact at the sampled
states) with zero slack; the friction rows must keep each wheel's friction use ≤ 1 (the run is
straight, so there is no lateral force and the pyramid is the cone).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmm.control.limits import LimitedController, Limits
from wmm.dynamics.contact import contact_history
from wmm.errors import InputError
from wmm.model.robot import Robot, Terms
from wmm.scenario.limits import parse_limits
from wmm.simulation.simulate import SimulationOptions, simulate

ROBOT = Robot.from_config("paper")
UPRIGHT = np.array([0.0, 0.0, 0.0, 0.0, math.pi / 2])
PUSH = 20.0


class Push:
    """Both wheels at τ_w, the arm held upright by gravity compensation and a PD law."""

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        hold = robot.reduced_input_inverse @ (terms.S.T @ terms.G)
        hold[2:] += -100.0 * (terms.q[3:] - UPRIGHT[3:]) - 40.0 * terms.v[2:]
        hold[:2] += PUSH
        return hold

    def lyapunov(self, terms: Terms) -> float:
        return 0.0

    def error(self, X: np.ndarray) -> np.ndarray:
        return np.zeros(4)


def _limits(**contact: float | bool) -> Limits:
    return Limits(np.full(4, 1e3), np.full(4, np.inf), {}, 2.0, (1.0, 1.0), 1e3, **contact)


def _run(controller: object, mu: float) -> dict[str, np.ndarray]:
    arrays = simulate(ROBOT, controller, UPRIGHT, options=SimulationOptions(  # type: ignore[arg-type]
        t_final=2.0, sample_dt=0.01)).arrays
    return {**arrays, **contact_history(ROBOT, arrays, mu)}


def test_zmp_rows_keep_a_tipping_push_inside_its_margin() -> None:
    plain = _run(Push(), 0.6)
    assert plain["tip_margin"].min() < -0.05  # it would tip over backward
    limited = LimitedController(Push(), ROBOT, _limits(hold_zmp=True, zmp_margin=0.05))
    held = _run(limited, 0.6)
    assert held["tip_margin"].min() >= 0.05 - 1e-9
    assert limited.statistics.slack_evaluations == 0 and limited.statistics.solves > 0
    assert held["v"][-1, 0] > 1.0  # still driving forward, as hard as the margin allows


def test_friction_rows_keep_the_wheels_gripping() -> None:
    mu = 0.25
    plain = _run(Push(), mu)
    assert plain["friction_use"].max() > 1.2
    limited = LimitedController(Push(), ROBOT, _limits(friction=mu, hold_friction=True))
    held = _run(limited, mu)
    assert held["friction_use"].max() <= 1.0 + 1e-9
    assert limited.statistics.slack_evaluations == 0 and held["v"][-1, 0] > 0.5


def test_contact_keys_of_the_limits_section() -> None:
    limits = parse_limits({"friction": 0.8, "hold_zmp": True, "zmp_margin": 0.03}, ROBOT)
    assert (limits.friction, limits.hold_friction, limits.hold_zmp, limits.zmp_margin) == (
        0.8, False, True, 0.03)
    for raw, message in (({"hold_zmp": 1}, "limits.hold_zmp must be true or false"),
                         ({"zmp_margin": -0.1}, "limits.zmp_margin must be a number ≥ 0"),
                         ({"friction": 0.0}, "limits.friction must be a positive number")):
        with pytest.raises(InputError, match=message):
            parse_limits(raw, ROBOT)
