"""A whole-body global plan with OMPL: from the start configuration to the goal configuration.

Configuration space: the base as an SE(2) pose of the axle midpoint P = C + R(φ) o (o: the
axle offset in the platform frame, wmm.model.base), with Reeds–Shepp local paths of turning
radius ρ, times the driven joints θ (their URDF ranges, unbounded ones on [−π, π]). A
differential drive can follow every Reeds–Shepp path of P: along it the lateral velocity of P is
zero (the rolling constraint, eq. 1), the forward speed is v1 and the yaw rate v2 = v1 κ with
|κ| ≤ 1/ρ; a small ρ (default 0.2 m) lets the planner turn almost in place, which a differential
drive can (v1 = 0), while keeping the distance metric a true path length. An omnidirectional
base plans its platform point C in SE(2) with straight local paths instead (it drives any of
them); wmm.planning.base_motion holds what differs between the two.

Validity: every body of the robot's collision model (the same one wmm.world.proximity uses,
plus the end-effector ball) clears every obstacle by at least ``margin``, and with ``upright``
the robot stands: its static tip margin (wmm.dynamics.contact.static_margin) is at least that
(tested by wmm.dynamics.contact.standing_test: the same answer at a fraction of the cost).
Obstacles are placed where they are at ``time``; planned runs pass the world at rest and leave
the moving obstacles to the time law (wmm.planning.waiting). OMPL checks the local paths at
a resolution of ``resolution`` (m or rad in its metric), then the path is shortcut and smoothed
(``simplifySolution``, to its end: never bounded by wall time, so the machine's load cannot
cut it short) and interpolated densely. Each OMPL search is bounded by ``time_limit``; no path
within it is :class:`NoPath`, never a crash.

Reeds–Shepp paths of a small radius wind (each tree edge keeps its random end headings), so
with the reference's rates given the path is then made a turn–drive–turn polyline and shortcut
for time (wmm.planning.shortcut): a differential drive turns in place, so this is drivable too,
and every leg and turn is checked with the same validity. A holonomic base keeps OMPL's
simplified path (straight SE(2) segments, already drivable); its candidates are compared by
their time at the speed limits.

A second kind of plan, the **stowed** one, is how a mobile manipulator crosses a door: the arm
goes to its most compact posture (least horizontal reach from P, among sampled postures valid
at the start's and the goal's base poses), the base alone is planned (Reeds–Shepp, a 3-D
search) with the arm held there, and the arm goes to the goal's posture. A narrow passage of the
whole-body space (base heading, position and arm aligned with a door) becomes a wide one of the
base's; with rates it competes with the RRTConnect trees and the fastest is kept.

OMPL's seed generator is restarted at every plan (``RNG.setSeed``) and the number of trees is
fixed, not bounded by wall time, so a plan does not depend on the plans made before it in the
process, nor on the machine's load (but for a search that hits ``time_limit``).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable
from dataclasses import dataclass
from time import perf_counter
from typing import Any

import numpy as np

from wmm.dynamics.contact import standing_test
from wmm.model.robot import Robot
from wmm.planning.base_motion import base_motion
from wmm.planning.configurations import Configurations
from wmm.planning.reference import reduced_steps
from wmm.planning.shortcut import FirstInvalid, Rates, Shortcutter, polyline_from_path, shortcut
from wmm.planning.validity import validity_test
from wmm.world.obstacles import World
from wmm.world.proximity import ObstacleDistances

WORKSPACE_MARGIN = 3.0
"""m added around start, goal and obstacles for the base's bounds."""
TREES = 6
"""With rates: the RRTConnect trees grown (the default of ``[planner] trees``)."""
FINALISTS = 2
"""The trees fastest at full speed that are shortcut (with the stowed plan) for the choice."""
STOW_SAMPLES = 256
"""Arm postures sampled for the stowed posture (each joint at its inner lower or upper end or
uniform between, a third each), besides the start's and the goal's."""
STOW_INSET = 0.02
"""Share of each joint's range kept between a sampled posture and the joint's limits."""
ANSWERS_KEPT = 1 << 17
"""Validity answers kept (about 100 bytes each) before the store is emptied (_Search.stands)."""


class NoPath(RuntimeError):
    """The planner found no collision-free path within its time limit."""


@dataclass(frozen=True)
class Plan:
    """A collision-free path: configurations q_k (rows), dense enough to track linearly."""

    q: np.ndarray
    planning_time: float
    checks: int
    legs: int | None = None
    """Turn–drive–turn legs after shortcutting (None: OMPL's path is kept: a Reeds–Shepp one
    that could not be made legs, or a holonomic base's)."""
    trees: int = 1
    """Plans made (random trees grown), the fastest kept."""
    stowed: bool = False
    """The kept plan is the stowed one: arm to the stowed posture, drive, arm to the goal."""


class _Search:
    """One robot in one world: the validity of configurations and RRTConnect between two of
    them, over the base × the driven joints or over the base alone (the arm held)."""

    def __init__(self, robot: Robot, world: World, q_start: np.ndarray, q_goal: np.ndarray,
                 margin: float, time: float, turning_radius: float, resolution: float,
                 upright: float | None):
        self.robot, self.margin, self.time = robot, margin, time
        self.turning_radius, self.resolution = turning_radius, resolution
        self.motion = base_motion(robot)
        self.arm = list(robot.arm_indices)
        self.lower = robot.model.lowerPositionLimit[self.arm].copy()
        self.upper = robot.model.upperPositionLimit[self.arm].copy()
        self.lower[~np.isfinite(self.lower)] = -math.pi
        self.upper[~np.isfinite(self.upper)] = math.pi
        points = [np.array(self.motion.point(q_start)), np.array(self.motion.point(q_goal))]
        points += [o.position(time)[:2] for o in world.obstacles]
        self.low = np.min(points, axis=0) - WORKSPACE_MARGIN
        self.high = np.max(points, axis=0) + WORKSPACE_MARGIN
        self.distances = ObstacleDistances(robot, world) if world.obstacles else None
        self.standing = None if upright is None else standing_test(robot, upright)
        compiled = None if self.distances is None else validity_test(
            robot, self.distances, upright, margin, time)
        self.compiled = compiled
        self.test = self.reference_test if compiled is None else compiled
        """The validity of one q: compiled (wmm.planning.validity) where it can be, the same
        boolean."""
        self.answers: dict[bytes, bool] = {}
        self.checks = 0

    def stands(self, q: np.ndarray) -> bool:
        """With ``upright``, standing by that, and clear of the obstacles by ``margin`` (the
        tip margin first: the cheaper test, and the one that rejects more states). Both tests
        are functions of q alone (coal's but within ~1e-6 m of the margin, where its GJK
        starts from its previous call's guess), so the answer is kept for q's exact values
        (OMPL's motion checks and the shortcuts' legs and turns meet the same states again:
        10–20 % of the checks), up to ANSWERS_KEPT configurations: a state met again answers
        as it did first. With the compiled check the planners ask ``first_invalid`` and
        ``planned_test``, which decide most states at once (functions of q: asked again,
        they answer alike) and come here with the rest."""
        key = q.tobytes()
        answers = self.answers
        answer = answers.get(key)
        if answer is None:
            if len(answers) >= ANSWERS_KEPT:
                answers.clear()
            answer = answers[key] = self.test(q)
        return answer

    def first_invalid(self, states: np.ndarray, order: np.ndarray) -> int:
        """The first position p of ``order`` whose states[order[p]] (rows q) does not stand
        (``stands``' answer, asked in that order up to it), len(order) if every one does; with
        the compiled check, in one call but where it asks the reference (``stands`` then: the
        answers kept are those)."""
        if self.compiled is None:
            return next((p for p, k in enumerate(order.tolist()) if not self.stands(states[k])),
                        len(order))
        return self.compiled.first_invalid(states, order, self.stands)

    def planned_test(self, width: int, configurations: Configurations
                     ) -> tuple[np.ndarray, Callable[[], bool]]:
        """A buffer of ``width`` doubles for a planned state (P_x, P_y, φ, θ...: an OMPL
        state's) and () ↦ ``stands`` at the configuration of the state in it now; with the
        compiled check, in one call but where it asks the reference (``stands`` then)."""
        if self.compiled is None:
            values = np.empty(width)
            return values, lambda: self.stands(configurations.of_state(values))
        return self.compiled.planned_test(width, configurations.template, self.stands)

    def reference_test(self, q: np.ndarray) -> bool:
        """The tip margin by standing_test, then coal's obstacle test."""
        return ((self.standing is None or self.standing(q))
                and (self.distances is None or self.distances.clear(q, self.time, self.margin)))

    def connect(self, q_a: np.ndarray, q_b: np.ndarray, time_limit: float,
                arm_free: bool = True) -> np.ndarray | None:
        """An RRTConnect path q_a → q_b (rows; None: none within ``time_limit``), smoothed by
        OMPL and interpolated every ``resolution``; without ``arm_free`` the joints stay at
        q_a's (then q_b's must equal them)."""
        from ompl import base as ob
        from ompl import geometric as og

        arm = self.arm
        base = self.motion.state_space(self.turning_radius)
        bounds = ob.RealVectorBounds(2)
        for k in range(2):
            bounds.setLow(k, float(self.low[k]))
            bounds.setHigh(k, float(self.high[k]))
        base.setBounds(bounds)
        space = base
        if arm_free:
            joints = ob.RealVectorStateSpace(len(arm))
            joint_bounds = ob.RealVectorBounds(len(arm))
            for k in range(len(arm)):
                joint_bounds.setLow(k, float(self.lower[k]))
                joint_bounds.setHigh(k, float(self.upper[k]))
            joints.setBounds(joint_bounds)
            space = ob.CompoundStateSpace()
            space.addSubspace(base, 1.0)
            space.addSubspace(joints, 1.0)
        configurations = Configurations(self.motion, np.asarray(q_a, dtype=float), arm)
        serialize = space.serialize
        values, planned_stands = self.planned_test(  # (P_x, P_y, φ, the joints)
            space.getSerializationLength() // 8, configurations)
        handle = _handle(values)

        def fill(state: Any, q: np.ndarray) -> None:
            pose = state[0] if arm_free else state
            pose.setXY(*self.motion.point(q))
            pose.setYaw(float(q[2]))
            if arm_free:
                for k, index in enumerate(arm):
                    state[1][k] = float(q[index])

        def valid(state: Any) -> bool:
            self.checks += 1
            serialize(handle, state)
            return planned_stands()

        information = ob.SpaceInformation(space)
        information.setStateValidityChecker(valid)
        information.setStateValidityCheckingResolution(
            self.resolution / max(space.getMaximumExtent(), 1e-9))
        information.setup()
        start, goal = space.allocState(), space.allocState()
        fill(start, np.asarray(q_a, dtype=float))
        fill(goal, np.asarray(q_b, dtype=float))
        setup = og.SimpleSetup(information)
        setup.setStartAndGoalStates(start, goal)
        setup.setPlanner(og.RRTConnect(information))
        if not setup.solve(max(time_limit, 1e-3)) or not setup.haveExactSolutionPath():
            return None
        setup.simplifySolution()
        path = setup.getSolutionPath()
        path.interpolate(max(2, math.ceil(path.length() / self.resolution) + 1))
        states = np.empty((path.getStateCount(), len(values)))
        for i in range(len(states)):
            serialize(handle, path.getState(i))
            states[i] = values
        q = configurations.of_values(states)
        q[:, 2] = np.unwrap(q[:, 2])
        return q

    def stowed_posture(self, q_start: np.ndarray, q_goal: np.ndarray,
                       rng: np.random.Generator) -> np.ndarray | None:
        """The sampled arm posture of least horizontal reach (wmm.planning.roadmap._reach)
        valid at the start's and the goal's base poses (None: no obstacles, or none valid)."""
        if self.distances is None:
            return None
        arm, n = self.arm, len(self.arm)
        inset = STOW_INSET * (self.upper - self.lower)
        lower, upper = self.lower + inset, self.upper - inset
        pick = rng.integers(0, 3, size=(STOW_SAMPLES, n))
        uniform = rng.uniform(lower, upper, size=(STOW_SAMPLES, n))
        postures = np.vstack([q_start[arm], q_goal[arm],
                              np.where(pick == 0, lower, np.where(pick == 1, upper, uniform))])

        def at(q: np.ndarray, posture: np.ndarray) -> np.ndarray:
            q = np.array(q, dtype=float)
            q[arm] = posture
            return q

        reach_at = _reach(self.distances, self.robot)
        reach = [reach_at(at(q_start, p)) for p in postures]
        for k in np.argsort(reach, kind="stable"):
            if self.stands(at(q_start, postures[k])) and self.stands(at(q_goal, postures[k])):
                return postures[k]
        return None

    def stowed(self, q_start: np.ndarray, q_goal: np.ndarray, time_limit: float,
               rng: np.random.Generator) -> np.ndarray | None:
        """Arm to the stowed posture at the start, the base alone to the goal's pose with the
        arm held, arm to the goal's posture (None: no stowed posture, or a part not found
        within ``time_limit``)."""
        posture = self.stowed_posture(q_start, q_goal, rng)
        if posture is None:
            return None
        stow, unstow = np.array(q_start, dtype=float), np.array(q_goal, dtype=float)
        stow[self.arm] = unstow[self.arm] = posture
        parts: list[np.ndarray] = []
        for a, b, arm_free in ((q_start, stow, True), (stow, unstow, False),
                               (unstow, q_goal, True)):
            part = self.connect(a, b, time_limit, arm_free)
            if part is None:
                return None
            if parts:  # continue the heading unwrapped from the previous part's last
                part[:, 2] += parts[-1][-1, 2] - part[0, 2]
            parts.append(part if not parts else part[1:])
        return np.vstack(parts)


def plan_path(robot: Robot, world: World, q_start: np.ndarray, q_goal: np.ndarray,
              margin: float, time_limit: float, time: float = 0.0, turning_radius: float = 0.2,
              resolution: float = 0.01, seed: int = 0, rates: Rates | None = None,
              shortcuts: int = 300, upright: float | None = None,
              trees: int = TREES) -> Plan:
    """The plan from q_start to q_goal (see the module docstring); raises NoPath.

    Without ``rates``: one RRTConnect path over the base × the joints. With ``rates``: the
    stowed plan (:meth:`_Search.stowed`) and ``trees`` RRTConnect trees (fewer if one finds
    nothing: the next would not either); ``time_limit`` bounds each OMPL search (a tree, each
    part of the stowed plan). The FINALISTS trees fastest at the speed limits and the stowed
    plan are made turn–drive–turn legs and shortcut ``shortcuts`` times, and the one of least
    estimated time is kept."""
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed + 1)  # OMPL's seed generator restarts (0 is refused)
    q_start, q_goal = np.asarray(q_start, dtype=float), np.asarray(q_goal, dtype=float)
    search = _Search(robot, world, q_start, q_goal, margin, time, turning_radius, resolution,
                     upright)
    started = perf_counter()
    failure = (f"no collision-free path with margin {margin:g} m found in {time_limit:g} s")
    if rates is None:
        q = search.connect(q_start, q_goal, time_limit)
        if q is None:
            raise NoPath(f"{failure} ({search.checks} validity checks)")
        return Plan(q, perf_counter() - started, search.checks)
    rng = np.random.default_rng(seed)
    stowed = search.stowed(q_start, q_goal, time_limit, rng)
    tree_paths: list[np.ndarray] = []
    grown = 0
    for _ in range(trees):
        q = search.connect(q_start, q_goal, time_limit)
        grown += 1
        if q is None:
            break
        tree_paths.append(q)
    tree_paths.sort(key=lambda q: _full_speed_time(robot, q, rates))
    finalists = [(q, False) for q in tree_paths[:FINALISTS]]
    finalists += [] if stowed is None else [(stowed, True)]
    if not finalists:
        raise NoPath(f"{failure} ({search.checks} validity checks)")
    shortcut_plans: list[tuple[float, int | None, np.ndarray, bool]]
    if search.motion.holonomic:  # OMPL's straight SE(2) segments are drivable as they are
        shortcut_plans = [(_full_speed_time(robot, q, rates), None, q, kept)
                          for q, kept in finalists]
    else:
        shortcut_plans = [(*_turn_drive_turn(robot, q, search.first_invalid, search.distances,
                                             resolution, rates, shortcuts, rng), kept)
                          for q, kept in finalists]
    _, legs, dense, kept_stowed = min(shortcut_plans, key=lambda plan: plan[0])
    return Plan(dense, perf_counter() - started, search.checks, legs, grown, kept_stowed)


def _handle(buffer: np.ndarray) -> Any:
    """A capsule of the buffer's address, as OMPL's bindings (nanobind) take a ``void *``
    (``StateSpace.serialize`` writes a state's doubles there, one call instead of one per
    coordinate); the buffer must outlive it."""
    capsule = ctypes.pythonapi.PyCapsule_New
    capsule.restype, capsule.argtypes = ctypes.py_object, [ctypes.c_void_p, ctypes.c_char_p,
                                                          ctypes.c_void_p]
    return capsule(buffer.ctypes.data, b"nb_handle", None)


def _full_speed_time(robot: Robot, q: np.ndarray, rates: Rates) -> float:
    """Σ_k max(|Δs_k|/V, |Δφ_k|/W, |Δθ_k|/Θ) along the path: its time at the speed limits."""
    steps = np.abs(reduced_steps(robot, q))
    return float((steps / rates.axes()).max(axis=1).sum())


def _reach(distances: ObstacleDistances | None, robot: Robot) -> Callable[[np.ndarray], float]:
    """q ↦ the largest horizontal distance from P at q of a corner of a body's bounding box
    (its local AABB, placed): a bound of what a turn in place sweeps (1 without obstacles).
    The boxes' corners are taken once."""
    if distances is None:
        return lambda q: 1.0
    point = base_motion(robot).point
    bodies = []
    for index, body in enumerate(distances.geometry.geometryObjects):
        if body.parentJoint == 0:
            continue  # an obstacle
        body.geometry.computeLocalAABB()
        box = body.geometry.aabb_local
        bodies.append((index, np.array(np.meshgrid(*zip(box.min_, box.max_, strict=True)))
                       .reshape(3, -1)))

    def reach(q: np.ndarray) -> float:
        distances.clear(q, 0.0, 0.0)  # places the bodies at q
        p = np.array(point(q))
        radii = []
        for index, corners in bodies:
            placement = distances.geometry_data.oMg[index]
            placed = placement.rotation @ corners + placement.translation[:, None]
            radii.append(np.hypot(*(placed[:2] - p[:, None])).max())
        return float(max(radii))

    return reach


def _turn_drive_turn(robot: Robot, q: np.ndarray, first_invalid: FirstInvalid,
                     distances: ObstacleDistances | None, resolution: float, rates: Rates,
                     shortcuts: int, rng: np.random.Generator
                     ) -> tuple[float, int | None, np.ndarray]:
    """The shortcut turn–drive–turn polyline of the path q: its estimated time
    (wmm.planning.shortcut.Polyline.duration), its number of legs and its dense configurations;
    (the time at full speed, None, q) if q cannot be made one (a Reeds–Shepp step whose turn in
    place would graze the margin)."""
    arm, motion = list(robot.arm_indices), base_motion(robot)
    reach_at = _reach(distances, robot)
    reach = max(reach_at(state) for state in q[::max(1, len(q) // 20)])
    configurations = Configurations(motion, q[0], arm)
    cutter = Shortcutter(first_invalid, configurations, reach, resolution)
    points = configurations.points(q)
    try:
        line = polyline_from_path(cutter, points, q[:, arm], q[:, 2], spacing=0.25)
    except ValueError:
        return _full_speed_time(robot, q, rates), None, q
    line = shortcut(cutter, line, rates, shortcuts, rng)
    return line.duration(rates), len(line.points) - 1, cutter.dense(line)
