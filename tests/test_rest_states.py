"""Appendix B: the rest states of the closed loop (19) away from the goal (docs/errata.md).

At v = 0 the loop reads SᵀMS v̇ = Jᵀ K e, so a configuration is a rest state iff Jᵀ K e = 0.
The families below are built from the closed forms derived in docs/errata.md, not from wmm;
wmm's controller and reduced dynamics then give the acceleration there.

Tolerances: |v̇| ≤ 1e-10 at a rest state (round-off of O(10) torques is ~1e-14); the error
formula to 1e-12 m; finite differences of the goal circle to 1e-8 (first, h = 1e-5) and 1e-4
(second); simulated states as stated per test (DOP853, rtol 1e-9).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import wmm
from wmm.control.apf import APFController
from wmm.control.limits import violations
from wmm.dynamics.reduced import reduced_acceleration
from wmm.output.results import time_to_goal
from wmm.scenario.limits import parse_limits
from wmm.scenario.scenario import parse_scenario
from wmm.simulation.simulate import SimulationOptions, simulate

GOAL = np.array([3.0, 3.463, 3.0, math.radians(30)])  # the paper's X_d
KD = [2.0, 2.0, 2.0, 1.0]
THETA2_GOAL = math.asin(0.5)  # (z_d − l1) / l2 = 1 / 2
ERRATA_MD = Path(__file__).resolve().parents[1] / "docs" / "errata.md"


def _lateral(phi: float) -> np.ndarray:
    return np.array([-math.sin(phi), math.cos(phi)])


def singular_rest_state(robot: wmm.Robot, theta2: float, sigma: int,
                        gains: np.ndarray) -> np.ndarray:
    """The rest state at θ1 = σ·90° with this θ2: K e = β w, w = (e_l, σ tan θ2, −d)."""
    P = robot.params
    kx, ky, kz, kphi = gains
    beta = sigma * kz * (GOAL[2] - P["l1"] - P["l2"] * math.sin(theta2)) / math.tan(theta2)
    phi = GOAL[3] + beta * P["d"] / kphi
    e_l = _lateral(phi)
    tip = GOAL[:2] - beta * e_l / np.array([kx, ky])
    base = tip - sigma * P["l2"] * math.cos(theta2) * e_l
    return np.array([base[0], base[1], phi, sigma * math.pi / 2, theta2])


def _acceleration_at_rest(robot: wmm.Robot, controller: APFController,
                          q: np.ndarray) -> np.ndarray:
    terms = robot.terms(q, np.zeros(robot.n_reduced))
    return reduced_acceleration(robot, terms, controller.torque(robot, terms))


@pytest.mark.parametrize("gains", [(1.0, 1.0, 1.0, 1.0), (2.0, 2.0, 2.0, 2.0),
                                   (1.0, 2.0, 0.5, 3.0)])
@pytest.mark.parametrize("sigma", [1, -1])
def test_singular_family_is_at_rest_off_the_goal(robot: wmm.Robot, gains, sigma: int) -> None:
    """At θ1 = ±90° every θ2 (sin θ2 cos θ2 ≠ 0) gives a rest state, pulled along link 2."""
    controller = APFController.create(GOAL, np.array(gains), KD)
    P = robot.params
    for degrees in (5, 10, 19.07, 26.7, 29, 31, 34.2, 45, 60, 85, -30, -60):
        theta2 = math.radians(degrees)
        q = singular_rest_state(robot, theta2, sigma, np.array(gains))
        assert np.abs(_acceleration_at_rest(robot, controller, q)).max() <= 1e-10
        e = controller.error(robot.task(q))
        assert np.linalg.norm(e) > 0.01
        link2 = robot.task(q)[:3] - np.array([q[0], q[1], P["l1"]])
        pull = np.array(gains[:3]) * e[:3]
        assert np.linalg.norm(np.cross(link2, pull)) <= 1e-10  # the attraction is along link 2
        if gains[0] == gains[1] == gains[2]:  # so the goal is on link 2's line, at this distance
            distance = abs((GOAL[2] - P["l1"]) / math.sin(theta2) - P["l2"])
            assert np.linalg.norm(e[:3]) == pytest.approx(distance, abs=1e-12)


def test_singular_family_spans_every_error_size(robot: wmm.Robot) -> None:
    """|e| = |1/sin θ2 − 2| m for the paper's goal: 0 at θ2 = 30°, values quoted in the errata."""
    gains = np.ones(4)
    error = {}
    for degrees in (26.7, 19.07, 89.9, 1.0):
        q = singular_rest_state(robot, math.radians(degrees), 1, gains)
        error[degrees] = float(np.linalg.norm(GOAL[:3] - robot.task(q)[:3]))
    assert error[26.7] == pytest.approx(0.226, abs=1e-3)
    assert error[19.07] == pytest.approx(1.061, abs=1e-3)
    assert error[89.9] == pytest.approx(1.0, abs=1e-5)
    assert error[1.0] > 50
    q = singular_rest_state(robot, THETA2_GOAL + 1e-9, 1, gains)
    assert np.linalg.norm(GOAL - robot.task(q)) < 1e-8  # the family meets the goal circle


@pytest.mark.parametrize("theta1", [0.3, 2.0, -1.2])
@pytest.mark.parametrize("theta2", [math.pi / 2, -math.pi / 2])
def test_vertical_arm_above_or_below_the_goal_is_at_rest(robot: wmm.Robot, theta1: float,
                                                         theta2: float) -> None:
    """cos θ2 = 0: A straight above (below) the goal, φ = φ_d, any θ1; error |z_d − l1 ∓ l2|."""
    controller = APFController.create(GOAL, [1.0, 2.0, 0.5, 3.0], KD)
    q = np.array([GOAL[0], GOAL[1], GOAL[3], theta1, theta2])
    assert np.abs(_acceleration_at_rest(robot, controller, q)).max() <= 1e-10
    expected = abs(GOAL[2] - robot.params["l1"] - robot.params["l2"] * math.sin(theta2))
    assert np.linalg.norm(controller.error(robot.task(q))) == pytest.approx(expected, abs=1e-12)


def test_vertical_arm_along_the_heading_has_one_more_family(robot: wmm.Robot) -> None:
    """cos θ2 = 0 and θ1 = 0: also K e = α (e_l, 0, −d) + γ ẑ is at rest."""
    gains = np.array([1.0, 2.0, 0.5, 3.0])
    controller = APFController.create(GOAL, gains, KD)
    alpha, d = 0.4, robot.params["d"]
    phi = GOAL[3] + d * alpha / gains[3]
    base = GOAL[:2] - alpha * _lateral(phi) / gains[:2]
    q = np.array([base[0], base[1], phi, 0.0, math.pi / 2])
    assert np.abs(_acceleration_at_rest(robot, controller, q)).max() <= 1e-10
    assert np.linalg.norm(controller.error(robot.task(q))[:2]) > 0.1


def test_old_example_is_not_an_invariant_motion(robot: wmm.Robot) -> None:
    """θ1 = 90°, base forward at l2 c2 θ̇1, arm turning back: Ẋ = 0 only for an instant.

    w = (e_l, tan θ2, −d) spans the null space of Jᵀ, so wᵀẌ = wᵀJ̇v for every torque, and
    J̇v is A's centripetal acceleration −l2 c2 θ̇1² e_l: wᵀẌ = −l2 c2 θ̇1² ≠ 0.
    """
    P = robot.params
    q = np.array([0.3, -0.2, 0.4, math.pi / 2, 0.5])
    v = np.array([P["l2"] * math.cos(q[4]), 0.0, 1.0, 0.0])
    J = robot.task_jacobian(q)
    w = np.append(_lateral(q[2]), [math.tan(q[4]), -P["d"]])
    assert np.abs(J @ v).max() <= 1e-12 and np.abs(w @ J).max() <= 1e-12
    terms = robot.terms(q, v)
    rng = np.random.default_rng(7)
    for tau in rng.normal(scale=20.0, size=(5, 4)):
        Xddot = J @ reduced_acceleration(robot, terms, tau) + robot.task_drift(q, v)
        assert w @ Xddot == pytest.approx(-P["l2"] * math.cos(q[4]), abs=1e-10)


def test_vertical_arm_spins_with_constant_task(robot: wmm.Robot) -> None:
    """The invariant motion with Ẋ ≡ 0 and v ≠ 0: arm vertical above the goal, link 1 spinning.

    Over 20 s: X within 1e-6 m, θ̇1 within 1e-6 rad/s, V within 1e-9 J. With joint damping 1,
    99 % of the spin's kinetic energy is gone after 20 s.
    """
    controller = APFController.create(GOAL, np.ones(4), KD)
    q = np.array([GOAL[0], GOAL[1], GOAL[3], 0.7, math.pi / 2])
    v = np.array([0.0, 0.0, 1.0, 0.0])
    a = simulate(robot, controller, q, v, SimulationOptions(t_final=20.0)).arrays
    assert np.abs(a["X"] - a["X"][0]).max() < 1e-6
    assert np.abs(a["v"][:, 2] - 1.0).max() < 1e-6 and np.abs(a["v"][:, [0, 1, 3]]).max() < 1e-6
    assert np.ptp(a["V"]) < 1e-9
    damped = APFController.create(GOAL, np.ones(4), KD, joint_damping=np.ones(4))
    a = simulate(robot, damped, q, v, SimulationOptions(t_final=20.0)).arrays
    spin_energy = 0.5 * v @ robot.terms(q, v).reduced_mass @ v
    assert a["V"][-1] < a["V"][0] - 0.99 * spin_energy


def test_goal_circle_is_admissible_only_at_the_singular_goal(robot: wmm.Robot) -> None:
    """The hypotheses of the errata's item 4 at q* (θ1 = 90° on the goal circle q_G(θ1)).

    A t = −ρ_d cos θ1 (t = dq_G/dθ1): zero at q* only; A q_G'' = ρ_d sin θ1 ≠ 0; and the
    rest-state map F = −Jᵀ K e has rank 3 at q*, 4 at a regular goal configuration.
    """
    rho = robot.params["l2"] * math.cos(THETA2_GOAL)
    controller = APFController.create(GOAL, [1.0, 2.0, 0.5, 3.0], KD)

    def circle(theta1: float) -> np.ndarray:
        return robot.inverse_task(GOAL, {"theta1": theta1})

    def rest_map(q: np.ndarray) -> np.ndarray:
        return robot.task_jacobian(q).T @ controller.K @ controller.error(robot.task(q))

    h = 1e-5
    for theta1, rank in ((math.pi / 2, 3), (math.radians(60), 4)):
        A = robot.constraint_matrix(circle(theta1))[0]
        tangent = (circle(theta1 + h) - circle(theta1 - h)) / (2 * h)
        curvature = (circle(theta1 + 1e-3) - 2 * circle(theta1) + circle(theta1 - 1e-3)) / 1e-6
        assert A @ tangent == pytest.approx(-rho * math.cos(theta1), abs=1e-8)
        assert A @ curvature == pytest.approx(rho * math.sin(theta1), abs=1e-4)
        q = circle(theta1)
        DF = np.column_stack([(rest_map(q + h * dq) - rest_map(q - h * dq)) / (2 * h)
                              for dq in np.eye(5)])
        singular_values = np.linalg.svd(DF, compute_uv=False)
        assert singular_values[rank - 1] > 1e-2 and (rank == 4 or singular_values[3] < 1e-8)


def test_attracting_member_catches_a_nearby_start(robot: wmm.Robot) -> None:
    """1 mm off the rest state at θ2 = 20° (goal beyond the tip), at rest: it stays, 0.93 m off.

    300 s with joint damping 1: θ1 within 0.01° of 90°, |v| < 1e-5, error = |1/sin θ2 − 2|.
    """
    controller = APFController.create(GOAL, np.ones(4), KD, joint_damping=np.ones(4))
    q = singular_rest_state(robot, math.radians(20), 1, np.ones(4))
    q += 1e-3 * np.array([1.0, -1.0, 1.0, 1.0, -1.0])
    a = simulate(robot, controller, q, options=SimulationOptions(t_final=300.0)).arrays
    final = a["q"][-1]
    assert abs(math.degrees(final[3]) - 90.0) < 0.01 and np.abs(a["v"][-1]).max() < 1e-5
    error = np.linalg.norm(GOAL[:3] - a["X"][-1, :3])
    assert error == pytest.approx(abs(1 / math.sin(final[4]) - 2), abs=1e-6)
    assert error > 0.9


def test_k2_run_swings_past_the_family_and_joint_damping_ends_it(robot: wmm.Robot) -> None:
    """K = 2·I on the paper's scenario: each crossing of θ1 = 90° between 80 s and 480 s is
    0.19–0.22 m from the goal, within 5 % of the family's error at that θ2, and the goal is
    not held within 700 s; controller.joint_damping = 2 holds it from before 300 s, V
    non-increasing to 1e-9 V(0)."""
    scenario = parse_scenario({"controller": {"K": [2.0] * 4}}, robot)
    q0 = scenario.start_configuration(robot)
    a = simulate(robot, scenario.apf(), q0, options=scenario.options).arrays
    assert time_to_goal(a["t"], a["X"], scenario.goal_X, 0.01) is None
    theta1, theta2 = a["q"][:, 3], a["q"][:, 4]
    error = np.linalg.norm(a["X"][:, :3] - scenario.goal_X[:3], axis=1)
    crossings = [i for i in np.flatnonzero(np.diff(np.sign(theta1 - math.pi / 2)))
                 if 80 < a["t"][i] < 480]
    assert len(crossings) >= 6
    for i in crossings:
        assert 0.19 < error[i] < 0.22
        assert error[i] == pytest.approx(abs(1 / math.sin(theta2[i]) - 2), rel=0.05)
    damped = parse_scenario({"controller": {"K": [2.0] * 4, "joint_damping": 2.0}}, robot)
    a = simulate(robot, damped.apf(), q0, options=damped.options).arrays
    reached = time_to_goal(a["t"], a["X"], damped.goal_X, 0.01)
    assert reached is not None and reached < 300
    assert np.diff(a["V"]).max() <= 1e-9 * a["V"][0]


def test_errata_cite_these_tests() -> None:
    text = ERRATA_MD.read_text()
    for name, item in globals().items():
        if name.startswith("test_") and callable(item) and name != "test_errata_cite_these_tests":
            assert name in text, name


def test_a_planned_k2_run_chooses_theta1_and_does_not_linger(robot: wmm.Robot) -> None:
    """The rest states of item 2a need θ1 = ±90°; `[planner] method = "plan"` chooses the goal
    configuration (wmm.planning.goal: well conditioned, σ_min(J) ≥ half the best candidate's)
    and tracks it. With K = 2·I — whose APF run lingers near θ1 = 90° from 80 s to 480 s and
    never holds 1 cm (the test above) — it holds 1 cm of the goal within 60 s, θ1 staying
    within 60° of 0 all along, every default limit held at every step."""
    scenario = parse_scenario({"controller": {"K": [2.0] * 4}, "planner": {"method": "plan"},
                               "simulation": {"t_final": 60.0}}, robot)
    result = simulate(robot, scenario.controller(robot), scenario.start_configuration(robot),
                      options=scenario.options)
    a = result.arrays
    reached = time_to_goal(a["t"], a["X"], scenario.goal_X, 0.01)
    assert reached is not None and reached < 60.0
    assert np.abs(result.extremes["q"][:, 3]).max() < math.radians(60.0)
    excess = violations(robot, parse_limits({}, robot), result.extremes)
    assert max(excess.values()) <= 1e-6, excess
