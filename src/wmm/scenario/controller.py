"""The controller a scenario asks for, built in one place.

Innermost first:

1. the APF law, PD plus gravity (wmm.control.apf, eq. 17–19), with its null-space terms;
2. with ``[[obstacles]]``: FIRAS repulsion on the control bodies, optionally a vortex field
   (wmm.control.obstacle_apf), recording ``clearance``;
3. with ``[limits]``: the QP that keeps τ within torque, speed, joint-range and (with
   obstacles) distance barriers (wmm.control.limits, wmm.control.distance_barrier), recording
   ``qp_slack`` and reporting its statistics to summary.json.

With ``[planner] method = "plan"`` the stack is instead: a goal configuration and a
whole-body OMPL plan to it (wmm.planning), timed within the limits, tracked and then settled by
wmm.control.tracking (wmm.control.holonomic_tracking on an omnidirectional base), inside the
limit QP with the distance barriers — on by default (the robot's default limits when the
scenario has no ``[limits]``). No path within the planning time
raises wmm.planning.roadmap.NoPath (the run's outcome ``no_path``).

The result is one :class:`~wmm.control.controller.Controller`; what it records and reports
travels with it (``recorders()``, ``report()``), so ``simulate`` needs nothing else.
"""

from __future__ import annotations

import dataclasses
import math
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from wmm.control.controller import Controller
from wmm.model.robot import Robot

if TYPE_CHECKING:
    from wmm.scenario.scenario import Scenario


UPRIGHT_EXTRA = 0.01
"""m of static tip margin the plan keeps beyond the centre-of-mass barrier's (limits.com_margin),
so that the barrier acts only when the motion, not the posture, shifts the load."""


def planned_controller(robot: Robot, scenario: Scenario) -> Controller:
    """Plan, time and track (see the module docstring); raises NoPath."""
    from wmm.control.distance_barrier import distance_barrier
    from wmm.control.holonomic_tracking import HolonomicTrackingController
    from wmm.control.limits import LimitedController
    from wmm.control.tracking import TrackingController
    from wmm.planning.base_motion import base_motion
    from wmm.planning.goal import goal_configuration
    from wmm.planning.reference import (
        BarrierPace,
        Reference,
        acceleration_bounds,
        time_parameterize,
    )
    from wmm.planning.roadmap import NoPath, Plan, plan_path
    from wmm.planning.shortcut import Rates
    from wmm.planning.waiting import Blocked, wait_for_moving
    from wmm.scenario.limits import parse_limits
    from wmm.world.obstacles import World
    from wmm.world.proximity import ObstacleDistances

    planner, world = scenario.planner, scenario.world
    limits = scenario.limits if scenario.limits is not None else parse_limits({}, robot)
    upright = None
    if robot.support is not None:  # stand: the plan by a static margin, the run by the barrier
        limits = dataclasses.replace(limits, hold_com=True)
        upright = limits.com_margin + UPRIGHT_EXTRA
    q0 = scenario.start_configuration(robot)
    resting = world.at_rest()
    goal = goal_configuration(robot, resting, scenario.goal_X, q0, planner.margin,
                              upright=upright)
    speed, holonomic = planner.speed_fraction * limits.speed, base_motion(robot).holonomic
    rates = Rates(speed[0], speed[robot.base_columns - 1], speed[robot.base_columns:],
                  planner.accel_fraction * float(acceleration_bounds(robot, q0, limits.torque)[0]),
                  float(speed[1]) if holonomic else None)
    def plan_from(q: np.ndarray, margin: float) -> Plan:
        return plan_path(robot, resting, q, goal.q, margin, planner.plan_time,
                         turning_radius=planner.turning_radius, rates=rates, upright=upright,
                         trees=planner.trees)

    plan = plan_from(q0, planner.margin)

    standing = World(tuple(o for o in world.obstacles if not o.moving))
    pace = None
    if standing.obstacles:  # the moving ones are left to the waits
        fixed = ObstacleDistances(robot, standing)
        pace = BarrierPace(lambda q: fixed.distances(q, 0.0), limits.alpha_position[0],
                           limits.distance_margin)

    def timed(path: np.ndarray, stops: list[int]) -> Reference:
        return time_parameterize(robot, path, limits.speed, limits.torque,
                                 planner.speed_fraction, planner.accel_fraction, stops, pace,
                                 limits.alpha_speed if holonomic else None)

    reference = timed(plan.q, [])
    waiting: dict[str, Any] = {}
    if world.moving:  # the knots of reference.q: its zero steps are already dropped
        moving = ObstacleDistances(robot, World(tuple(o for o in world.obstacles if o.moving)))
        retime = partial(timed, reference.q)
        try:
            reference, waits = wait_for_moving(reference, retime, moving, planner.margin)
            waiting = {"waits": [[t, wait] for t, wait in waits]}
        except Blocked as exc:
            waiting = {"waits": None, "waits_message": str(exc)}

    def replanned(q: np.ndarray) -> Reference | None:
        """A plan from q, held where the first plan's margin may not hold: it keeps 0.9 of q's
        clearance if that is less (the distance barriers still keep theirs)."""
        margin = planner.margin
        if resting.obstacles:
            margin = min(margin, 0.9 * ObstacleDistances(robot, resting).clearance(q, 0.0))
        try:
            return timed(plan_from(q, margin).q, [])
        except NoPath:
            return None

    distances = ObstacleDistances(robot, world) if world.obstacles else None
    tracker = HolonomicTrackingController if holonomic else TrackingController
    tracking = tracker(robot, reference, scenario.apf(), distances=distances,
                                  replanner=replanned, replan_after=(
                                      math.inf if planner.replan_after is None
                                      else planner.replan_after), plan={
        "planning_time_s": plan.planning_time, "validity_checks": plan.checks,
        "path_points": len(plan.q), "path_legs": plan.legs, "trees": plan.trees,
        "stowed": plan.stowed, **waiting,
        "goal_configuration": goal.q.tolist(), "goal_clearance_m": goal.clearance,
        "margin_m": planner.margin})
    barriers = [] if distances is None else [distance_barrier(distances, limits)]
    return LimitedController(tracking, robot, limits, barriers)


def planned_path(controller: Controller) -> np.ndarray | None:
    """The planned configurations q_k of a planned stack (for the viewer), else None."""
    from wmm.control.tracking import TrackingController

    while not isinstance(controller, TrackingController):
        inner = getattr(controller, "nominal", None)
        if inner is None:
            return None
        controller = inner
    return controller.reference.q


def scenario_controller(robot: Robot, scenario: Scenario) -> Controller:
    """Wrap the scenario's APF law as its sections ask (see the module docstring)."""
    if scenario.planner.method == "plan":
        return planned_controller(robot, scenario)
    controller: Controller = scenario.apf()
    barriers = []
    if scenario.world.obstacles:
        from wmm.control.obstacle_apf import ObstacleAPFController

        avoiding = ObstacleAPFController.create(robot, scenario.world, scenario.planner,
                                                scenario.apf())
        controller = avoiding
        if scenario.limits is not None:
            from wmm.control.distance_barrier import distance_barrier

            barriers.append(distance_barrier(avoiding.distances, scenario.limits))
    if scenario.limits is not None:
        from wmm.control.limits import LimitedController

        controller = LimitedController(controller, robot, scenario.limits, barriers)
    return controller
