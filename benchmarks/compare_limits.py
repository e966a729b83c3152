"""Plain APF, APF with clipped torques, APF + limit QP on the paper's scenario with [limits].

Prints a Markdown table (docs/limits.md): success (within the goal tolerance from some time to the
end; "collided" if any sample has negative clearance), time to goal, the worst excess over each kind
of limit along the samples, the peak |τ| per input, the minimum clearance to obstacles and the RHS
evaluations. The limits are wmm.scenario.limits.PAPER_LIMITS unless a scenario file with a [limits]
section is given; ``--ball`` adds a ball of radius 0.25 m on the paper's end-effector path. With
obstacles the nominal law is the obstacle APF (wmm.control.obstacle_apf) and the QP adds the
distance barriers (wmm.control.distance_barrier); two more rows show the attractive APF without
repulsion, alone and with the QP (the barriers alone keep it off the obstacles).

Usage: python benchmarks/compare_limits.py [SCENARIO.toml | --ball]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

import wmm
from wmm.control.controller import Controller
from wmm.control.distance_barrier import distance_barrier
from wmm.control.limits import LimitedController, violations
from wmm.control.obstacle_apf import ObstacleAPFController
from wmm.model.robot import Robot, Terms
from wmm.output.results import time_to_goal
from wmm.scenario.scenario import load_scenario, parse_scenario
from wmm.simulation.simulate import simulate
from wmm.world.proximity import ObstacleDistances

BALL = {"shape": "sphere", "size": [0.25], "position": [1.75, 2.2, 2.4]}


@dataclass(frozen=True)
class ClippedController:
    """The nominal torque saturated to the torque box: what motors do to an unaware law."""

    nominal: Controller
    torque_limit: np.ndarray

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        return np.clip(self.nominal.torque(robot, terms), -self.torque_limit, self.torque_limit)

    def lyapunov(self, terms: Terms) -> float:
        return self.nominal.lyapunov(terms)

    def error(self, X: np.ndarray) -> np.ndarray:
        return self.nominal.error(X)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenario", nargs="?")
    parser.add_argument("--ball", action="store_true", help="add a ball on the path")
    args = parser.parse_args()
    robot = wmm.load_paper_robot()
    raw = {"limits": {}, **({"obstacles": [BALL]} if args.ball else {})}
    scenario = (load_scenario(args.scenario, robot) if args.scenario
                else parse_scenario(raw, robot, "the paper's scenario with limits"
                                    + (" and a ball" if args.ball else "")))
    if scenario.limits is None:
        raise SystemExit("the scenario has no [limits] section")
    limits, nominal, barriers = scenario.limits, scenario.apf(), []
    distances = ObstacleDistances(robot, scenario.world)
    if scenario.world.obstacles:
        if scenario.world.moving:
            raise SystemExit("static obstacles only")
        nominal = ObstacleAPFController.create(robot, scenario.world, scenario.planner, nominal)
        barriers = [distance_barrier(nominal.distances, limits)]
    q0 = scenario.start_configuration(robot)
    controllers = {
        "APF": nominal,
        "APF, clipped τ": ClippedController(nominal, limits.torque),
        "APF + QP": LimitedController(nominal, robot, limits, barriers),
    }
    if scenario.world.obstacles:  # the barriers alone, without the repulsion
        attractive = scenario.apf()
        controllers["attractive APF only"] = attractive
        controllers["attractive APF + QP"] = LimitedController(
            attractive, robot, limits, [distance_barrier(ObstacleDistances(robot, scenario.world),
                                                         limits)])
    groups = {"torque": ("tau_",), "speed": ("v1", "v2", "rate_"), "position": ("_range",)}
    print(f"Scenario: {scenario.source}; t_final = {scenario.options.t_final:g} s, "
          f"{scenario.options.method} rtol {scenario.options.rtol:g}.\n")
    print("| controller | success | time to goal (s) | worst torque excess (N m) "
          "| worst speed excess (m/s, rad/s) | worst range excess (rad) "
          "| peak abs τ: r, l, θ1, θ2 (N m) | min clearance (m) | RHS evaluations |")
    print("|---|---|---|---|---|---|---|---|---|")
    footer = ""
    for name, controller in controllers.items():
        run = simulate(robot, controller, q0, options=scenario.options)
        a = run.arrays
        reached = time_to_goal(a["t"], a["X"], scenario.goal_X, scenario.options.goal_tolerance)
        worst = violations(robot, limits, a)
        excess = {group: max((v for k, v in worst.items()
                              if any(k.startswith(m) or k.endswith(m) for m in marks)),
                             default=0.0)
                  for group, marks in groups.items()}
        peak = ", ".join(f"{x:.2f}" for x in np.abs(a["tau"]).max(axis=0))
        lowest = min((distances.clearance(q, 0.0) for q in a["q"]), default=np.inf)
        clearance = f"{lowest:.3f}" if scenario.world.obstacles else "—"
        goal = f"yes | {reached:.1f}" if reached is not None else "no | —"
        if lowest <= 0:
            goal = f"collided | {reached:.1f}" if reached is not None else "collided | —"
        print(f"| {name} | {goal} | {excess['torque']:.3g} | {excess['speed']:.3g} "
              f"| {excess['position']:.3g} | {peak} | {clearance} | {run.rhs_evaluations} |")
        if isinstance(controller, LimitedController):
            stats = controller.statistics
            footer += (f"\n{name}: the QP ran in {stats.solves} of {stats.evaluations} torque "
                      f"evaluations; slack needed in {stats.slack_evaluations} (max "
                      f"{stats.max_slack:.1e}); solver failures {stats.failures}.")
    print(footer)


if __name__ == "__main__":
    main()
