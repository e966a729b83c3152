"""The reach as a shooting problem, solved by crocoddyl's box-FDDP, and the solver's report.

Over the horizon T = N dt: N running nodes and one terminal node (wmm.optimal.action), from
x0 = (q0, v0), minimising Σ ℓ(x_k, τ_k) + ℓ_T(x_N) (wmm.optimal.costs) subject to the RK4 step
of the reduced dynamics and |τ_k| ≤ τ̄ (box-FDDP: the box held in the backward pass' QP, the
line search projecting τ on it). The guess is rest at x0 held by gravity compensation,
τ_g = (Sᵀ B)⁻¹ Sᵀ G(q0) (the MPC, wmm.optimal.mpc, warm-starts from its previous plan instead).

Bounds that cannot even hold the start against gravity (|τ_g| > τ̄) make the problem infeasible
before any iteration: an :class:`~wmm.errors.InputError` says which joint and by how much.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import crocoddyl
import numpy as np

from wmm.errors import InputError
from wmm.model.robot import Robot
from wmm.optimal.action import NodeModel
from wmm.optimal.costs import NodeCost
from wmm.optimal.dynamics import ReducedDynamics
from wmm.output.results import column_names
from wmm.scenario.limits import parse_limits
from wmm.scenario.optimal_control import OptimalControlOptions
from wmm.scenario.scenario import Scenario


def holding_torque(robot: Robot, q: np.ndarray) -> np.ndarray:
    """τ_g = (Sᵀ B)⁻¹ Sᵀ G(q): the torque that holds q at rest."""
    return robot.reduced_input_inverse @ (robot.null_space(q).T @ robot.gravity(q))


def check_bounds(robot: Robot, bound: np.ndarray, q0: np.ndarray) -> None:
    """τ̄ finite, positive, and enough to hold q0 against gravity (else a one-line InputError)."""
    names = column_names(robot, {"tau": np.zeros((1, robot.n_reduced))})
    if bound.shape != (robot.n_reduced,) or not np.all(np.isfinite(bound)) or bound.min() <= 0:
        raise InputError("optimal control needs a finite positive torque bound for every input "
                         f"({', '.join(names)}): set [limits] torque")
    need = np.abs(holding_torque(robot, q0))
    worst = int(np.argmax(need / bound))
    if need[worst] > bound[worst]:
        raise InputError(f"the torque bounds are infeasible: holding the start against gravity "
                         f"needs |{names[worst]}| = {need[worst]:.4g} > bound {bound[worst]:.4g} "
                         "(N m; N on a prismatic joint)")


@dataclass(frozen=True)
class Reach:
    """What to solve: the robot, start state, goal X_d (eq. 5), torque bounds and options."""

    robot: Robot
    x0: np.ndarray
    goal: np.ndarray
    bound: np.ndarray
    options: OptimalControlOptions

    def running_cost(self) -> NodeCost:
        options = self.options
        return NodeCost(self.goal, options.task, options.velocity, options.torque, self.bound,
                        options.dt)

    def terminal_cost(self) -> NodeCost:
        options = self.options
        return NodeCost(self.goal, options.terminal_task, options.terminal_velocity, 0.0,
                        self.bound)

    def problem(self, horizon: float) -> crocoddyl.ShootingProblem:
        """The shooting problem over ``horizon`` seconds from the start."""
        dynamics = ReducedDynamics(self.robot)
        nodes = self.options.nodes_in(horizon)
        running, terminal = self.running_cost(), self.terminal_cost()
        return crocoddyl.ShootingProblem(
            np.array(self.x0, dtype=float), [NodeModel(dynamics, running, self.bound)] * nodes,
            NodeModel(dynamics, terminal, self.bound))

    def guess(self, nodes: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Rest at the start under gravity compensation, over ``nodes`` intervals."""
        x0 = self.x0
        tau = np.clip(holding_torque(self.robot, x0[:self.robot.nq]), -self.bound, self.bound)
        return [x0.copy() for _ in range(nodes + 1)], [tau.copy() for _ in range(nodes)]


def scenario_reach(robot: Robot, scenario: Scenario, horizon: float | None = None) -> Reach:
    """The scenario's reach: its start (at rest), goal, [optimal_control] options (``horizon``
    replacing T) and torque bounds ([limits] torque, else the robot's defaults), all checked."""
    options = scenario.optimal_control.with_horizon(horizon)
    limits = scenario.limits if scenario.limits is not None else parse_limits({}, robot)
    q0 = scenario.start_configuration(robot)
    check_bounds(robot, limits.torque, q0)
    return Reach(robot, np.concatenate((q0, np.zeros(robot.n_reduced))), scenario.goal_X,
                 np.array(limits.torque, dtype=float), options)


@dataclass
class Solution:
    """The optimized trajectory: node times, states x_k = (q, v), held torques, the report."""

    t: np.ndarray
    xs: np.ndarray
    us: np.ndarray
    report: dict[str, Any]
    solver: crocoddyl.SolverBoxFDDP


def solve(reach: Reach) -> Solution:
    """Solve the reach over its horizon from its start, from the rest guess."""
    options = reach.options
    problem = reach.problem(options.horizon)
    nodes = problem.T
    xs, us = reach.guess(nodes)
    solver = crocoddyl.SolverBoxFDDP(problem)
    started = time.perf_counter()
    converged = solver.solve(xs, us, options.iterations, False)
    wall = time.perf_counter() - started
    us_out = np.array(solver.us)
    excess = float(np.max(np.abs(us_out) - reach.bound, initial=0.0))
    report = {
        "solver": "crocoddyl box-FDDP",
        "horizon_s": float(options.horizon),
        "dt_s": options.dt,
        "nodes": nodes,
        "iterations": int(solver.iter),
        "converged": bool(converged),
        "cost": float(solver.cost),
        "stopping_criterion": float(solver.stop),
        "feasible": bool(solver.isFeasible),
        "dynamic_gap": float(solver.ffeas),
        "max_torque_bound_excess_Nm": excess,
        "solve_wall_time_s": wall,
    }
    return Solution(np.arange(nodes + 1) * options.dt, np.array(solver.xs), us_out, report,
                    solver)
