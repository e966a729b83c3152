"""A whole-body global plan with OMPL: from the start configuration to the goal configuration.

Configuration space: the base as an SE(2) pose of the axle midpoint P = C + R(φ) o (o: the
axle offset in the platform frame, wmm.model.base), with Reeds–Shepp local paths of turning
radius ρ, times the driven joints θ (their URDF ranges, unbounded ones on [−π, π]). A
differential drive can follow every Reeds–Shepp path of P: along it the lateral velocity of P is
zero (the rolling constraint, eq. 1), the forward speed is v1 and the yaw rate v2 = v1 κ with
|κ| ≤ 1/ρ; a small ρ (default 0.2 m) lets the planner turn almost in place, which a differential
drive can (v1 = 0), while keeping the distance metric a true path length.

Validity: every body of the robot's collision model (the same one wmm.world.proximity uses,
plus the end-effector ball) clears every obstacle by at least ``margin``; obstacles are placed
where they are at the time of the check, ``time`` (moving ones: the planner is re-run with the
current time when the path is blocked, see wmm.control.tracking). OMPL checks the local paths at
a resolution of ``resolution`` (m or rad in its metric), then the path is shortcut and smoothed
(``simplifySolution``) and interpolated densely. Planning time is bounded by ``time_limit``;
no path within it is :class:`NoPath`, never a crash.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wmm.model.robot import Robot
from wmm.world.obstacles import World
from wmm.world.proximity import ObstacleDistances

WORKSPACE_MARGIN = 3.0
"""m added around start, goal and obstacles for the base's bounds."""


class NoPath(RuntimeError):
    """The planner found no collision-free path within its time limit."""


@dataclass(frozen=True)
class Plan:
    """A collision-free path: configurations q_k (rows), dense enough to track linearly."""

    q: np.ndarray
    planning_time: float
    checks: int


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
              resolution: float = 0.01, seed: int = 0) -> Plan:
    """The plan from q_start to q_goal (see the module docstring); raises NoPath."""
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
        return distances is None or distances.clear(configuration(state), time, margin)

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
    setup = og.SimpleSetup(information)
    start, goal = space.allocState(), space.allocState()
    fill(start, np.asarray(q_start, dtype=float))
    fill(goal, np.asarray(q_goal, dtype=float))
    setup.setStartAndGoalStates(start, goal)
    setup.setPlanner(og.RRTConnect(information))
    solved = setup.solve(time_limit)
    if not solved or not setup.haveExactSolutionPath():
        raise NoPath(f"no collision-free path with margin {margin:g} m found in "
                     f"{time_limit:g} s ({checks} validity checks)")
    setup.simplifySolution(time_limit)
    path = setup.getSolutionPath()
    length = path.length()
    path.interpolate(max(2, math.ceil(length / resolution) + 1))
    q = np.array([configuration(path.getState(i)) for i in range(path.getStateCount())])
    q[:, 2] = np.unwrap(q[:, 2])
    return Plan(q, float(setup.getLastPlanComputationTime()), checks)
