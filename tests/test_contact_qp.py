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

from wmm.control.com_barrier import CentreOfMassMeasure
from wmm.control.limits import LimitedController, Limits
from wmm.dynamics.contact import contact_history, contact_state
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
                         ({"hold_com": "yes"}, "limits.hold_com must be true or false"),
                         ({"com_margin": math.inf}, "limits.com_margin must be a number ≥ 0"),
                         ({"zmp_margin": -0.1}, "limits.zmp_margin must be a number ≥ 0"),
                         ({"friction": 0.0}, "limits.friction must be a positive number")):
        with pytest.raises(InputError, match=message):
            parse_limits(raw, ROBOT)


class Swing:
    """The arm driven from upright to the tipping posture θ1 = 90°, θ2 = 0 (test_contact) by a
    PD law with gravity compensation, the wheels idle."""

    target = np.array([math.pi / 2, 0.0])

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        tau = robot.reduced_input_inverse @ (terms.S.T @ terms.G)
        tau[2:] += -20.0 * (terms.q[3:] - self.target) - 15.0 * terms.v[2:]
        return tau

    def lyapunov(self, terms: Terms) -> float:
        return 0.0

    def error(self, X: np.ndarray) -> np.ndarray:
        return np.zeros(4)


def _static_margins(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """The centre of mass's margin at each sample: the tip margin at rest (v = v̇ = 0)."""
    zero = np.zeros(4)
    return np.array([contact_state(ROBOT, ROBOT.terms(q, zero), zero, 0.6).tip_margin
                     for q in arrays["q"]])


def test_centre_of_mass_measure_is_h_and_its_derivatives() -> None:
    """h = the static margin − com_margin (1e-12 m); ḣ = (∂h/∂q·S) v and ḧ = (∂h/∂q·S) v̇ +
    drift against central differences of h along the motion q̇ = S(q)(v + t v̇), ε = 1e-3 s,
    integrated by DOP853 at rtol 1e-13 (tolerance 1e-6: the O(ε²) truncation, h ~ 0.1 m)."""
    from scipy.integrate import solve_ivp

    measure = CentreOfMassMeasure(ROBOT, 0.01)
    rng = np.random.default_rng(2)
    for _ in range(5):
        q0, v0, a = (ROBOT.random_configuration(rng), rng.uniform(-1, 1, 4),
                     rng.uniform(-1, 1, 4))
        h, dh, drift, rate = measure(ROBOT, ROBOT.terms(q0, v0))
        margin = contact_state(ROBOT, ROBOT.terms(q0, np.zeros(4)), np.zeros(4), 0.6).tip_margin
        assert abs(h.min() - (margin - 0.01)) <= 1e-12 and not rate.any()

        def h_at(t: float, q0=q0, v0=v0, a=a) -> np.ndarray:
            q = solve_ivp(lambda s, y: ROBOT.null_space(y) @ (v0 + s * a), (0.0, t), q0,
                          method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
            return measure(ROBOT, ROBOT.terms(q, v0 + t * a))[0]

        eps = 1e-3
        before, after = h_at(-eps), h_at(eps)
        assert np.abs((after - before) / (2 * eps) - dh @ v0).max() <= 1e-6
        assert np.abs((after - 2 * h + before) / eps ** 2 - (dh @ a + drift)).max() <= 1e-6


def test_centre_of_mass_barrier_stops_the_arm_before_it_tips() -> None:
    options = SimulationOptions(t_final=6.0, sample_dt=0.02)
    plain = simulate(ROBOT, Swing(), UPRIGHT, options=options).arrays  # type: ignore[arg-type]
    assert _static_margins(plain)[-1] < -0.04  # it ends tipped over
    limited = LimitedController(Swing(), ROBOT, _limits(hold_com=True, com_margin=0.02))
    held = simulate(ROBOT, limited, UPRIGHT, options=options).arrays
    margins = _static_margins(held)
    # the barrier lets h = margin − 0.02 decay towards 0, never below (CBF), from 7.5 cm
    assert margins.min() >= 0.02 - 1e-9 and margins[-1] < 0.025
    assert limited.statistics.slack_evaluations == 0 and limited.statistics.solves > 0
