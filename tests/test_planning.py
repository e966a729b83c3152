"""Motion planning (wmm.planning, wmm.control.tracking): goal configurations, OMPL plans, the
timed reference, and planned runs that keep their clearance and limits at every step.

Truth from outside the planner: clearances from a separately built ObstacleDistances (coal),
the task map X(q) of the Robot, the rolling constraint checked on the path's own geometry, the
limits from the [limits] defaults (wmm.scenario.limits). Tolerances are stated per test.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.cli import main
from wmm.control.limits import violations
from wmm.errors import InputError
from wmm.planning.goal import goal_configuration
from wmm.planning.reference import acceleration_bounds, reduced_steps, time_parameterize
from wmm.planning.roadmap import NoPath, plan_path
from wmm.planning.shortcut import Rates
from wmm.scenario.limits import parse_limits
from wmm.scenario.scenario import parse_scenario
from wmm.simulation import simulate
from wmm.world.obstacles import parse_world
from wmm.world.proximity import ObstacleDistances

ROBOT = wmm.load_paper_robot()
START = {"X": [1.0, 0.0, 3.732, 0.0], "fixed": {"theta1": 0.0}}
WALL = [{"shape": "box", "size": [0.3, 3.0, 4.5], "position": [3.0, 0.0, 2.0]}]
MARGIN = 0.15


def _scenario(goal: list[float], obstacles: list[dict], **planner: float | str) -> dict:
    return {"start": START, "goal": {"X": goal}, "obstacles": obstacles,
            "controller": {"K": [20.0, 20.0, 20.0, 2.0], "KD": [80.0, 80.0, 40.0, 5.0]},
            "simulation": {"t_final": 80.0, "method": "rk4", "rk4_step": 0.01,
                           "sample_dt": 0.01, "goal_tolerance": 0.02},
            "planner": {"method": "plan", "margin": MARGIN, **planner}}


@pytest.fixture(scope="module")
def wall() -> tuple:
    scenario = parse_scenario(_scenario([6.0, 0.0, 3.0, 0.0], WALL), ROBOT)
    q0 = scenario.start_configuration(ROBOT)
    goal = goal_configuration(ROBOT, scenario.world, scenario.goal_X, q0, MARGIN)
    plan = plan_path(ROBOT, scenario.world, q0, goal.q, MARGIN, time_limit=5.0)
    return scenario, q0, goal, plan


def test_the_goal_configuration_reaches_X_d_within_limits_and_clear(wall) -> None:
    scenario, _, goal, _ = wall
    np.testing.assert_allclose(ROBOT.task(goal.q), scenario.goal_X, atol=1e-9)
    lower, upper = ROBOT.model.lowerPositionLimit, ROBOT.model.upperPositionLimit
    assert np.all((lower <= goal.q) & (goal.q <= upper))
    clearance = ObstacleDistances(ROBOT, scenario.world).clearance(goal.q, 0.0)
    assert clearance >= MARGIN and clearance == pytest.approx(goal.clearance, abs=1e-12)
    assert goal.q[0] > 3.15  # the base stands behind the wall, on the goal's side


def test_a_goal_no_configuration_can_clear_is_one_line_before_any_run(tmp_path, capsys) -> None:
    """A goal 3 cm from a shelf face: the end-effector ball (6 cm) cannot clear it by 15 cm."""
    shelf = [{"shape": "box", "size": [1.0, 1.0, 4.0], "position": [6.53, 0.0, 1.75]}]
    path = tmp_path / "shelf.toml"
    raw = _scenario([6.0, 0.0, 3.0, 0.0], shelf)
    path.write_text(_toml(raw))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wmm: error: goal X = [6.0, 0.0, 3.0]") and "\n" not in err
    assert "no goal configuration clears the obstacles by 0.15 m" in err
    assert not (tmp_path / "out").exists()


def test_the_plan_is_collision_free_and_drivable(wall) -> None:
    """Every state of the dense path clears the wall by the margin (OMPL checked the motions at
    1 cm; the interpolated states are checked here again, to 2 mm), and the axle midpoint P
    moves along its heading: its lateral step is second order in the step (≤ 1e-4 m)."""
    scenario, q0, goal, plan = wall
    np.testing.assert_allclose(plan.q[0], q0, atol=1e-9)
    np.testing.assert_allclose(plan.q[-1][[0, 1, 3, 4]], goal.q[[0, 1, 3, 4]], atol=1e-9)
    assert math.remainder(plan.q[-1][2] - goal.q[2], 2 * math.pi) == pytest.approx(0, abs=1e-9)
    distances = ObstacleDistances(ROBOT, scenario.world)
    assert min(distances.clearance(q, 0.0) for q in plan.q) >= MARGIN - 2e-3
    ox, oy = ROBOT.axle.offset
    c, s = np.cos(plan.q[:, 2]), np.sin(plan.q[:, 2])
    p = np.stack([plan.q[:, 0] + c * ox - s * oy, plan.q[:, 1] + s * ox + c * oy], axis=1)
    mid = (plan.q[1:, 2] + plan.q[:-1, 2]) / 2
    lateral = -np.diff(p[:, 0]) * np.sin(mid) + np.diff(p[:, 1]) * np.cos(mid)
    assert np.abs(lateral).max() <= 1e-4


LIMITS = parse_limits({}, ROBOT)
RATES = Rates(0.8 * LIMITS.speed[0], 0.8 * LIMITS.speed[1], 0.8 * LIMITS.speed[2:],
              0.3 * float(acceleration_bounds(ROBOT, pin.neutral(ROBOT.model), LIMITS.torque)[0]))


def _axle_points(q: np.ndarray) -> np.ndarray:
    ox, oy = ROBOT.axle.offset
    c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
    return np.stack([q[:, 0] + c * ox - s * oy, q[:, 1] + s * ox + c * oy], axis=1)


def test_turn_drive_turn_legs_are_drivable_clear_and_faster(wall) -> None:
    """The shortcut plan (wmm.planning.shortcut) is made only of turns in place (P fixed to
    1e-12 m) and straight drives along the heading (φ fixed to 1e-12 rad, P's lateral step
    ≤ 1e-12 m); it clears the wall by the margin (to 2 mm, a separate ObstacleDistances); it
    ends where the Reeds–Shepp plan ends; and its timed reference is shorter."""
    scenario, q0, goal, winding = wall
    plan = plan_path(ROBOT, scenario.world, q0, goal.q, MARGIN, time_limit=5.0, rates=RATES)
    np.testing.assert_allclose(plan.q[0], q0, atol=1e-9)
    np.testing.assert_allclose(plan.q[-1][[0, 1, 3, 4]], goal.q[[0, 1, 3, 4]], atol=1e-9)
    assert math.remainder(plan.q[-1][2] - goal.q[2], 2 * math.pi) == pytest.approx(0, abs=1e-9)
    p = _axle_points(plan.q)
    moved, turned = np.hypot(*np.diff(p, axis=0).T), np.abs(np.diff(plan.q[:, 2]))
    assert np.all((moved <= 1e-12) | (turned <= 1e-12))
    mid = plan.q[1:, 2]
    lateral = -np.diff(p[:, 0]) * np.sin(mid) + np.diff(p[:, 1]) * np.cos(mid)
    assert np.abs(lateral[turned <= 1e-12]).max() <= 1e-12
    distances = ObstacleDistances(ROBOT, scenario.world)
    assert min(distances.clearance(q, 0.0) for q in plan.q) >= MARGIN - 2e-3
    timed = [time_parameterize(ROBOT, path.q, LIMITS.speed, LIMITS.torque).duration
             for path in (plan, winding)]
    assert plan.legs is not None and timed[0] < timed[1]


def test_in_free_space_the_plan_is_one_leg() -> None:
    """No obstacle: every shortcut is valid, and the fastest polyline is one turn–drive–turn."""
    scenario = parse_scenario(_scenario([6.0, 2.0, 3.0, 30.0], []), ROBOT)
    q0 = scenario.start_configuration(ROBOT)
    goal = goal_configuration(ROBOT, scenario.world, scenario.goal_X, q0, MARGIN)
    plan = plan_path(ROBOT, scenario.world, q0, goal.q, MARGIN, time_limit=1.0, rates=RATES)
    assert plan.legs == 1
    p = _axle_points(plan.q)
    np.testing.assert_allclose(p[-1], _axle_points(goal.q[None])[0], atol=1e-9)


DOOR = [{"shape": "box", "size": [0.2, 4.0, 4.5], "position": [3.0, -2.5, 2.0]},
        {"shape": "box", "size": [0.2, 4.0, 4.5], "position": [3.0, 2.5, 2.0]}]
"""A wall across the way with a 1 m door at y = 0; the arm is 2 m long."""


def test_the_stowed_plan_crosses_a_door_with_the_arm_held_compact() -> None:
    """The stowed plan (wmm.planning.roadmap._Search.stowed) through a 1 m door: it starts at
    the start and ends at the goal configuration (1e-9), clears the walls by the margin at
    every state (to 2 mm, a separate ObstacleDistances), keeps the joints fixed (1e-12 rad)
    wherever the base moves, and that stowed posture's bounding boxes reach less than 0.6 m
    from P horizontally (the platform's), the start's more than the 1 m door is wide."""
    from wmm.planning.roadmap import _reach, _Search

    scenario = parse_scenario(_scenario([6.0, 0.0, 3.0, 0.0], DOOR), ROBOT)
    q0 = scenario.start_configuration(ROBOT)
    goal = goal_configuration(ROBOT, scenario.world, scenario.goal_X, q0, MARGIN)
    search = _Search(ROBOT, scenario.world, q0, goal.q, MARGIN, 0.0, 0.2, 0.01, None)
    q = search.stowed(q0, goal.q, 5.0, np.random.default_rng(0))
    assert q is not None
    np.testing.assert_allclose(q[0], q0, atol=1e-9)
    np.testing.assert_allclose(q[-1][[0, 1, 3, 4]], goal.q[[0, 1, 3, 4]], atol=1e-9)
    assert math.remainder(q[-1][2] - goal.q[2], 2 * math.pi) == pytest.approx(0, abs=1e-9)
    distances = ObstacleDistances(ROBOT, scenario.world)
    assert min(distances.clearance(state, 0.0) for state in q) >= MARGIN - 2e-3
    base_moves = np.abs(np.diff(q[:, :3], axis=0)).max(axis=1) > 1e-12
    joints = q[1:][base_moves][:, 3:]
    np.testing.assert_allclose(joints, joints[[0]].repeat(len(joints), 0), atol=1e-12)
    stowed = q[1:][base_moves][0]
    reach = _reach(distances, ROBOT)
    assert reach(stowed) < 0.6 and reach(q0) > 1.0
    assert q[:, 0].min() < 2.5 and q[:, 0].max() > 3.5  # it went through the wall's line


def test_plans_are_reproducible_in_one_process_and_across_processes() -> None:
    """Same input, same plan: twice in this process (after other plans) and in a fresh
    interpreter, the timed plan's configurations are identical (bit for bit)."""
    import subprocess
    import sys

    scenario = parse_scenario(_scenario([6.0, 0.0, 3.0, 0.0], DOOR), ROBOT)
    q0 = scenario.start_configuration(ROBOT)
    goal = goal_configuration(ROBOT, scenario.world, scenario.goal_X, q0, MARGIN)
    args = (ROBOT, scenario.world, q0, goal.q, MARGIN, 5.0)
    first = plan_path(*args, rates=RATES, trees=2)
    plan_path(*args)  # another plan in between, as in a benchmark worker
    second = plan_path(*args, rates=RATES, trees=2)
    assert first.q.tobytes() == second.q.tobytes() and first.trees == 2
    script = f"""
import numpy as np, wmm
from wmm.planning.roadmap import plan_path
from wmm.world.obstacles import parse_world
from wmm.planning.shortcut import Rates
robot = wmm.load_paper_robot()
rates = Rates({RATES.forward!r}, {RATES.turn!r}, np.array({RATES.joints.tolist()!r}),
              {RATES.acceleration!r})
q0, goal = np.array({q0.tolist()!r}), np.array({goal.q.tolist()!r})
plan = plan_path(robot, parse_world({DOOR!r}, "door"), q0, goal, {MARGIN!r}, 5.0,
                 rates=rates, trees=2)
print(plan.q.tobytes().hex())
"""
    fresh = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                           check=True).stdout.split()[-1]
    assert fresh == first.q.tobytes().hex()


def test_an_enclosed_start_has_no_path_and_the_run_says_so(tmp_path, capsys) -> None:
    box = [{"shape": "box", "size": size, "position": position} for size, position in (
        ([0.2, 8.0, 4.5], [-2.5, 0.0, 2.0]), ([0.2, 8.0, 4.5], [2.6, 0.0, 2.0]),
        ([5.3, 0.2, 4.5], [0.05, 3.0, 2.0]), ([5.3, 0.2, 4.5], [0.05, -3.0, 2.0]))]
    raw = _scenario([6.0, 0.0, 3.0, 0.0], box, plan_time=0.5)
    scenario = parse_scenario(raw, ROBOT)
    q0 = scenario.start_configuration(ROBOT)
    goal = goal_configuration(ROBOT, scenario.world, scenario.goal_X, q0, MARGIN)
    with pytest.raises(NoPath, match="no collision-free path"):
        plan_path(ROBOT, scenario.world, q0, goal.q, MARGIN, time_limit=0.5)
    path = tmp_path / "box.toml"
    path.write_text(_toml(raw))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-replay"]) == 1
    assert "no path: no collision-free path" in capsys.readouterr().out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["outcome"] == summary["status"] == "no_path"
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["summary.json"]


def test_the_reference_stays_within_the_limits(wall) -> None:
    """Sampled every 10 ms and at every knot's neighbourhood: |v_i| ≤ f c_i and |v̇_i| ≤ a_i
    (to 1e-9, the profile is exact, reference.py); at rest at both ends; the velocity
    integrates to the path (σ(T) = ΣΔσ, and the trapezoid rule of v_ref at the knots agrees
    with σ(t) to 1e-9)."""
    plan = wall[3]
    limits = parse_limits({}, ROBOT)
    reference = time_parameterize(ROBOT, plan.q, limits.speed, limits.torque, 0.8, 0.3)
    knots = reference.t[1:-1]
    times = np.sort(np.r_[np.arange(0.0, reference.duration, 0.01), knots - 1e-9, knots + 1e-9])
    v = np.array([reference.at(t)[1] for t in times])
    vdot = np.array([reference.at(t)[2] for t in times])
    assert np.all(np.abs(v) <= 0.8 * limits.speed * (1 + 1e-9))
    assert np.abs(v[0]).max() == 0 and np.abs(reference.at(reference.duration)[1]).max() == 0
    accel = 0.3 * np.minimum(acceleration_bounds(ROBOT, plan.q[0], limits.torque),
                             acceleration_bounds(ROBOT, plan.q[-1], limits.torque))
    assert np.all(np.abs(vdot).max(axis=0) <= accel * (1 + 1e-9))
    steps = reduced_steps(ROBOT, plan.q)
    np.testing.assert_allclose(reference.travelled(reference.duration), steps.sum(axis=0),
                               atol=1e-9)
    end = min(reference.duration, 20.0)  # v is linear between knots: the trapezoid is exact
    inner = reference.t[(reference.t > 0) & (reference.t < end)]
    fine = np.sort(np.r_[0.0, inner - 1e-12, inner + 1e-12, end])
    speeds = np.array([reference.at(t)[1] for t in fine])
    integral = np.sum((speeds[1:] + speeds[:-1]) / 2 * np.diff(fine)[:, None], axis=0)
    np.testing.assert_allclose(integral, reference.travelled(end), atol=1e-9)


@pytest.mark.parametrize("paced", [True, False], ids=["paced", "unpaced"])
def test_the_reference_closes_on_obstacles_no_faster_than_the_barriers_allow(paced: bool) -> None:
    """Straight at a wall, stopping 8 cm from it: with the barriers' pace
    (wmm.planning.reference.BarrierPace) every pair closes along every segment at
    −Δρ_k·ṡ ≤ β α₁ (ρ_k − m) (ṡ the segment's larger knot value; ρ from a separately built
    ObstacleDistances; 1e-9 relative);
    without it the reference closes faster than that near the wall (by 1.5×)."""
    from wmm.planning.reference import BarrierPace

    world = parse_world([{"shape": "box", "size": [0.2, 4.0, 4.5], "position": [3.0, 0.0, 2.0]}],
                        "wall")
    path = np.zeros((301, ROBOT.nq))
    path[:, 4] = 1.4  # arm up: the platform's front meets the wall first
    path[:, 0] = np.linspace(0.0, 2.42, len(path))
    truth = ObstacleDistances(ROBOT, world)
    rho = np.array([truth.distances(q, 0.0) for q in path])
    assert 0.05 < rho[-1].min() < 0.1
    model = ObstacleDistances(ROBOT, world)
    pace = BarrierPace(lambda q: model.distances(q, 0.0), LIMITS.alpha_position[0],
                       LIMITS.distance_margin)
    reference = time_parameterize(ROBOT, path, LIMITS.speed, LIMITS.torque,
                                  pace=pace if paced else None)
    sdot = np.maximum(reference.sdot[:-1], reference.sdot[1:])
    closing = -np.diff(rho, axis=0) * sdot[:, None]  # per segment and pair
    allowed = pace.share * pace.alpha * (rho[:-1] - pace.margin)
    if paced:
        assert np.all(closing <= allowed * (1 + 1e-9))
    else:
        assert np.any(closing > 1.5 * allowed)  # measured 1.82


def test_the_reference_waits_for_a_crossing_pedestrian() -> None:
    """A person crossing the robot's way at x = 1.5 m at t = 6 s (wmm.planning.waiting): the
    reference without waits comes closer to them than the margin at some 10 ms instant; the
    planned one waits, clears them by the margin less what both move in a 50 ms check step
    (≤ 0.5 m/s × 0.05 s + 0.3 m/s × 0.05 s = 0.04 m) at every 10 ms instant (a separate
    ObstacleDistances), and keeps the timing's bounds (|v| ≤ f c, |v̇| ≤ a to 1e-9)."""
    person = {"shape": "cylinder", "size": [0.25, 1.8],
              "waypoints": [[0.0, 1.5, -3.0, 0.65], [12.0, 1.5, 3.0, 0.65]]}
    scenario = parse_scenario(_scenario([5.0, 0.0, 3.0, 0.0], [person]), ROBOT)
    controller = scenario.controller(ROBOT)
    tracking = controller.nominal
    assert tracking.plan["waits"], tracking.plan
    distances = ObstacleDistances(ROBOT, parse_world([person], "test"))

    def closest(reference) -> float:
        times = np.arange(0.0, reference.duration, 0.01)
        return min(distances.clearance(reference.at(t)[0], t) for t in times)

    waited = tracking.reference
    plain = time_parameterize(ROBOT, waited.q[np.r_[True, np.any(waited.steps != 0, axis=1)]],
                              LIMITS.speed, LIMITS.torque)
    assert closest(plain) < MARGIN
    assert closest(waited) >= MARGIN - 0.04
    times = np.arange(0.0, waited.duration, 0.01)
    v = np.array([waited.at(t)[1] for t in times])
    vdot = np.array([waited.at(t)[2] for t in times])
    accel = 0.3 * np.minimum(acceleration_bounds(ROBOT, waited.q[0], LIMITS.torque),
                             acceleration_bounds(ROBOT, waited.q[-1], LIMITS.torque))
    assert np.all(np.abs(v) <= 0.8 * LIMITS.speed * (1 + 1e-9))
    assert np.all(np.abs(vdot) <= accel * (1 + 1e-9))


@pytest.mark.parametrize("moving", [False, True], ids=["pillar", "pedestrian"])
def test_a_planned_run_keeps_clearance_and_limits_at_every_step(moving: bool) -> None:
    """Sampled at every RK4 step (10 ms): clearance ≥ the QP's distance margin, every torque,
    speed and joint range within the default limits (excess ≤ 1e-6), and the goal reached."""
    pillar = {"shape": "cylinder", "size": [0.3, 4.5], "position": [2.2, 0.4, 2.0]}
    if moving:  # a person walking across the straight line at 0.4 m/s, there at t ≈ 8 s
        pillar = {"shape": "cylinder", "size": [0.25, 1.8],
                  "waypoints": [[0.0, 2.2, -3.2, 0.65], [20.0, 2.2, 4.8, 0.65]]}
    # 150 s as in the benchmark (standing goal postures put the arm behind: longer)
    raw = _scenario([4.0, 0.0, 3.0, 0.0], [pillar])
    scenario = parse_scenario(raw, ROBOT)
    scenario = dataclasses.replace(scenario, options=dataclasses.replace(
        scenario.options, t_final=150.0))
    distances = ObstacleDistances(ROBOT, parse_world([pillar], "test"))
    result = simulate(ROBOT, scenario.controller(ROBOT), scenario.start_configuration(ROBOT),
                      options=scenario.options, recorders={"truth": lambda robot, terms, tau, t:
                                                           distances.clearance(terms.q, t)})
    a = result.arrays
    limits = parse_limits({}, ROBOT)
    assert a["truth"].min() >= limits.distance_margin - 1e-6
    excess = violations(ROBOT, limits, a)
    assert max(v for k, v in excess.items() if k != "distance_margin") <= 1e-6, excess
    error = np.linalg.norm(a["X"][-1, :3] - scenario.goal_X[:3])
    assert error <= 0.02


@pytest.mark.parametrize("key, value, message", [
    ("plan_time", 0.0, "planner.plan_time must be a positive number"),
    ("margin", -0.1, "planner.margin must be a positive number"),
    ("speed_fraction", 1.5, "planner.speed_fraction must be at most 1"),
    ("method", "rrt", "planner.method: unknown method 'rrt'"),
    ("trees", 0, "planner.trees must be a positive integer, got 0"),
    ("trees", 2.5, "planner.trees must be a positive integer, got 2.5"),
    ("trees", True, "planner.trees must be a positive integer, got True"),
    ("replan_after", 0.0, "planner.replan_after must be a positive number"),
])
def test_bad_planner_settings_are_one_line_errors(key: str, value, message: str) -> None:
    raw = _scenario([6.0, 0.0, 3.0, 0.0], WALL)
    raw["planner"][key] = value
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse_scenario(raw, ROBOT)


def _toml(raw: dict) -> str:
    """A scenario table as TOML (the few value types these tests use)."""
    def value(v) -> str:
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        return json.dumps(v)

    lines = []
    for section, table in raw.items():
        if section == "obstacles":
            for entry in table:
                lines += ["[[obstacles]]", *(f"{k} = {value(v)}" for k, v in entry.items())]
        else:
            lines += [f"[{section}]", *(f"{k} = {value(v)}" for k, v in table.items())]
    return "\n".join(lines) + "\n"


def test_the_toml_helper_round_trips() -> None:
    import tomllib

    raw = _scenario([6.0, 0.0, 3.0, 0.0], WALL)
    assert tomllib.loads(_toml(raw)) == raw
    assert Path(__file__).name == "test_planning.py"


def test_the_fast_validity_check_agrees_with_the_distances() -> None:
    """clear(q, t, margin) (coal collisions with a security margin) ⇔ clearance(q, t) ≥ margin,
    on random configurations of TIAGo near a pillar (65 body-obstacle pairs)."""
    tiago = wmm.Robot.from_config("tiago")
    world = parse_world([{"shape": "cylinder", "size": [0.15, 1.0],
                          "position": [0.3, 0.2, 0.5]}], "test")
    distances = ObstacleDistances(tiago, world)
    rng = np.random.default_rng(1)
    verdicts = []
    for _ in range(200):
        q = tiago.random_configuration(rng)
        q[:2] *= 0.05
        clearance = distances.clearance(q, 0.0)
        if abs(clearance - 0.1) > 1e-6:  # away from the boundary, where round-off decides
            verdicts.append((distances.clear(q, 0.0, 0.1), clearance >= 0.1))
    assert all(fast == slow for fast, slow in verdicts)
    assert 20 < sum(slow for _, slow in verdicts) < len(verdicts) - 20  # both kinds occur


def test_every_run_flags_what_exceeds_the_robots_limits(tmp_path, capsys) -> None:
    """The paper's APF without [limits] commands more than the paper robot's motors give
    (PAPER_LIMITS: 2 N m per wheel): summary.json says by how much, from the recorded τ; a run
    inside the limit QP exceeds nothing."""
    from wmm.scenario.limits import PAPER_LIMITS

    short = tmp_path / "short.toml"
    short.write_text("[simulation]\nt_final = 30.0\n")
    assert main(["simulate", str(short), "--out", str(tmp_path / "apf"), "--no-replay"]) == 0
    assert "EXCEEDED  the robot's limits at an integrator step: tau_r by" in capsys.readouterr().out
    summary = json.loads((tmp_path / "apf" / "summary.json").read_text())
    tau = np.load(tmp_path / "apf" / "results.npz")["tau"]
    wheel = PAPER_LIMITS["torque"][0]
    assert summary["limits_exceeded"]["tau_r"] == pytest.approx(np.abs(tau[:, 0]).max() - wheel,
                                                                 abs=1e-12)
    short.write_text("[simulation]\nt_final = 30.0\n[limits]\n")
    assert main(["simulate", str(short), "--out", str(tmp_path / "qp"), "--no-replay"]) == 0
    assert json.loads((tmp_path / "qp" / "summary.json").read_text())["limits_exceeded"] == {}


def test_tiago_plans_and_arrives_within_its_own_limits() -> None:
    """TIAGo (URDF limits, 8 driven joints): the tiago_reach goal, planned and tracked."""
    import tomllib

    from wmm.files.data import robots_dir

    tiago = wmm.Robot.from_config("tiago")
    raw = tomllib.loads((robots_dir() / "scenarios" / "tiago_reach.toml").read_text())
    raw.pop("robot")
    raw["planner"] = {"method": "plan", "plan_time": 2.0}
    raw["simulation"] = {"t_final": 30.0, "method": "rk4", "rk4_step": 0.01, "sample_dt": 0.01}
    raw["controller"].update(K=[20.0, 20.0, 20.0, 2.0], KD=[40.0, 40.0, 40.0, 5.0])
    scenario = parse_scenario(raw, tiago)
    result = simulate(tiago, scenario.controller(tiago), scenario.start_configuration(tiago),
                      options=scenario.options)
    a = result.arrays
    assert np.linalg.norm(a["X"][-1, :3] - scenario.goal_X[:3]) <= 1e-3
    excess = violations(tiago, parse_limits({}, tiago), a)
    assert max(excess.values()) <= 1e-6, excess


class _HeldStill:
    """Holds the robot at rest (v̇ = 0 by computed torque) until ``until`` s, then the inner
    controller; passes ``after_step`` and the records on (a stand-in for a barrier that holds
    the robot)."""

    def __init__(self, inner, until: float):
        self.inner, self.until = inner, until

    def torque(self, robot, terms):
        if terms.t < self.until:
            return robot.reduced_input_inverse @ (terms.S.T @ terms.h)
        return self.inner.torque(robot, terms)

    def lyapunov(self, terms):
        return self.inner.lyapunov(terms)

    def error(self, X):
        return self.inner.error(X)

    def after_step(self, robot, t, q, v):
        self.inner.after_step(robot, t, q, v)

    def recorders(self):
        return self.inner.recorders()


@pytest.mark.parametrize("short_of, held", [(0.3, True), (-0.3, True), (0.05, False)])
def test_a_turn_in_place_waits_for_the_robot_to_reach_its_point(short_of: float,
                                                                 held: bool) -> None:
    """A reference that turns in place by 90° at P = (0, 0): a robot at the reference's
    configuration but 0.3 m short of (or past) P along its heading holds the clock back (the
    step is added to lag), one 5 cm off — within hold_error — does not. (Signed by v1_ref,
    which is zero in a turn, the old rule never held.)"""
    from wmm.control.tracking import TrackingController

    headings = np.linspace(0.0, math.pi / 2, 200)
    path = np.zeros((len(headings), ROBOT.nq))
    path[:, 2] = headings
    ox, oy = ROBOT.axle.offset  # C such that P stays at the origin
    path[:, 0] = -(np.cos(headings) * ox - np.sin(headings) * oy)
    path[:, 1] = -(np.sin(headings) * ox + np.cos(headings) * oy)
    reference = time_parameterize(ROBOT, path, LIMITS.speed, LIMITS.torque)
    scenario = parse_scenario(_scenario([6.0, 0.0, 3.0, 0.0], []), ROBOT)
    tracking = TrackingController(ROBOT, reference, scenario.apf())
    t = reference.duration / 2
    q = reference.at(t)[0].copy()
    assert abs(reference.at(t)[1][0]) <= 1e-9 and abs(reference.at(t)[1][1]) > 0.01
    q[0] -= short_of * math.cos(q[2])
    q[1] -= short_of * math.sin(q[2])
    tracking.after_step(ROBOT, 0.01, q, np.zeros(ROBOT.n_reduced))
    assert tracking.lag == (0.01 if held else 0.0)


@pytest.mark.parametrize("hold", [True, False], ids=["held-back", "running-on"])
def test_a_reference_waits_for_a_robot_held_back(hold: bool) -> None:
    """The robot is held still for the first 6 s of a free-space plan (wmm.control.tracking):
    with the held-back clock the reference waits (lag > 3 s: its first seconds are a slow turn
    in place), the tracking error after the hold stays below hold_error (0.1; measured
    0.005), and the goal is reached; running on, the reference leaves the robot behind (error
    above 2 hold_error; measured 0.24)."""
    scenario = parse_scenario(_scenario([4.0, 1.0, 3.0, 20.0], []), ROBOT)
    controller = scenario.controller(ROBOT)
    tracking = controller.nominal
    if not hold:
        tracking.hold_error = math.inf
    options = dataclasses.replace(scenario.options, t_final=50.0, sample_dt=0.1)
    result = simulate(ROBOT, _HeldStill(controller, 6.0), scenario.start_configuration(ROBOT),
                      options=options)
    a = result.arrays
    error = a["reference_error"][a["t"] >= 6.0]
    if hold:
        assert tracking.lag > 3.0
        assert error.max() <= tracking.hold_error
        assert np.linalg.norm(a["X"][-1, :3] - scenario.goal_X[:3]) <= 0.02
    else:
        assert tracking.lag == 0.0 and error.max() > 2 * 0.1


def test_a_held_robot_replans_from_where_it_is() -> None:
    """replan_after = 2 s: a robot held still for 6 s in front of a wall (wmm.control.tracking)
    plans again once its reference has waited 2 s — from the configuration it is held at (the
    new reference starts there, 1e-12) — tracks the new plan, and reaches the goal; the clock's
    total hold is reported."""
    raw = _scenario([6.0, 0.0, 3.0, 0.0], WALL, replan_after=2.0)
    scenario = parse_scenario(raw, ROBOT)
    scenario = dataclasses.replace(scenario, options=dataclasses.replace(
        scenario.options, t_final=150.0, sample_dt=0.1))
    controller = scenario.controller(ROBOT)
    tracking = controller.nominal
    first = tracking.reference
    held = {}

    def replanner(q, inner=tracking.replanner):
        held["q"] = q
        return inner(q)

    tracking.replanner = replanner
    result = simulate(ROBOT, _HeldStill(controller, 6.0), scenario.start_configuration(ROBOT),
                      options=scenario.options)
    a = result.arrays
    assert len(tracking.replans) == 1 and tracking.replans[0][1] is True
    assert 2.0 <= tracking.replans[0][0] <= 6.0 and tracking.start == tracking.replans[0][0]
    assert tracking.reference is not first
    np.testing.assert_allclose(tracking.reference.q[0], held["q"], atol=1e-12)
    assert np.linalg.norm(a["X"][-1, :3] - scenario.goal_X[:3]) <= 0.02
    plan = controller.report(ROBOT, a, result.extremes)["plan"]
    assert plan["replans"] == tracking.replans and plan["reference_lag_s"] >= 2.0


@pytest.mark.parametrize("turns", [-2, -1, 0, 1, 3])
def test_the_hand_over_takes_the_goal_heading_on_the_robots_branch(turns: int) -> None:
    """A robot that ends its unwrapped reference at φ_d + 2πk + 0.01 hands over to an APF law
    whose goal heading is φ_d + 2πk (exact to 1e-12): its heading error is 0.01 rad, not
    2πk (room_070 turned back 1.9 rad and rested 0.6 m off); the rest of X_d is unchanged."""
    from wmm.control.tracking import on_heading_branch

    law = parse_scenario(_scenario([6.0, 0.0, 3.0, 8.3], []), ROBOT).apf()
    heading = law.goal[3] + 2 * math.pi * turns + 0.01
    moved = on_heading_branch(law, heading)
    assert moved.goal[3] == pytest.approx(law.goal[3] + 2 * math.pi * turns, abs=1e-12)
    assert moved.goal[:3].tolist() == law.goal[:3].tolist()
    X = np.r_[law.goal[:3], heading]
    assert moved.error(X)[3] == pytest.approx(-0.01, abs=1e-12)



def test_an_ompl_state_reads_as_its_accessors() -> None:
    """StateSpace.serialize into a buffer (roadmap._handle) gives a state's doubles bit for bit
    as getX, getY, getYaw and the joints' indexing: 200 states OMPL interpolated between random
    ones, of Reeds–Shepp × R² and of Reeds–Shepp alone."""
    from ompl import base as ob

    from wmm.planning.roadmap import _handle

    rng = np.random.default_rng(4)
    both = ob.CompoundStateSpace()
    both.addSubspace(ob.ReedsSheppStateSpace(0.2), 1.0)
    both.addSubspace(ob.RealVectorStateSpace(2), 1.0)
    for space, arm in ((both, True), (ob.ReedsSheppStateSpace(0.2), False)):
        values = np.empty(space.getSerializationLength() // 8)
        handle = _handle(values)
        ends, state = [space.allocState(), space.allocState()], space.allocState()
        for _ in range(200):
            for end in ends:
                pose = end[0] if arm else end
                pose.setXY(*rng.uniform(-5.0, 5.0, 2).tolist())
                pose.setYaw(float(rng.uniform(-math.pi, math.pi)))
                if arm:
                    end[1][0], end[1][1] = rng.uniform(-3.0, 3.0, 2).tolist()
            space.interpolate(ends[0], ends[1], float(rng.uniform()), state)
            space.serialize(handle, state)
            pose = state[0] if arm else state
            expected = [pose.getX(), pose.getY(), pose.getYaw()]
            assert values.tolist() == expected + ([state[1][0], state[1][1]] if arm else [])
