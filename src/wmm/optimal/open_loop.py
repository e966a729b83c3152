"""The optimal torques replayed in wmm's own simulator: open loop, and with the solver's gains.

The solution holds τ_k over [t_k, t_k + dt) (wmm.optimal.action). :class:`ReplayController`
gives the simulator exactly that, a function of time alone (open loop), so ``simulate``
(DOP853, rtol 1e-9) integrates the same piecewise-constant input with its own adaptive
integrator. Its samples at the node times against the optimized states x_k measure the error of
the RK4 node step: of order dt⁴ (halving dt divides it by 16, tests/test_optimal.py) — but only
as long as the motion is stable. The paper's robot starts with its arm link raised 60°
(θ2), an inverted pendulum on that joint: ∂f/∂x at the start has the eigenvalue
λ = +2.62 s⁻¹ (e-folding in 0.38 s), so any difference, the integrator's included, grows by
e^(λ t), and no open-loop replay of a 20 s reach can stay on the optimized path
(docs/optimal_control.md states it).

What a robot would run instead is the solution with its feedback: box-FDDP's Riccati gains K_k
(``solver.K``, zero where the box binds) around the optimized path,

    τ(t, x) = clip(τ_k − K_k (x − x_ref(t)), −τ̄, τ̄)

(``gains`` given), still a function of (t, x) only, so any integrator runs it. Between nodes
x_ref is the cubic Hermite curve through x_k and x_{k+1} with the slopes f(x_k, τ_k) and
f(x_{k+1}, τ_k) (wmm.optimal.dynamics): it follows the RK4 step within O(dt⁴), so on the
optimized path the feedback is nearly zero (a straight line between nodes would be off by
O(dt²), which the gains, large near the end, would turn into needless torque). ``wmm optimize``
writes that replay's files, and reports both replays (:func:`replay_error`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from wmm.model.robot import Robot, Terms
from wmm.optimal.costs import NodeCost
from wmm.optimal.dynamics import ReducedDynamics
from wmm.optimal.problem import Solution, scenario_reach, solve
from wmm.scenario.scenario import Scenario
from wmm.simulation.simulate import SimulationResult, simulate


@dataclass(frozen=True)
class ReplayController:
    """τ(t) = τ_k for t_k ≤ t < t_k + dt (the last τ held beyond the horizon), with the gains'
    feedback if ``gains`` is given: a Controller."""

    us: np.ndarray
    dt: float
    cost: NodeCost
    """The terminal node's cost: its goal and weights give error() and lyapunov()."""
    xs: np.ndarray | None = None
    gains: np.ndarray | None = None
    """K_k, (N × nu × nx); None: open loop."""
    slopes: np.ndarray | None = None
    """(N × 2 × nx): f(x_k, τ_k) and f(x_{k+1}, τ_k), the Hermite slopes of x_ref."""

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        position = max(terms.t / self.dt, 0.0)
        index = min(math.floor(position + 1e-9), len(self.us) - 1)
        if self.gains is None or self.xs is None or self.slopes is None:
            return self.us[index].copy()
        s = min(position - index, 1.0)
        start, end = self.slopes[index] * self.dt
        reference = ((2 * s**3 - 3 * s**2 + 1) * self.xs[index] + (s**3 - 2 * s**2 + s) * start
                     + (3 * s**2 - 2 * s**3) * self.xs[index + 1] + (s**3 - s**2) * end)
        feedback = self.gains[index] @ (np.concatenate((terms.q, terms.v)) - reference)
        bound = self.cost.torque_scale
        return np.clip(self.us[index] - feedback, -bound, bound)

    def lyapunov(self, terms: Terms) -> float:
        return self.cost.monitored(terms)

    def error(self, X: np.ndarray) -> np.ndarray:
        return self.cost.goal - X


def replay_error(robot: Robot, arrays: dict[str, np.ndarray], t: np.ndarray,
                 xs: np.ndarray) -> dict[str, Any]:
    """A replay's samples against the optimized states at the node times t (summary.json's
    ``open_loop_replay``, ``feedback_replay``): the largest |q|, |v| and end-effector position
    differences, and the first node time where the state differs by more than 1 mm."""
    rows = np.searchsorted(arrays["t"], t - 1e-9)
    if rows.max(initial=0) >= len(arrays["t"]) or not np.allclose(arrays["t"][rows], t,
                                                                  rtol=0, atol=1e-9):
        return {"compared": False, "reason": "the replay stopped before the horizon"}
    nq = robot.nq
    position = np.array([robot.task(x[:nq])[:3] for x in xs])
    state_error = np.abs(np.hstack((arrays["q"][rows], arrays["v"][rows])) - xs).max(axis=1)
    beyond = np.flatnonzero(state_error > 1e-3)
    return {
        "compared": True,
        "nodes": len(t),
        "first_time_state_error_above_1mm_s": float(t[beyond[0]]) if len(beyond) else None,
        "max_q_error": float(np.abs(arrays["q"][rows] - xs[:, :nq]).max()),
        "max_v_error": float(np.abs(arrays["v"][rows] - xs[:, nq:]).max()),
        "max_ee_position_error_m": float(np.linalg.norm(arrays["X"][rows, :3] - position,
                                                        axis=1).max()),
    }


@dataclass
class Optimized:
    """A solved reach and its feedback replay: what ``wmm optimize`` writes (wmm.run)."""

    solution: Solution
    controller: ReplayController
    result: SimulationResult
    report: dict[str, Any]
    """summary.json entries: ``optimal_control`` (the solver's report), ``open_loop_replay``
    and ``feedback_replay`` (replay_error)."""


def optimize(robot: Robot, scenario: Scenario, horizon: float | None = None,
             progress: Callable[[float, float], None] | None = None) -> Optimized:
    """Solve the scenario's reach over ``horizon`` (default: its [optimal_control] horizon)
    and replay it in ``simulate`` (DOP853, the scenario's tolerances, sampled at the node
    times), open loop and with the solver's gains; ``progress`` follows the latter."""
    reach = scenario_reach(robot, scenario, horizon)
    solution = solve(reach)
    options, cost = reach.options, reach.terminal_cost()
    sim_options = replace(scenario.options, t_final=options.horizon, sample_dt=options.dt,
                          method="DOP853")
    q0, v0 = reach.x0[:robot.nq], reach.x0[robot.nq:]
    open_loop = simulate(robot, ReplayController(solution.us, options.dt, cost), q0, v0,
                         options=sim_options)
    dynamics = ReducedDynamics(robot)
    data = dynamics.create_data()
    slopes = np.array([[dynamics.calc(data, solution.xs[k], tau).copy(),
                        dynamics.calc(data, solution.xs[k + 1], tau).copy()]
                       for k, tau in enumerate(solution.us)])
    controller = ReplayController(solution.us, options.dt, cost, solution.xs,
                                  np.array(solution.solver.K), slopes)
    result = simulate(robot, controller, q0, v0, options=sim_options, progress=progress)
    report = {"optimal_control": solution.report,
              "open_loop_replay": replay_error(robot, open_loop.arrays, solution.t,
                                               solution.xs),
              "feedback_replay": replay_error(robot, result.arrays, solution.t, solution.xs)}
    return Optimized(solution, controller, result, report)
