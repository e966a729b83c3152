"""The controller a scenario asks for, built in one place.

Innermost first:

1. the APF law, PD plus gravity (wmm.control.apf, eq. 17–19), with its null-space terms;
2. with ``[[obstacles]]``: FIRAS repulsion on the control bodies, optionally a vortex field
   (wmm.control.obstacle_apf), recording ``clearance``;
3. with ``[limits]``: the QP that keeps τ within torque, speed, joint-range and (with
   obstacles) distance barriers (wmm.control.limits, wmm.control.distance_barrier), recording
   ``qp_slack`` and reporting its statistics to summary.json.

The result is one :class:`~wmm.control.controller.Controller`; what it records and reports
travels with it (``recorders()``, ``report()``), so ``simulate`` needs nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from wmm.control.controller import Controller
from wmm.model.robot import Robot

if TYPE_CHECKING:
    from wmm.scenario.scenario import Scenario


def scenario_controller(robot: Robot, scenario: Scenario) -> Controller:
    """Wrap the scenario's APF law as its sections ask (see the module docstring)."""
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
