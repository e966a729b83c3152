"""Input limits: a QP that keeps any nominal controller within torque, speed and joint limits.

The paper bounds the platform speeds, |v1| ≤ V_max and |v2| ≤ W_max (eq. 4), but its law
(eq. 19) ignores them; motors also saturate and joints have ranges. Each control step solves,
in τ and a slack δ ≥ 0 (one per barrier row)::

    min  ½ (τ − τ_nom)ᵀ W (τ − τ_nom) + ρ 1ᵀδ + ½ ε δᵀδ
    s.t. |τ_i| ≤ τ_max,i                                   (hard: what the motors can give)
         â_k τ + δ_k ≥ b̂_k                                  (barrier rows, normalized ‖â_k‖ = 1)

Metric. The reduced dynamics (wmm.dynamics.reduced) give v̇ = P τ + v̇₀ with P = (SᵀMS)⁻¹ SᵀB and
v̇₀ = −(SᵀMS)⁻¹ Sᵀh. Measuring the change of acceleration in the kinetic-energy metric SᵀMS
(Gauss' principle of least constraint) gives ‖v̇ − v̇_nom‖²_{SᵀMS} = ‖τ − τ_nom‖²_W with
W = (SᵀB)ᵀ (SᵀMS)⁻¹ (SᵀB): symmetric positive definite (SᵀB is invertible, wmm.model.base), and
unit-consistent across wheel and joint torques, unlike ‖τ − τ_nom‖².

Barriers (wmm.control.barriers): speed limits (relative degree 1), joint ranges and obstacle
distances (relative degree 2, higher-order CBFs), each a set of rows linear in v̇, hence in τ.

Infeasibility. The barrier rows may conflict with the torque box (a bound that the motors
cannot hold); the slack keeps the QP feasible. The penalty ρ 1ᵀδ is exact: δ = 0 whenever the
hard problem is feasible with multipliers below ρ, so a nonzero slack flags a real conflict
(counted in ``QPStatistics``); ε δᵀδ only makes the Hessian definite.

If τ_nom already satisfies every row it is the unique optimum (cost 0) and is returned as is,
without a solve: the limited loop equals the nominal one away from the constraints. Otherwise
proxsuite's dense ProxQP solves it, initialized once, then updated and warm-started from
the previous solution.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from proxsuite import proxqp

from wmm.control.barriers import Barrier, PositionBarrier, SpeedBarrier, joint_range_measure
from wmm.control.controller import Controller, Recorder, controller_recorders, controller_report
from wmm.dynamics.reduced import solve_spd
from wmm.model.robot import Robot, Terms

SLACK_TOLERANCE = 1e-7
"""A slack above this (in N m, rows normalized) counts as a violated barrier."""
QP_TOLERANCE = 1e-10
"""proxsuite's absolute tolerance (eps_rel = 0)."""
_ACTIVE = 1e-9
"""A constraint whose proxsuite multiplier exceeds this is taken as active when polishing."""
_FEASIBLE = 1e-12
"""Relative round-off allowed when verifying a polished solution."""
_EPSILON = 1e-6
"""Quadratic weight on the slack, relative to ρ, making the Hessian definite."""


@dataclass(frozen=True)
class Limits:
    """Validated limits, SI units: |τ_i| ≤ torque_i, |v_k| ≤ speed_k, lo_j ≤ q_j ≤ hi_j."""

    torque: np.ndarray
    speed: np.ndarray
    position: Mapping[int, tuple[float, float]]
    alpha_speed: float
    alpha_position: tuple[float, float]
    slack_penalty: float
    distance_margin: float = 0.05
    """m: h = ρ − margin for obstacle distances (wmm.control.distance_barrier), if any."""

    def barriers(self) -> list[Barrier]:
        """The speed barrier and the joint-range barrier (those with any finite bound)."""
        out: list[Barrier] = []
        if np.isfinite(self.speed).any():
            out.append(SpeedBarrier(self.speed, self.alpha_speed))
        if self.position:
            index = np.array(sorted(self.position))
            lower, upper = (np.array([self.position[j][side] for j in index]) for side in (0, 1))
            out.append(PositionBarrier(joint_range_measure(index, lower, upper),
                                       2 * len(index), self.alpha_position))
        return out


@dataclass
class QPStatistics:
    """Counts over every torque evaluation (right-hand sides and samples alike)."""

    evaluations: int = 0
    solves: int = 0
    """Evaluations where τ_nom broke a barrier or the torque box, so the QP ran."""
    slack_evaluations: int = 0
    """Evaluations where some slack exceeded SLACK_TOLERANCE: a barrier could not be held."""
    max_slack: float = 0.0
    failures: int = 0
    """Solves proxsuite did not report as solved (the returned τ is still clipped to the box)."""

    def as_dict(self) -> dict[str, float | int]:
        """For summary.json."""
        return dict(vars(self))


@dataclass(frozen=True)
class LimitQP:
    """The QP at one state, in τ: min ½ (τ − τ_nom)ᵀ W (τ − τ_nom) s.t. A τ ≥ b, |τ| ≤ τ_max."""

    W: np.ndarray
    A: np.ndarray
    b: np.ndarray


def limit_qp(robot: Robot, terms: Terms, barriers: Sequence[Barrier]) -> LimitQP:
    """W = (SᵀB)ᵀ (SᵀMS)⁻¹ SᵀB and the barrier rows a v̇ + b ≥ 0 as â τ ≥ b̂, ‖â_k‖ = 1."""
    reduced_input = robot.reduced_input_matrix()
    P = solve_spd(terms.reduced_mass, reduced_input)
    vdot0 = -solve_spd(terms.reduced_mass, terms.S.T @ terms.h)
    W = reduced_input.T @ P
    n = robot.n_reduced
    rows = [barrier.rows(robot, terms) for barrier in barriers]
    a = np.vstack([r[0] for r in rows]) if rows else np.zeros((0, n))
    b = np.concatenate([r[1] for r in rows]) if rows else np.zeros(0)
    A = a @ P
    scale = np.linalg.norm(A, axis=1)
    scale[scale == 0.0] = 1.0
    return LimitQP(0.5 * (W + W.T), A / scale[:, None], -(b + a @ vdot0) / scale)


@dataclass
class Solution:
    """One step's result: the torque, the slack per barrier row, and whether it solved."""

    tau: np.ndarray
    slack: np.ndarray
    solved: bool
    """False if proxsuite did not report success."""
    active: bool
    """Whether τ_nom was infeasible, so that the QP ran."""


class LimitedController:
    """Wraps a nominal controller (the simulate Controller protocol) with the limit QP."""

    def __init__(self, nominal: Controller, robot: Robot, limits: Limits,
                 barriers: Sequence[Barrier] = ()):
        self.nominal, self.limits = nominal, limits
        self.barriers = [*limits.barriers(), *barriers]
        self.statistics = QPStatistics()
        self.last: Solution | None = None
        self._last_terms: Terms | None = None
        n, p = robot.n_reduced, sum(b.size for b in self.barriers)
        self._n, self._p = n, p
        self._qp = proxqp.dense.QP(n + p, 0, p, True)
        self._qp.settings.eps_abs, self._qp.settings.eps_rel = QP_TOLERANCE, 0.0
        # warm start: the previous primal-dual solution with the proximal parameters reset
        # (keeping them too, WARM_START_WITH_PREVIOUS_RESULT, took ~20x more iterations
        # on the paper's run; benchmarks/bench_qp.py)
        self._qp.settings.initial_guess = proxqp.InitialGuess.COLD_START_WITH_PREVIOUS_RESULT
        self._initialized = False
        self._lower_box = np.concatenate((-limits.torque, np.zeros(p)))
        self._upper_box = np.concatenate((limits.torque, np.full(p, np.inf)))
        self._upper = np.full(p, np.inf)
        self._H = np.zeros((n + p, n + p))
        self._H[n:, n:] = _EPSILON * limits.slack_penalty * np.eye(p)
        self._C = np.zeros((p, n + p))
        self._C[:, n:] = np.eye(p)
        self._g = np.zeros(n + p)
        self._g[n:] = limits.slack_penalty

    def error(self, X: np.ndarray) -> np.ndarray:
        """The nominal controller's task error."""
        return self.nominal.error(X)

    def lyapunov(self, terms: Terms) -> float:
        """The nominal controller's Lyapunov function (no longer guaranteed to decrease)."""
        return self.nominal.lyapunov(terms)

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        """τ from the QP (τ_nom itself where it is feasible)."""
        return self.solve(robot, terms).tau

    def solve(self, robot: Robot, terms: Terms) -> Solution:
        """The QP at this state; asked again with the same ``terms`` object, the same answer."""
        if self.last is not None and terms is self._last_terms:
            return self.last
        tau_nominal = self.nominal.torque(robot, terms)
        problem = limit_qp(robot, terms, self.barriers)
        if (np.all(np.abs(tau_nominal) <= self.limits.torque)
                and np.all(problem.A @ tau_nominal >= problem.b)):
            solution = Solution(tau_nominal, np.zeros(self._p), True, False)
        else:
            solution = self._solve_qp(problem, tau_nominal)
        self._record(solution)
        self.last, self._last_terms = solution, terms
        return solution

    def recorders(self) -> dict[str, Recorder]:
        """The nominal controller's records, and ``qp_slack``: the largest slack at the sample
        (the cached solve)."""
        return {**controller_recorders(self.nominal),
                "qp_slack": lambda robot, terms, tau, t: float(
                    self.solve(robot, terms).slack.max(initial=0.0))}

    def report(self, robot: Robot, arrays: Mapping[str, np.ndarray]) -> dict[str, Any]:
        """The ``limits`` entry of summary.json: the bounds (SI), worst excess, QP counts (and
        the nominal controller's entries)."""
        limits = self.limits
        slack = arrays.get("qp_slack", np.zeros(1))
        return {**controller_report(self.nominal, robot, arrays), "limits": {
            "torque": limits.torque.tolist(),
            "speed": [float(c) if np.isfinite(c) else None for c in limits.speed],
            "position": {robot.joint_names[j]: list(r) for j, r in limits.position.items()},
            "max_violation": violations(robot, limits, arrays),
            "slack_samples": int((slack > SLACK_TOLERANCE).sum()),
            "qp": self.statistics.as_dict(),
        }}

    def _solve_qp(self, problem: LimitQP, tau_nominal: np.ndarray) -> Solution:
        n = self._n
        self._H[:n, :n] = problem.W
        self._g[:n] = -problem.W @ tau_nominal
        self._C[:, :n] = problem.A
        if self._initialized:
            self._qp.update(H=self._H, g=self._g, C=self._C, l=problem.b, u=self._upper,
                            l_box=self._lower_box, u_box=self._upper_box)
        else:
            self._qp.init(self._H, self._g, None, None, self._C, problem.b, self._upper,
                          self._lower_box, self._upper_box)
            self._initialized = True
        self._qp.solve()
        solved = self._qp.results.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED
        x = self._polish(problem.b) if solved else None
        if x is None:
            x = self._qp.results.x
        tau = np.clip(x[:n], -self.limits.torque, self.limits.torque)
        return Solution(tau, np.maximum(x[n:], 0.0), bool(solved), True)

    def _polish(self, lower: np.ndarray) -> np.ndarray | None:
        """The exact optimum on proxsuite's active set, if it verifies (else None).

        Rows with a nonzero multiplier z are held as equalities and the KKT system
        H x + g + G_aᵀ μ = 0, G_a x = bound is solved directly; the answer is kept only if it
        is primal feasible and μ has the signs of an optimum. This removes proxsuite's
        ~eps_abs noise, so that within one active set the RHS is smooth to round-off.
        """
        n_var = self._n + self._p
        G = np.vstack((self._C, np.eye(n_var)))
        low = np.concatenate((lower, self._lower_box))
        high = np.concatenate((self._upper, self._upper_box))
        z = self._qp.results.z
        upper_active = z > _ACTIVE
        active = upper_active | (z < -_ACTIVE)
        k = int(active.sum())
        kkt = np.zeros((n_var + k, n_var + k))
        kkt[:n_var, :n_var] = self._H
        kkt[:n_var, n_var:] = G[active].T
        kkt[n_var:, :n_var] = G[active]
        rhs = np.concatenate((-self._g, np.where(upper_active, high, low)[active]))
        try:
            solution = np.linalg.solve(kkt, rhs)
        except np.linalg.LinAlgError:
            return None
        x, mu = solution[:n_var], solution[n_var:]
        Gx = G @ x
        slack_ok = np.all(Gx >= low - _FEASIBLE * (1 + np.abs(low)))
        upper_ok = np.all(Gx <= high + _FEASIBLE * (1 + np.abs(high)))
        signs_ok = np.all(np.where(upper_active[active], mu, -mu) >= -_FEASIBLE)
        return x if slack_ok and upper_ok and signs_ok else None

    def _record(self, solution: Solution) -> None:
        stats = self.statistics
        stats.evaluations += 1
        stats.solves += solution.active
        worst = float(solution.slack.max(initial=0.0))
        stats.max_slack = max(stats.max_slack, worst)
        stats.slack_evaluations += worst > SLACK_TOLERANCE
        stats.failures += not solution.solved


def violations(robot: Robot, limits: Limits, arrays: Mapping[str, np.ndarray]) -> dict[str, float]:
    """The worst excess over each limit along a sampled run (0 where it held)."""
    tau_names = ["tau_r", "tau_l", *(f"tau_{name}" for name in robot.arm_joint_names)]
    speed_names = ["v1", "v2", *(f"rate_{name}" for name in robot.arm_joint_names)]
    out: dict[str, float] = {}
    excess = np.abs(arrays["tau"]) - limits.torque
    out.update(zip(tau_names, map(float, np.maximum(excess.max(axis=0), 0.0)), strict=True))
    excess = np.abs(arrays["v"]) - limits.speed
    for name, value, bound in zip(speed_names, excess.max(axis=0), limits.speed, strict=True):
        if np.isfinite(bound):
            out[name] = max(float(value), 0.0)
    for j, (lo, hi) in limits.position.items():
        q = arrays["q"][:, j]
        out[f"{robot.joint_names[j]}_range"] = max(float(lo - q.min()), float(q.max() - hi), 0.0)
    if "clearance" in arrays:  # a world with obstacles: the distance barriers' margin
        out["distance_margin"] = max(limits.distance_margin - float(arrays["clearance"].min()),
                                     0.0)
    return out
