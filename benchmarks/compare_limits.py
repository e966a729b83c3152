"""Plain APF, APF with clipped torques, APF + limit QP on the paper's scenario with [limits].

Prints a Markdown table (docs/limits.md): success (within the goal tolerance at the end and
after), time to goal, the worst excess over each kind of limit along the samples, the peak
|τ| per input, and the RHS evaluations. The limits are wmm.limits.PAPER_LIMITS unless a
scenario file with a [limits] section is given.

Usage: python benchmarks/compare_limits.py [SCENARIO.toml]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

import wmm
from wmm.limits import LimitedController, violations
from wmm.results import time_to_goal
from wmm.robot import Robot, Terms
from wmm.scenario import load_scenario, parse_scenario
from wmm.simulate import Controller, simulate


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
    args = parser.parse_args()
    robot = wmm.load_paper_robot()
    scenario = (load_scenario(args.scenario, robot) if args.scenario
                else parse_scenario({"limits": {}}, robot, "the paper's scenario with limits"))
    if scenario.limits is None:
        raise SystemExit("the scenario has no [limits] section")
    limits, nominal = scenario.limits, scenario.controller()
    q0 = scenario.start_configuration(robot)
    controllers = {
        "APF": nominal,
        "APF, clipped τ": ClippedController(nominal, limits.torque),
        "APF + QP": LimitedController(nominal, robot, limits),
    }
    groups = {"torque": ("tau_",), "speed": ("v1", "v2", "rate_"), "position": ("_range",)}
    print(f"Scenario: {scenario.source}; t_final = {scenario.options.t_final:g} s, "
          f"{scenario.options.method} rtol {scenario.options.rtol:g}.\n")
    print("| controller | success | time to goal (s) | worst torque excess (N m) "
          "| worst speed excess (m/s, rad/s) | worst range excess (rad) "
          "| peak abs τ: r, l, θ1, θ2 (N m) | RHS evaluations |")
    print("|---|---|---|---|---|---|---|---|")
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
        goal = f"yes | {reached:.1f}" if reached is not None else "no | —"
        print(f"| {name} | {goal} | {excess['torque']:.3g} | {excess['speed']:.3g} "
              f"| {excess['position']:.3g} | {peak} | {run.rhs_evaluations} |")
        if isinstance(controller, LimitedController):
            stats = controller.statistics
            footer = (f"\nAPF + QP: the QP ran in {stats.solves} of {stats.evaluations} torque "
                      f"evaluations; slack needed in {stats.slack_evaluations} (max "
                      f"{stats.max_slack:.1e}); proxsuite failures {stats.failures}.")
    print(footer)


if __name__ == "__main__":
    main()
