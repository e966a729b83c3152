"""The planner on an omnidirectional base (wmm.planning.base_motion's holonomic motion,
wmm.control.holonomic_tracking): steps and timing against hand computations, the timed
reference within every rate limit, the plan clear by the margin and reproducible, and the
planned run of robots/scenarios/omni_ur5_plan.toml arriving within every limit.

Truth from outside the code under test: closed-form rotations and a trapezoid-free (triangular)
velocity profile computed by hand; clearances from a separately built ObstacleDistances (coal);
the limits from the scenario's [limits] (wmm.scenario.limits); the task map X(q) of the Robot.
Tolerances are stated per test.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.control.holonomic_tracking import HolonomicTrackingController
from wmm.control.limits import violations
from wmm.files.data import robots_dir
from wmm.planning.goal import goal_configuration
from wmm.planning.reference import acceleration_bounds, reduced_steps, time_parameterize
from wmm.planning.roadmap import plan_path
from wmm.planning.shortcut import Rates
from wmm.scenario.scenario import load_scenario
from wmm.simulation import simulate
from wmm.world.proximity import ObstacleDistances

ROBOT = wmm.Robot.from_config("omni_ur5")
SCENARIO = load_scenario(robots_dir() / "scenarios" / "omni_ur5_plan.toml", ROBOT)
LIMITS = SCENARIO.limits
assert LIMITS is not None
F, A_FRACTION = SCENARIO.planner.speed_fraction, SCENARIO.planner.accel_fraction


def _posture() -> np.ndarray:
    q = np.zeros(ROBOT.nq)
    q[list(ROBOT.arm_indices)] = [0.0, -1.2, 1.0, -1.57, -1.57, 0.0]
    return q


def test_a_mounted_arm_is_no_obstacle_to_its_base() -> None:
    """pin.appendModel ([[mount]]) pairs the base's and the arm's collision bodies; the distances
    to obstacles must not keep those pairs (the arm's base sits on the deck: every configuration
    would be in collision): one pair per body and obstacle, clear far from the box."""
    distances = ObstacleDistances(ROBOT, SCENARIO.world)
    bodies = ROBOT.collision_model.ngeoms + 1  # and the end-effector ball
    q = SCENARIO.start_configuration(ROBOT)
    assert len(distances.distances(q, 0.0)) == bodies == len(distances.pairs)
    assert distances.clear(q, 0.0, 0.5) and distances.clearance(q, 0.0) > 0.5


def test_holonomic_steps_are_the_body_frame_displacement() -> None:
    """Δσ_k = [R(φ̄)ᵀΔp, Δφ, Δθ] by hand: heading π/2 − 0.1 → π/2 + 0.1 (φ̄ = π/2), Δp =
    (0.03, 0.04) m gives the body step (0.04, −0.03) m; then a pure turn and a pure arm step
    (1e-15)."""
    q = np.tile(_posture(), (4, 1))
    q[:, 2] = [math.pi / 2 - 0.1, math.pi / 2 + 0.1, math.pi / 2 + 0.3, math.pi / 2 + 0.3]
    q[1:, 0], q[1:, 1] = 0.03, 0.04
    arm = list(ROBOT.arm_indices)
    q[3, arm[1]] += 0.05
    steps = reduced_steps(ROBOT, q)
    expected = np.zeros((3, ROBOT.n_reduced))
    expected[0, :3] = [0.04, -0.03, 0.2]
    expected[1, 2] = 0.2
    expected[2, 3 + 1] = 0.05
    np.testing.assert_allclose(steps, expected, atol=1e-15)


def test_holonomic_timing_against_a_hand_computation() -> None:
    """1 m straight along world −x at heading π/2 is 1 m of body v_y. Within
    V_y = 0.5 m/s and the speed barrier's pace a_y = α (1 − f) V_y = 2 · 0.2 · 0.5 = 0.2 m/s²
    (the torque bound allows 0.7), half of it for the path parameter: a' = 0.1 m/s². f V_y =
    0.4 m/s is not reached (that takes 0.8 m > 0.5 m), so the profile is a triangle:
    T = 2 √(L / a') = 2 √10 s, peak √(a' L) = √0.1 m/s at the middle (knots every 1 cm: the
    switch falls on a knot, so the discrete pass is exact; 1e-9)."""
    q = np.tile(_posture(), (101, 1))
    q[:, 2] = math.pi / 2
    q[:, 0] = np.linspace(0.0, -1.0, 101)
    alpha = LIMITS.alpha_speed
    assert alpha == 2.0 and LIMITS.speed[1] == 0.5
    torque_bound = A_FRACTION * acceleration_bounds(ROBOT, q[0], LIMITS.torque)[1]
    assert torque_bound > alpha * (1 - F) * 0.5  # the pace binds
    reference = time_parameterize(ROBOT, q, LIMITS.speed, LIMITS.torque, F, A_FRACTION,
                                  speed_alpha=alpha)
    assert reference.duration == pytest.approx(2 * math.sqrt(10.0), rel=1e-9)
    _, v, vdot = reference.at(math.sqrt(10.0) - 1e-9)
    expected = np.zeros(ROBOT.n_reduced)
    expected[1] = math.sqrt(0.1)
    np.testing.assert_allclose(v, expected, atol=1e-9)
    assert vdot[1] == pytest.approx(0.1, rel=1e-9)
    unpaced = time_parameterize(ROBOT, q, LIMITS.speed, LIMITS.torque, F, A_FRACTION)
    assert unpaced.duration < 0.6 * reference.duration  # the torque bound alone: 3.4 s


def test_the_holonomic_law_gives_the_pd_acceleration_in_q() -> None:
    """Off its reference (0.05 m, −0.03 m, 0.1 rad and 0.05 rad on a joint, a random v) the
    torque gives, by Pinocchio's forward dynamics on the full model (pin.aba, m = 0),
    q̈ = q̈_ref + K_D (q̇_ref − q̇) + K_P (q_ref − q), with q̇_ref, q̈_ref by central differences
    of the reference's q_ref(t) inside a segment (step 1e-5 s; 1e-6 relative); and the heading
    error is wrapped (the same state 2π on gives the same torque, 1e-9)."""
    q = np.tile(_posture(), (41, 1))
    q[:, 0], q[:, 1] = np.linspace(0.0, 0.3, 41), np.linspace(0.0, 0.2, 41)
    q[:, 2] = np.linspace(0.0, 0.4, 41)
    reference = time_parameterize(ROBOT, q, LIMITS.speed, LIMITS.torque, F, A_FRACTION,
                                  speed_alpha=LIMITS.alpha_speed)
    tracking = HolonomicTrackingController(ROBOT, reference, SCENARIO.apf())
    t = 0.5 * (reference.t[12] + reference.t[13])  # inside a segment: q_ref(t) is smooth
    state = reference.at(t)[0] + np.r_[0.05, -0.03, 0.1, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0]
    v = np.random.default_rng(3).uniform(-0.2, 0.2, ROBOT.n_reduced)
    terms = ROBOT.terms(state, v)
    terms.t = t
    tau = tracking.torque(ROBOT, terms)
    qddot = pin.aba(ROBOT.model, ROBOT.model.createData(), state, terms.qdot,
                    ROBOT.input_matrix(state) @ tau)
    h = 1e-5
    ahead, here, behind = (reference.at(t + d)[0] for d in (h, 0.0, -h))
    qdot_ref, qddot_ref = (ahead - behind) / (2 * h), (ahead - 2 * here + behind) / h ** 2
    g = tracking.gains
    expected = qddot_ref + g.K_D * (qdot_ref - terms.qdot) + g.K_P * (here - state)
    np.testing.assert_allclose(qddot, expected, rtol=1e-6, atol=1e-6)
    turned = state.copy()
    turned[2] += 2 * math.pi
    again = ROBOT.terms(turned, v)
    again.t = t
    np.testing.assert_allclose(tracking.torque(ROBOT, again), tau, atol=1e-9)


def test_rates_follow_the_reduced_steps() -> None:
    rates = Rates(0.4, 0.6, np.array([1.0, 2.0]), 0.1, lateral=0.3)
    np.testing.assert_array_equal(rates.axes(), [0.4, 0.3, 0.6, 1.0, 2.0])
    np.testing.assert_array_equal(Rates(0.4, 0.6, np.array([1.0]), 0.1).axes(), [0.4, 0.6, 1.0])


@pytest.fixture(scope="module")
def planned():
    """The scenario's controller (goal, plan, timed reference) and its run."""
    controller = SCENARIO.controller(ROBOT)
    truth = ObstacleDistances(ROBOT, SCENARIO.world)
    result = simulate(ROBOT, controller, SCENARIO.start_configuration(ROBOT),
                      options=SCENARIO.options, recorders={"truth": lambda robot, terms, tau, t:
                                                           truth.clearance(terms.q, t)})
    return controller, result


def test_the_timed_reference_is_within_every_rate_limit(planned) -> None:
    """Sampled every 10 ms and around every knot: |v_i| ≤ f c_i (body twist V_x, V_y, W and the
    joint rates) and |v̇_i| ≤ a_i = min(accel_fraction · torque bound, α (1 − f) c_i), 1e-9
    relative; at rest at both ends; and the body steps rotated by their mid heading give the
    path's world displacement back (1e-12 m)."""
    reference = controller_reference(planned[0])
    knots = reference.t[1:-1]
    times = np.sort(np.r_[np.arange(0.0, reference.duration, 0.01), knots - 1e-9, knots + 1e-9])
    v = np.array([reference.at(t)[1] for t in times])
    vdot = np.array([reference.at(t)[2] for t in times])
    assert np.all(np.abs(v) <= F * LIMITS.speed * (1 + 1e-9))
    accel = np.minimum(A_FRACTION * np.minimum(
        acceleration_bounds(ROBOT, reference.q[0], LIMITS.torque),
        acceleration_bounds(ROBOT, reference.q[-1], LIMITS.torque)),
        LIMITS.alpha_speed * (1 - F) * LIMITS.speed)
    assert np.all(np.abs(vdot) <= accel * (1 + 1e-9))
    assert not reference.at(0.0)[1].any() and not reference.at(reference.duration)[1].any()
    q, steps = reference.q, reference.steps
    heading = (q[1:, 2] + q[:-1, 2]) / 2
    world = np.stack([np.cos(heading) * steps[:, 0] - np.sin(heading) * steps[:, 1],
                      np.sin(heading) * steps[:, 0] + np.cos(heading) * steps[:, 1]], axis=1)
    np.testing.assert_allclose(world, np.diff(q[:, :2], axis=0), atol=1e-12)


def controller_reference(controller):
    tracking = controller.nominal
    assert isinstance(tracking, HolonomicTrackingController)
    return tracking.reference


def test_the_plan_goes_round_the_box_clear_by_the_margin(planned) -> None:
    """Every state of the dense plan clears the box by the margin (OMPL checked its straight
    segments at 1 cm; a separate ObstacleDistances, to 2 mm); it starts at q0, ends at the goal
    configuration (which reaches X_d, 1e-9) and passes beside the box (|y| > 0.6 m there)."""
    controller = planned[0]
    reference = controller_reference(controller)
    truth = ObstacleDistances(ROBOT, SCENARIO.world)
    margin = SCENARIO.planner.margin
    assert min(truth.clearance(q, 0.0) for q in reference.q) >= margin - 2e-3
    np.testing.assert_allclose(reference.q[0], SCENARIO.start_configuration(ROBOT), atol=1e-9)
    goal = np.array(controller.nominal.plan["goal_configuration"])
    np.testing.assert_allclose(reference.q[-1], goal, atol=1e-9)
    np.testing.assert_allclose(ROBOT.task(goal), SCENARIO.goal_X, atol=1e-9)
    box_x = SCENARIO.world.obstacles[0].position(0.0)[0]
    beside = np.abs(reference.q[:, 0] - box_x) < 0.1
    assert beside.any() and np.abs(reference.q[beside, 1]).min() > 0.6


def test_the_same_seed_gives_the_same_plan() -> None:
    """Two plans with the same input (another plan between them) are equal bit for bit."""
    q0 = SCENARIO.start_configuration(ROBOT)
    world = SCENARIO.world
    goal = goal_configuration(ROBOT, world, SCENARIO.goal_X, q0, 0.1)
    speed = F * LIMITS.speed
    rates = Rates(speed[0], speed[2], speed[3:], 0.1, lateral=float(speed[1]))
    args = (ROBOT, world, q0, goal.q, 0.1, 2.0)
    first = plan_path(*args, rates=rates, trees=2)
    plan_path(*args, rates=rates, trees=1, seed=5)
    second = plan_path(*args, rates=rates, trees=2)
    assert first.q.tobytes() == second.q.tobytes() and first.legs is None


def test_the_planned_run_arrives_within_every_limit(planned) -> None:
    """At every RK4 step (10 ms): the clearance (a separate ObstacleDistances) ≥ the distance
    barriers' margin, every torque, body-twist speed, joint rate and range within the
    scenario's limits (excess ≤ 1e-6), no QP slack; the end effector within 1 cm of X_d."""
    controller, result = planned
    a = result.arrays
    assert result.extremes["truth"].min() >= LIMITS.distance_margin
    excess = violations(ROBOT, LIMITS, result.extremes)
    assert max(excess.values()) <= 1e-6, excess
    assert controller.statistics.slack_evaluations == 0
    assert np.linalg.norm(a["X"][-1, :3] - SCENARIO.goal_X[:3]) <= 0.01
    assert controller.nominal.handed_over is not None
