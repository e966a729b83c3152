"""Receding-horizon (MPC) control on the reduced model: a Controller for ``simulate``.

Every period 1/rate (optimal_control.mpc_rate, Hz) the controller solves the reach of
wmm.optimal.problem over the receding horizon H (optimal_control.mpc_horizon) from the state it
is given, with at most mpc_iterations box-FDDP iterations, warm-started from its previous plan
shifted by one period (the last node repeated); the first solve, from rest under gravity
compensation, may take optimal_control.iterations. Until the next period it applies that plan's
torques as the solver holds them, τ_k over [t_k, t_k + dt): a zero-order hold at the node
rate, within the bounds. The state a period starts from is the integrator's state at its first
evaluation at or after the period's start: run it with the fixed-step ``rk4`` method, its step
dividing dt (with it, the last stage of the step ending at the period's start, within O(h²)
of the sampled state); an adaptive method's rejected steps could make a trial state the one
solved from.

A push (a velocity kick) is a second ``simulate`` from the kicked state with
``time_offset`` set to the time of the push: the plan and its warm start carry on.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import crocoddyl
import numpy as np

from wmm.model.robot import Robot, Terms
from wmm.optimal.problem import Reach


class MPCController:
    """The reach re-solved every 1/rate seconds over a receding horizon (a Controller)."""

    def __init__(self, reach: Reach, time_offset: float = 0.0):
        options = reach.options
        self.reach, self.time_offset = reach, time_offset
        self.rate, self.horizon = options.mpc_rate, options.mpc_horizon
        self.iterations = options.mpc_iterations
        self.shift = options.nodes_in(1.0 / self.rate, "1 / mpc_rate")
        self.problem = reach.problem(self.horizon)
        self.solver = crocoddyl.SolverBoxFDDP(self.problem)
        self._cost = reach.terminal_cost()
        self._period: int | None = None
        self._start = 0.0
        self._plan = np.zeros((0, reach.robot.n_reduced))
        self._warm = reach.guess(self.problem.T)
        self.statistics = {"solves": 0, "iterations": 0, "not_converged": 0,
                           "max_solve_time_s": 0.0, "solve_time_s": 0.0}

    def _solve(self, x: np.ndarray, period: int) -> None:
        previous = self._period
        xs, us = self._warm
        if previous is not None and period > previous:
            steps = min((period - previous) * self.shift, len(us) - 1)
            xs = [*xs[steps:], *[xs[-1]] * steps]
            us = [*us[steps:], *[us[-1]] * steps]
        self.problem.x0 = x
        started = time.perf_counter()
        iterations = self.iterations if previous is not None else self.reach.options.iterations
        converged = self.solver.solve([x, *xs[1:]], list(us), iterations, False)
        elapsed = time.perf_counter() - started
        stats = self.statistics
        stats["solves"] += 1
        stats["iterations"] += int(self.solver.iter)
        stats["not_converged"] += not converged
        stats["solve_time_s"] += elapsed
        stats["max_solve_time_s"] = max(stats["max_solve_time_s"], elapsed)
        self._warm = (list(self.solver.xs), list(self.solver.us))
        self._plan = np.array(self.solver.us)
        self._period, self._start = period, period / self.rate

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        t = terms.t + self.time_offset
        period = math.floor(t * self.rate + 1e-9)
        if period != self._period:
            self._solve(np.concatenate((terms.q, terms.v)), period)
        index = math.floor((t - self._start) / self.reach.options.dt + 1e-9)
        return self._plan[min(max(index, 0), len(self._plan) - 1)].copy()

    def lyapunov(self, terms: Terms) -> float:
        return self._cost.monitored(terms)

    def error(self, X: np.ndarray) -> np.ndarray:
        return self.reach.goal - X

    def report(self, robot: Robot, arrays: Mapping[str, np.ndarray]) -> dict[str, Any]:
        """summary.json's ``mpc``: the rate, horizon, and the solves' counts and times."""
        stats = self.statistics
        return {"mpc": {"rate_hz": self.rate, "horizon_s": self.horizon,
                        "iterations_per_solve": self.iterations, **stats,
                        "mean_solve_time_s": stats["solve_time_s"] / max(stats["solves"], 1)}}
