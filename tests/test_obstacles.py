"""Obstacle worlds, coal distances, FIRAS repulsion, vortex escape and the run outcome.

Truth from outside the code under test: closed-form sphere distances, central finite
differences of coal's distances (tests only), and energy bookkeeping along simulated runs.
"""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wmm
from wmm.control.obstacle_apf import ObstacleAPFController
from wmm.control.repulsion import FIRAS
from wmm.errors import InputError
from wmm.output.results import summarize
from wmm.scenario.scenario import parse_scenario
from wmm.simulation.simulate import simulate
from wmm.world.obstacles import parse_world
from wmm.world.proximity import EE_RADIUS, GJK_TOLERANCE, ObstacleDistances

BASE = {
    "start": {"X": [1.0, 0.0, 3.732, 0.0], "fixed": {"theta1": 0.0}},
    "goal": {"X": [6.0, 0.0, 3.0, 0.0]},
    "controller": {"K": [20.0, 20.0, 20.0, 2.0], "KD": [80.0, 80.0, 40.0, 5.0]},
    "simulation": {"t_final": 30.0, "method": "rk4", "rk4_step": 0.01},
    "planner": {"eta": 1.0, "rho0": 0.6},
}
WALL = {"shape": "box", "size": [0.3, 3.0, 4.5], "position": [3.0, 0.0, 2.0]}
BALL_IN_PATH = {"shape": "sphere", "size": 0.4, "position": [2.6, 0.0, 0.0]}


def scenario_with(robot: wmm.Robot, obstacles: list[dict], **sections: dict):
    raw = copy.deepcopy(BASE)
    for name, table in sections.items():
        raw.setdefault(name, {}).update(table)
    raw["obstacles"] = obstacles
    return parse_scenario(raw, robot, "test")


def run(robot: wmm.Robot, scenario):
    controller = ObstacleAPFController.create(robot, scenario.world, scenario.planner,
                                              scenario.apf())
    result = simulate(robot, controller, scenario.start_configuration(robot),
                      options=scenario.options, recorders=controller.recorders())
    return controller, result, summarize(robot, result, scenario.goal_X)


# ---- worlds and validation -------------------------------------------------------------------

@pytest.mark.parametrize(("obstacle", "message"), [
    ({"shape": "cone", "size": 1.0, "position": [5, 5, 0]}, "unknown shape 'cone'"),
    ({"shape": "sphere", "size": -0.2, "position": [5, 5, 0]}, "size must be positive"),
    ({"shape": "box", "size": [1, 1], "position": [5, 5, 0]}, "must be 3 finite numbers"),
    ({"shape": "sphere", "size": 0.2}, "either position"),
    ({"shape": "sphere", "size": 0.2, "position": [5, 5, 0], "colour": "red"},
     "unknown key obstacles.colour"),
    ({"shape": "sphere", "size": 0.2, "waypoints": [[1, 5, 5, 0], [0, 6, 5, 0]]},
     "times must increase strictly"),
    ({"shape": "cylinder", "size": [0.3, 2.0], "position": [0.0, 0.0, 1.0]},
     "the start is inside obstacles[0]"),
    ({"shape": "sphere", "size": 0.5, "position": [6.2, 0.0, 3.0]},
     "goal.X [6.0, 0.0, 3.0] is inside obstacles[0]"),
])
def test_bad_obstacles_raise_one_line(robot: wmm.Robot, obstacle: dict, message: str) -> None:
    with pytest.raises(InputError) as info:
        scenario_with(robot, [obstacle])
    assert message in str(info.value) and "\n" not in str(info.value)


def test_waypoint_motion_is_piecewise_linear() -> None:
    world = parse_world([{"shape": "sphere", "size": 0.1,
                          "waypoints": [[1.0, 0, 0, 0], [3.0, 2, 4, 0], [4.0, 2, 4, 1]]},
                         {"shape": "box", "size": [1, 1, 1], "position": [1, 2, 3],
                          "velocity": [0.5, 0, -1]}], "t")
    path, drifting = world.obstacles
    np.testing.assert_allclose(path.position(0.0), [0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(path.position(2.0), [1, 2, 0], atol=1e-15)
    np.testing.assert_allclose(path.position(3.5), [2, 4, 0.5], atol=1e-15)
    np.testing.assert_allclose(path.position(9.0), [2, 4, 1], atol=1e-15)
    np.testing.assert_allclose(path.velocity(2.0), [1, 2, 0], atol=1e-15)
    np.testing.assert_allclose(path.velocity(3.5), [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(path.velocity(5.0), [0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(drifting.position(2.0), [2, 2, 1], atol=1e-15)
    assert path.moving and drifting.moving and world.moving
    assert drifting.contains([2.4, 2.4, 1.4], 2.0) and not drifting.contains([2.6, 2, 1], 2.0)


# ---- distances ---------------------------------------------------------------------------------

SPHERES = [{"shape": "sphere", "size": 0.3, "position": [1.0, 0.7, 1.0]},
           {"shape": "sphere", "size": 0.3, "position": [1.5, 0.3, 3.2],
            "velocity": [0.2, -0.1, 0.05]},
           {"shape": "sphere", "size": 0.1, "position": [0.22, 0.0, 0.3]}]


def test_sphere_distances_match_closed_forms(robot: wmm.Robot) -> None:
    """EE ball, link 1 side, platform top face against spheres: exact to 1e-9 m."""
    world = parse_world(SPHERES, "t")
    distances = ObstacleDistances(robot, world)
    q = np.array([0.0, 0.0, 0.0, 0.3, 0.5])
    rho = {(distances.body_names[b], k): value
           for (b, k), value in zip(distances.pairs, distances.distances(q, 0.0), strict=True)}
    ee = robot.task(q)[:3]
    assert rho["ee", 0] == pytest.approx(np.linalg.norm(ee - [1.0, 0.7, 1.0]) - 0.3 - EE_RADIUS,
                                         abs=1e-9)
    assert rho["link1_0", 0] == pytest.approx(np.hypot(1.0, 0.7) - 0.3 - 0.05, abs=1e-9)
    def pair(body: str, obstacle: int) -> int:
        return distances.pairs.index((distances.body_names.index(body), obstacle))

    moved = np.array([1.5, 0.3, 3.2]) + 2.0 * np.array([0.2, -0.1, 0.05])
    assert distances.distances(q, 2.0)[pair("ee", 1)] == pytest.approx(
        np.linalg.norm(robot.task(q)[:3] - moved) - 0.3 - EE_RADIUS, abs=1e-9)
    # the ball above the platform's top face (z = 0), the platform yawed under it
    q[2] = 0.4
    assert distances.distances(q, 0.0)[pair("platform_0", 2)] == pytest.approx(
        0.3 - 0.1, abs=1e-9)


def test_a_composed_robots_pairs_are_its_bodies_against_the_obstacles() -> None:
    """skid_ur5 (a UR5 mounted on a base: Pinocchio's composition gives its collision model 39
    arm × base pairs): every (body, obstacle) distance equals coal's on that body's placed shape
    alone (1e-9 m), and the clear check is not fooled by the robot touching itself."""
    import coal
    import pinocchio as pin

    robot = wmm.Robot.from_config("skid_ur5")
    assert len(robot.collision_model.collisionPairs) > 0  # what the composition leaves
    world = parse_world([{"shape": "box", "size": [0.3, 1.5, 1.5], "position": [2.5, 0.0, 0.5]}],
                        "t")
    distances = ObstacleDistances(robot, world)
    q = pin.neutral(robot.model)
    rho = distances.distances(q, 0.0)
    geometry, box = distances.geometry, world.obstacles[0].placement(0.0)
    obstacle = distances.obstacle_ids[0]
    request = coal.DistanceRequest()
    request.gjk_tolerance = GJK_TOLERANCE
    for (body, _), value in zip(distances.pairs, rho, strict=True):
        placed = distances.body_placement(body)  # ᵒM_j · ʲM_b (test_convex_distance)
        expected = coal.distance(
            geometry.geometryObjects[body].geometry,
            coal.Transform3s(placed.rotation, placed.translation),
            geometry.geometryObjects[obstacle].geometry,
            coal.Transform3s(box.rotation, box.translation),
            request, coal.DistanceResult())
        assert value == pytest.approx(expected, abs=1e-9)
    assert rho.min() > 1.0  # the whole robot stands more than 1 m from the box
    assert distances.clear(q, 0.0, 0.5)


def test_gradient_and_rate_match_finite_differences(robot: wmm.Robot) -> None:
    """ρ̇ = (nᵀ J_p S) v + ∂ρ/∂t: central differences along S's columns and in t."""
    distances = ObstacleDistances(robot, parse_world(SPHERES[:2], "t"))
    rng = np.random.default_rng(5)
    h = 1e-6
    for _ in range(5):
        q = np.array([0.1, 0.05, 0.3, 0.2, 0.5]) + rng.normal(scale=0.1, size=5)
        S = robot.null_space(q)
        for i, p in enumerate(distances.proximities(q, 1.0)):
            fd = [(distances.distances(q + h * S[:, j], 1.0)[i]
                   - distances.distances(q - h * S[:, j], 1.0)[i]) / (2 * h) for j in range(4)]
            later, earlier = distances.distances(q, 1.0 + h), distances.distances(q, 1.0 - h)
            rate = (later[i] - earlier[i]) / (2 * h)
            np.testing.assert_allclose(p.gradient, fd, atol=1e-8)
            assert p.rate == pytest.approx(rate, abs=1e-8)
            assert np.linalg.norm(p.normal) == pytest.approx(1.0, abs=1e-12)
            np.testing.assert_allclose(p.body_point - p.obstacle_point, p.distance * p.normal,
                                       atol=1e-9)


def test_repulsive_force_is_minus_the_potential_gradient(robot: wmm.Robot) -> None:
    """u_rep = −∂(Σ φ_rep)/∂q · S, by central differences (several pairs inside ρ0)."""
    distances = ObstacleDistances(robot, parse_world(SPHERES, "t"))
    firas = FIRAS(eta=0.7, rho0=1.5)
    q = np.array([0.0, 0.0, 0.0, 0.3, 0.5])
    S = robot.null_space(q)
    near = distances.proximities(q, 0.0, within=firas.rho0)
    assert len(near) >= 4
    total = lambda x: firas.total_potential(distances.proximities(x, 0.0))  # noqa: E731
    h = 1e-6
    fd = [-(total(q + h * S[:, j]) - total(q - h * S[:, j])) / (2 * h) for j in range(4)]
    np.testing.assert_allclose(firas.reduced_force(near, 4), fd, rtol=1e-7, atol=1e-7)


def test_firas_is_c1_at_the_influence_distance() -> None:
    firas = FIRAS(eta=2.0, rho0=0.5)
    assert firas.potential(0.5) == 0.0 and firas.magnitude(0.5) == 0.0
    assert firas.potential(0.5 - 1e-6) == pytest.approx(0.5 * 2.0 * (4e-6) ** 2, rel=1e-5)
    assert firas.magnitude(0.25) == pytest.approx(2.0 * (4 - 2) / 0.0625, rel=1e-14)


# ---- closed loop ------------------------------------------------------------------------------

def test_lyapunov_never_increases_with_static_obstacles(robot: wmm.Robot) -> None:
    """Plain APF in front of a ball: V = φ_att + Σ φ_rep + T is non-increasing.

    RK4 at h = 0.01 s conserves the energy balance to ~1e-10 per sample here; the bound
    1e-8 · V(0) is the stated integrator tolerance. The ball blocks the straight path
    symmetrically, so the run also stagnates (a local minimum, reported as such).
    """
    scenario = scenario_with(robot, [BALL_IN_PATH], simulation={"t_final": 25.0})
    _, result, summary = run(robot, scenario)
    V = result.arrays["V"]
    assert np.diff(V).max() <= 1e-8 * V[0]
    assert V[-1] < 0.5 * V[0]
    rho = result.arrays["clearance"]
    assert rho.min() < scenario.planner.rho0 and rho.min() > 0  # repulsion was active
    assert summary["outcome"] == "stagnated" and summary["stagnation_time_s"] is not None


def test_vortex_escapes_the_wall_where_plain_apf_stagnates(robot: wmm.Robot) -> None:
    plain = scenario_with(robot, [WALL], simulation={"t_final": 20.0})
    assert run(robot, plain)[2]["outcome"] == "stagnated"
    vortex = scenario_with(robot, [WALL], planner={"method": "vortex", "vortex": 1.0},
                           simulation={"t_final": 45.0})
    _, result, summary = run(robot, vortex)
    assert summary["outcome"] == "succeeded" and summary["time_to_goal_s"] < 45.0
    assert result.arrays["clearance"].min() > 0.1


def test_moving_obstacles_are_seen_at_the_integrators_time(robot: wmm.Robot) -> None:
    """The controller reads Terms.t: adaptive DOP853 and fine RK4 give the same run.

    A ball crosses the arm's influence zone at 0.3 m/s. Tolerance 1e-6 m: RK4's global error
    at h = 5 ms (~h⁴ times the FIRAS stiffness) and DOP853's at rtol 1e-9 are far below it.
    """
    crossing = {"shape": "sphere", "size": 0.2, "position": [1.2, -1.0, 2.5],
                "velocity": [0.0, 0.3, 0.0]}
    runs = [run(robot, scenario_with(robot, [crossing], planner={"rho0": 0.8},
                                     simulation={"t_final": 6.0, **method}))[1]
            for method in ({"method": "DOP853"}, {"method": "rk4", "rk4_step": 0.005})]
    near = runs[1].arrays["clearance"]
    assert near.min() < 0.8  # the repulsion acted
    assert np.abs(runs[0].arrays["q"] - runs[1].arrays["q"]).max() < 1e-6


def test_collision_is_reported_as_collision_not_success(robot: wmm.Robot) -> None:
    """A fast ball sweeps through the arm, then leaves; the goal is reached, yet: collided."""
    sweep = {"shape": "sphere", "size": 0.2,
             "waypoints": [[0.0, 0.5, -4.0, 2.5], [2.0, 0.5, 0.0, 2.5], [4.0, 0.5, 6.0, 2.5]]}
    scenario = scenario_with(robot, [sweep], goal={"X": [2.0, 0.0, 3.5, 0.0]},
                             planner={"eta": 1e-10, "rho0": 0.05},
                             simulation={"t_final": 20.0})
    _, result, summary = run(robot, scenario)
    assert result.arrays["clearance"].min() < 0
    assert summary["time_to_goal_s"] is not None
    assert summary["outcome"] == "collided"


CLI_SCENARIO = """
[start]
X = [1.0, 0.0, 3.732, 0.0]
fixed = { theta1 = 0.0 }
[goal]
X = [2.0, 0.0, 3.5, 0.0]
[controller]
K = [20.0, 20.0, 20.0, 2.0]
KD = [80.0, 80.0, 40.0, 5.0]
[simulation]
t_final = 30.0
goal_tolerance = 0.02
method = "rk4"
rk4_step = 0.01
[[obstacles]]
shape = "sphere"
size = 0.3
position = [0.6, 0.75, 0.0]
"""


def test_cli_simulate_with_obstacles_writes_clearance_and_outcome(tmp_path: Path) -> None:
    scenario_file, out = tmp_path / "s.toml", tmp_path / "out"
    scenario_file.write_text(CLI_SCENARIO)
    done = subprocess.run([sys.executable, "-m", "wmm.cli", "simulate", str(scenario_file),
                           "--out", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    clearance = np.load(out / "results.npz")["clearance"]
    assert summary["outcome"] == "succeeded" and 0 < clearance.min() < 0.5
    assert 0 < summary["min_clearance_m"] <= clearance.min()  # over every step, not the samples
    assert "outcome succeeded" in done.stdout
    scenario_file.write_text(CLI_SCENARIO.replace("size = 0.3", "size = -0.3"))
    bad = subprocess.run([sys.executable, "-m", "wmm.cli", "simulate", str(scenario_file),
                          "--out", str(out)], capture_output=True, text=True)
    assert bad.returncode == 2 and "size must be positive" in bad.stderr


def test_obstacle_shapes_follow_the_motion() -> None:
    from wmm.viewer.obstacles import obstacle_shapes

    world = parse_world([WALL, {"shape": "cylinder", "size": [0.4, 4.5],
                                "position": [2.5, -2.5, 2.0], "velocity": [0.0, 0.3, 0.0]}], "t")
    t = np.arange(0.0, 2.0, 0.5)
    wall, post = obstacle_shapes(world, t)
    assert not wall.moves and wall.size == (0.3, 3.0, 4.5)
    assert post.moves and post.kind == "cylinder" and post.size == (0.4, 4.5)
    np.testing.assert_allclose(post.poses[:, :3, 3], [[2.5, -2.5 + 0.3 * tk, 2.0] for tk in t],
                               atol=1e-15)


def test_the_clearance_call_measures_as_the_pairs_path(robot: wmm.Robot) -> None:
    """ObstacleDistances.clearance at a new state (one compiled call: the placements, the
    waypoints' included, and the least ρ) against ``_update(least=True)``, the pairs path it
    stands for, on another instance: equal bit for bit at 60 random states and times (seed 5;
    a box, a drifting sphere, a cylinder walking waypoints, the first times on its waypoints),
    and within 1e-9 m of coal's least distance (a penetration: coal's on both, its EPA
    tolerance apart); after it, the same state's distances and proximities (the Jacobians
    computed then) are a fresh instance's, bit for bit (the pairs apart: coal's second
    measurement of a penetrating pair may differ from its first, on the main branch too). The
    last state's platform is inside the box: ρ < 0."""
    world = parse_world([
        {"shape": "box", "size": [0.4, 0.6, 0.5], "yaw": 30.0, "position": [1.9, 0.6, 0.5]},
        {"shape": "sphere", "size": 0.25, "position": [1.5, -1.2, 2.5],
         "velocity": [0.05, 0.3, 0.0]},
        {"shape": "cylinder", "size": [0.2, 1.6],
         "waypoints": [[0.0, 0.2, 1.3, 0.8], [2.0, 0.6, 0.9, 0.8], [4.0, 1.2, 1.0, 0.8]]}], "t")
    fast, pairs, coal_path = (ObstacleDistances(robot, world), ObstacleDistances(robot, world),
                              ObstacleDistances(robot, world, compiled=False))
    rng = np.random.default_rng(5)
    start = np.array([1.0, 0.0, 0.0, 0.3, -0.4])
    times = [0.0, 2.0, 4.0, *rng.uniform(-1.0, 6.0, 57)]
    states = [start + rng.uniform(-0.8, 0.8, 5) for _ in times]
    states[-1] = np.array([1.9, 0.6, 0.0, 0.3, -0.4])  # the platform inside the box
    for q, t in zip(states, times, strict=True):
        pairs._update(q, t, least=True)
        least = fast.clearance(q, t)
        assert least == pairs._least
        coal_least = coal_path.distances(q, t).min()
        assert abs(least - coal_least) < 1e-9 if least > 0.0 else coal_least < 0.0
        fresh = ObstacleDistances(robot, world)
        rho, fresh_rho = fast.distances(q, t), fresh.distances(q, t)
        assert np.array_equal(rho[fresh_rho > 0.0], fresh_rho[fresh_rho > 0.0])
        if least <= 0.0:  # coal measures a penetrating pair anew: not always alike
            continue
        for mine, theirs in zip(fast.proximities(q, t, within=0.8),
                                fresh.proximities(q, t, within=0.8), strict=True):
            assert mine.distance == theirs.distance and mine.rate == theirs.rate
            assert np.array_equal(mine.gradient, theirs.gradient)
            assert np.array_equal(mine.point_jacobian, theirs.point_jacobian)
    assert least < 0.0
