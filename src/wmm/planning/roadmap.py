"""A whole-body global plan with OMPL: from the start configuration to the goal configuration.

Configuration space: the base as an SE(2) pose of the axle midpoint P = C + R(φ) o (o: the
axle offset in the platform frame, wmm.model.base), with Reeds–Shepp local paths of turning
radius ρ, times the driven joints θ (their URDF ranges, unbounded ones on [−π, π]). A
differential drive can follow every Reeds–Shepp path of P: along it the lateral velocity of P is
zero (the rolling constraint, eq. 1), the forward speed is v1 and the yaw rate v2 = v1 κ with
|κ| ≤ 1/ρ; a small ρ (default 0.2 m) lets the planner turn almost in place, which a differential
drive can (v1 = 0), while keeping the distance metric a true path length.

Validity: every body of the robot's collision model (the same one wmm.world.proximity uses,
plus the end-effector ball) clears every obstacle by at least ``margin``, and with ``upright``
the robot stands: its static tip margin (wmm.dynamics.contact.static_margin) is at least that.
Obstacles are placed where they are at ``time``; planned runs pass the world at rest and leave
the moving obstacles to the time law (wmm.planning.waiting). OMPL checks the local paths at
a resolution of ``resolution`` (m or rad in its metric), then the path is shortcut and smoothed
(``simplifySolution``) and interpolated densely. Planning time is bounded by ``time_limit``;
no path within it is :class:`NoPath`, never a crash.

Reeds–Shepp paths of a small radius wind (each tree edge keeps its random end headings), so
with the reference's rates given the path is then made a turn–drive–turn polyline and shortcut
for time (wmm.planning.shortcut): a differential drive turns in place, so this is drivable too,
and every leg and turn is checked with the same validity.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from time import perf_counter

import numpy as np

from wmm.dynamics.contact import static_margin
from wmm.model.robot import Robot
from wmm.planning.reference import reduced_steps
from wmm.planning.shortcut import Rates, Shortcutter, polyline_from_path, shortcut
from wmm.world.obstacles import World
from wmm.world.proximity import ObstacleDistances

WORKSPACE_MARGIN = 3.0
"""m added around start, goal and obstacles for the base's bounds."""
TREES = 12
"""With rates: at most this many plans (new random trees) within the time limit; the one
fastest at the speed limits is shortcut."""


class NoPath(RuntimeError):
    """The planner found no collision-free path within its time limit."""


@dataclass(frozen=True)
class Plan:
    """A collision-free path: configurations q_k (rows), dense enough to track linearly."""

    q: np.ndarray
    planning_time: float
    checks: int
    legs: int | None = None
    """Turn–drive–turn legs after shortcutting (None: the Reeds–Shepp path is kept)."""
    trees: int = 1
    """Plans made (random trees grown), the fastest kept."""


def _axle(robot: Robot, q: np.ndarray) -> tuple[float, float]:
    """P = C + R(φ) o: the axle midpoint, the point Reeds–Shepp curves describe."""
    c, s = math.cos(q[2]), math.sin(q[2])
    ox, oy = robot.axle.offset
    return q[0] + c * ox - s * oy, q[1] + s * ox + c * oy


def _base(robot: Robot, px: float, py: float, phi: float) -> tuple[float, float]:
    """C from P and φ (the inverse of _axle)."""
    c, s = math.cos(phi), math.sin(phi)
    ox, oy = robot.axle.offset
    return px - (c * ox - s * oy), py - (s * ox + c * oy)


def plan_path(robot: Robot, world: World, q_start: np.ndarray, q_goal: np.ndarray,
              margin: float, time_limit: float, time: float = 0.0, turning_radius: float = 0.2,
              resolution: float = 0.01, seed: int = 0, rates: Rates | None = None,
              shortcuts: int = 300, upright: float | None = None) -> Plan:
    """The plan from q_start to q_goal (see the module docstring); raises NoPath.
    With ``rates``, up to TREES plans are made within ``time_limit`` and the one fastest at
    the speed limits is made turn–drive–turn legs and shortcut ``shortcuts`` times."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed)
    arm = list(robot.arm_indices)
    lower = robot.model.lowerPositionLimit[arm].copy()
    upper = robot.model.upperPositionLimit[arm].copy()
    lower[~np.isfinite(lower)], upper[~np.isfinite(upper)] = -math.pi, math.pi
    points = [np.array(_axle(robot, q_start)), np.array(_axle(robot, q_goal))]
    points += [o.position(time)[:2] for o in world.obstacles]
    low = np.min(points, axis=0) - WORKSPACE_MARGIN
    high = np.max(points, axis=0) + WORKSPACE_MARGIN

    base = ob.ReedsSheppStateSpace(turning_radius)
    bounds = ob.RealVectorBounds(2)
    for k in range(2):
        bounds.setLow(k, float(low[k]))
        bounds.setHigh(k, float(high[k]))
    base.setBounds(bounds)
    joints = ob.RealVectorStateSpace(len(arm))
    joint_bounds = ob.RealVectorBounds(len(arm))
    for k in range(len(arm)):
        joint_bounds.setLow(k, float(lower[k]))
        joint_bounds.setHigh(k, float(upper[k]))
    joints.setBounds(joint_bounds)
    space = ob.CompoundStateSpace()
    space.addSubspace(base, 1.0)
    space.addSubspace(joints, 1.0)

    distances = ObstacleDistances(robot, world) if world.obstacles else None
    template = np.array(q_start, dtype=float)
    checks = 0

    def configuration(state: object) -> np.ndarray:
        pose, angles = state[0], state[1]  # type: ignore[index]
        q = template.copy()
        q[2] = pose.getYaw()
        q[0], q[1] = _base(robot, pose.getX(), pose.getY(), q[2])
        q[arm] = [angles[k] for k in range(len(arm))]
        return q

    def valid(state: object) -> bool:
        nonlocal checks
        checks += 1
        return stands(configuration(state))

    def stands(q: np.ndarray) -> bool:
        """Clear of the obstacles by ``margin`` and, with ``upright``, standing by that."""
        return ((distances is None or distances.clear(q, time, margin))
                and (upright is None or static_margin(robot, q) >= upright))

    def fill(state: object, q: np.ndarray) -> None:
        pose, angles = state[0], state[1]  # type: ignore[index]
        pose.setXY(*_axle(robot, q))
        pose.setYaw(float(q[2]))
        for k, index in enumerate(arm):
            angles[k] = float(q[index])

    information = ob.SpaceInformation(space)
    information.setStateValidityChecker(valid)
    information.setStateValidityCheckingResolution(
        resolution / max(space.getMaximumExtent(), 1e-9))
    information.setup()
    start, goal = space.allocState(), space.allocState()
    fill(start, np.asarray(q_start, dtype=float))
    fill(goal, np.asarray(q_goal, dtype=float))
    started = perf_counter()
    trees: list[tuple[float, np.ndarray]] = []  # (time at full speed, path)
    for _ in range(TREES if rates is not None else 1):
        remaining = time_limit - (perf_counter() - started)
        if trees and remaining <= 0:
            break
        setup = og.SimpleSetup(information)
        setup.setStartAndGoalStates(start, goal)
        setup.setPlanner(og.RRTConnect(information))
        if not setup.solve(max(remaining, 1e-3)) or not setup.haveExactSolutionPath():
            if trees:
                break
            raise NoPath(f"no collision-free path with margin {margin:g} m found in "
                         f"{time_limit:g} s ({checks} validity checks)")
        setup.simplifySolution(max(time_limit - (perf_counter() - started), 1e-3))
        path = setup.getSolutionPath()
        path.interpolate(max(2, math.ceil(path.length() / resolution) + 1))
        q = np.array([configuration(path.getState(i)) for i in range(path.getStateCount())])
        q[:, 2] = np.unwrap(q[:, 2])
        if rates is None:
            return Plan(q, perf_counter() - started, checks)
        trees.append((_full_speed_time(robot, q, rates), q))
    assert rates is not None
    fastest = min(trees, key=lambda tree: tree[0])[1]
    legs, dense = _turn_drive_turn(robot, fastest, stands, distances, resolution, rates,
                                   shortcuts, seed)
    return Plan(dense, perf_counter() - started, checks, legs, len(trees))


def _full_speed_time(robot: Robot, q: np.ndarray, rates: Rates) -> float:
    """Σ_k max(|Δs_k|/V, |Δφ_k|/W, |Δθ_k|/Θ) along the path: its time at the speed limits."""
    steps = np.abs(reduced_steps(robot, q))
    limits = np.r_[rates.forward, rates.turn, rates.joints]
    return float((steps / limits).max(axis=1).sum())


def _reach(distances: ObstacleDistances | None, robot: Robot, q: np.ndarray) -> float:
    """Largest horizontal distance of a body point from P at q (what a turn in place sweeps)."""
    if distances is None:
        return 1.0
    distances.clear(q, 0.0, 0.0)  # places the bodies at q
    p = np.array(_axle(robot, q))
    radii = []
    for placement, body in zip(distances.geometry_data.oMg, distances.geometry.geometryObjects,
                               strict=True):
        if body.parentJoint == 0:
            continue  # an obstacle
        body.geometry.computeLocalAABB()
        centre = placement.act(np.asarray(body.geometry.aabb_center, dtype=float))
        radii.append(np.hypot(*(centre[:2] - p)) + body.geometry.aabb_radius)
    return float(max(radii))


def _turn_drive_turn(robot: Robot, q: np.ndarray, valid: Callable[[np.ndarray], bool],
                     distances: ObstacleDistances | None, resolution: float, rates: Rates,
                     shortcuts: int, seed: int) -> tuple[int | None, np.ndarray]:
    """The shortcut turn–drive–turn polyline of the path q: its number of legs and its dense
    configurations; (None, q) if q cannot be made one (a Reeds–Shepp step whose turn in place
    would graze the margin)."""
    arm = list(robot.arm_indices)
    template = q[0].copy()

    def configuration(p: np.ndarray, heading: float, joints: np.ndarray) -> np.ndarray:
        state = template.copy()
        state[0], state[1] = _base(robot, float(p[0]), float(p[1]), heading)
        state[2], state[arm] = heading, joints
        return state

    reach = max(_reach(distances, robot, state) for state in q[::max(1, len(q) // 20)])
    cutter = Shortcutter(valid, configuration, reach, resolution)
    points = np.array([_axle(robot, state) for state in q])
    try:
        line = polyline_from_path(cutter, points, q[:, arm], q[:, 2], spacing=0.25)
    except ValueError:
        return None, q
    line = shortcut(cutter, line, rates, shortcuts, np.random.default_rng(seed))
    return len(line.points) - 1, np.array(cutter.dense(line))
