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

More wheels than base velocities (an omnidirectional base: four mecanum wheels, three base
velocities, wmm.model.omni_base): τ has n + 1 entries, SᵀB is n × (n + 1) of rank n and W only
semidefinite — wheel torques along N = null(SᵀB), the spin mode (TIAGo Pro: (1, 1, −1, −1)/2
for front right, front left, rear right, rear left), move nothing. They still count against
the torque box, and the QP uses them: a reduced force whose least-norm wheel torques (SᵀB)⁺u
break the box may be reachable exactly with some spin added. The cost gets γ ‖Π (τ − τ_nom)‖²,
Π = I − (SᵀB)⁺SᵀB the projector onto N, γ = SPIN_WEIGHT times the mean of W's diagonal over
the wheel torques: the Hessian is definite, Π τ_nom = 0 for τ_nom = (SᵀB)⁺u, and the optimum
is the least acceleration change first, the least spin second, up to terms of γ's order
(measured: 6e-8 N m on a spin of 0.01 N m, tests/test_limits_omni.py). The base speed limits
bound the body twist |v_x|, |v_y|, |ω| instead of eq. 4's v1, v2.

Barriers (wmm.control.barriers): speed limits (relative degree 1), joint ranges and obstacle
distances (relative degree 2, higher-order CBFs), the ground contact's friction pyramid and ZMP
rows (relative degree 0, wmm.control.friction_barrier, zmp_barrier) and its centre of mass over
the support polygon (relative degree 2, wmm.control.com_barrier), each a set of rows linear in
v̇, hence in τ.

Infeasibility. The barrier rows may conflict with the torque box (a bound that the motors
cannot hold); the slack keeps the QP feasible. The penalty ρ 1ᵀδ is exact: δ = 0 whenever the
hard problem is feasible with multipliers below ρ, so a nonzero slack flags a real conflict
(counted in ``QPStatistics``); ε δᵀδ only makes the Hessian definite.

If τ_nom already satisfies every row it is the unique optimum (cost 0) and is returned as is,
without a solve: the limited loop equals the nominal one away from the constraints. Otherwise a
dense primal active-set method solves it exactly (wmm.control.active_set, compiled with
numba), warm-started from the previous step's active set: one KKT solve while the active set
does not change.

The rows and W come from ``limit_qp`` (each barrier's rows, then one compiled assembly), or,
for a stack of the planned run's barrier kinds only, from one compiled call that makes the same
QP bit for bit (wmm.control.stack_qp; ``LimitedController.stack``). On the closed loop
(``LimitedController.state_derivative``) the QP's step and ẏ = [q̇, v̇] under its answer are one
compiled call (wmm.control.qp_assembly.packed_limit_rate: LAPACK's dposv, the routine scipy
calls, for v̇): wmm.dynamics.reduced.state_derivative's numbers bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from wmm.control.barriers import Barrier, PositionBarrier, SpeedBarrier, joint_range_measure
from wmm.control.com_barrier import com_barrier
from wmm.control.controller import (
    Controller,
    Recorder,
    controller_after_step,
    controller_recorders,
    controller_report,
)
from wmm.control.friction_barrier import FrictionBarrier
from wmm.control.zmp_barrier import ZMPBarrier
from wmm.dynamics.contact import DEFAULT_FRICTION
from wmm.dynamics.reduced import (
    check_definite,
    spin_projector,
    state_rate_kernel,
    write_state_derivative,
)
from wmm.model.robot import Robot, Terms

SLACK_TOLERANCE = 1e-7
"""A slack above this (in N m, rows normalized) counts as a violated barrier."""
_EPSILON = 1e-6
"""Quadratic weight on the slack, relative to ρ, making the Hessian definite."""
_MAX_ITERATIONS = 200
"""Active-set iterations before a solve counts as failed (each adds or drops one row)."""
SPIN_WEIGHT = 1e-6
"""Weight of the torques that move nothing (an omnidirectional base's wheel spin mode),
relative to W's mean diagonal entry over the wheel torques: it makes the Hessian definite
(module docstring)."""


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
    friction: float = DEFAULT_FRICTION
    """μ of the driven wheels' tyres (wmm.dynamics.contact)."""
    hold_friction: bool = False
    """Add the friction pyramid rows (wmm.control.friction_barrier)."""
    hold_zmp: bool = False
    """Add the ZMP-inside-the-support-polygon rows (wmm.control.zmp_barrier)."""
    zmp_margin: float = 0.02
    """m: the ZMP rows keep the ZMP this far inside every edge of the polygon."""
    hold_com: bool = False
    """Add the centre-of-mass barrier (wmm.control.com_barrier): the static tip margin."""
    com_margin: float = 0.02
    """m: the centre of mass's projection kept this far inside every edge."""

    def barriers(self, robot: Robot) -> list[Barrier]:
        """The speed barrier and the joint-range barrier (those with any finite bound), and the
        contact rows asked for (friction pyramid, ZMP inside the support polygon)."""
        out: list[Barrier] = []
        if np.isfinite(self.speed).any():
            out.append(SpeedBarrier(self.speed, self.alpha_speed))
        if self.position:
            index = np.array(sorted(self.position))
            lower, upper = (np.array([self.position[j][side] for j in index]) for side in (0, 1))
            out.append(PositionBarrier(joint_range_measure(index, lower, upper),
                                       2 * len(index), self.alpha_position))
        if self.hold_friction:
            out.append(FrictionBarrier.of(robot, self.friction))
        if self.hold_zmp:
            out.append(ZMPBarrier.of(robot, self.zmp_margin))
        if self.hold_com:
            out.append(com_barrier(robot, self.com_margin, self.alpha_position))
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
    """Solves that did not reach the optimum (iteration cap, singular KKT matrix): the returned
    τ is then the last feasible iterate, within the torque box."""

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
    """W = (SᵀB)ᵀ (SᵀMS)⁻¹ SᵀB and the barrier rows a v̇ (+ c τ) + b ≥ 0 as â τ ≥ b̂,
    ‖â_k‖ = 1 (compiled: wmm.control.qp_assembly)."""
    from wmm.control.qp_assembly import assemble  # numba: imported where a QP is built

    reduced_input, n = robot.reduced_input, robot.n_reduced
    inputs = reduced_input.shape[1]
    rows = [barrier.rows(robot, terms) for barrier in barriers]
    a = np.concatenate([r[0] for r in rows]) if rows else np.zeros((0, n))
    b = np.concatenate([r[1] for r in rows]) if rows else np.zeros(0)
    direct, start = np.zeros((len(b), inputs)), 0
    for r in rows:
        if len(r) == 3:
            direct[start:start + len(r[1])] = r[2]
        start += len(r[1])
    W, A, b_hat = np.empty((inputs, inputs)), np.empty((len(b), inputs)), np.empty(len(b))
    if not assemble(terms.reduced_mass, reduced_input, terms.reduced_bias, a, b, direct,
                    W, A, b_hat):
        raise np.linalg.LinAlgError("matrix not positive definite (the reduced mass matrix)")
    return LimitQP(W, A, b_hat)


@dataclass(slots=True)
class Solution:
    """One step's result: the torque, the slack per barrier row, and whether it solved."""

    tau: np.ndarray
    slack: np.ndarray
    solved: bool
    """False if the active-set solver did not reach the optimum."""
    active: bool
    """Whether τ_nom was infeasible, so that the QP ran."""
    largest_slack: float
    """slack.max(initial=0.0)."""


class LimitedController:
    """Wraps a nominal controller (the simulate Controller protocol) with the limit QP."""

    def __init__(self, nominal: Controller, robot: Robot, limits: Limits,
                 barriers: Sequence[Barrier] = ()):
        self.nominal, self.limits = nominal, limits
        self.barriers = [*limits.barriers(robot), *barriers]
        self.statistics = QPStatistics()
        self.last: Solution | None = None
        self._last_terms: Terms | None = None
        """The Terms ``last`` answers (None after ``after_step``)."""
        self._state_terms: Terms | None = None
        """The Terms ``last`` was solved or found at (kept over ``after_step``)."""
        self._last_nominal = b""
        """The bytes of τ_nom there."""
        n, p = robot.n_inputs, sum(b.size for b in self.barriers)
        self._n, self._p = n, p
        self._spin = spin_projector(robot)
        self._spin_columns = (np.array([], dtype=np.int64) if self._spin is None
                              else np.flatnonzero(np.diag(self._spin) > 1e-12))
        # x = [τ, δ]; rows: barriers [Â I] x ≥ b̂, slacks δ ≥ 0, the box ±τ ≥ −τ_max
        H = np.zeros((n + p, n + p))
        H[n:, n:] = _EPSILON * limits.slack_penalty * np.eye(p)
        g = np.zeros(n + p)
        g[n:] = limits.slack_penalty
        G = np.zeros((2 * p + 2 * n, n + p))
        G[:p, n:] = G[p:2 * p, n:] = np.eye(p)
        G[2 * p:2 * p + n, :n], G[2 * p + n:, :n] = np.eye(n), -np.eye(n)
        low = np.concatenate((np.zeros(2 * p), -limits.torque, -limits.torque))
        from wmm.control import active_set, qp_assembly  # numba: imported where a QP is built
        from wmm.control.stack_qp import stack_qp
        from wmm.flat_buffers import pack_blocks

        self._solved, self._nominal = active_set.SOLVED, qp_assembly.NOMINAL
        self._step = cast(Callable[..., tuple[int, float]], qp_assembly.packed_limit_step)
        self._step_rate = cast(Callable[..., tuple[int, float, int]],
                               qp_assembly.packed_limit_rate)
        self._dposv = state_rate_kernel()[1]
        self.stack = stack_qp(robot, self.barriers)
        """The compiled QP of a stack of known barriers (wmm.control.stack_qp), else None."""
        self._ints, self._floats, self._work, _ = pack_blocks(
            [np.asarray(limits.torque, dtype=float),
             np.zeros((0, 0)) if self._spin is None else self._spin],
            [np.array([_MAX_ITERATIONS]), np.zeros(2 * p + 2 * n, dtype=np.int64),
             np.zeros(2 * p + 2 * n, dtype=np.int64)],
            [H, g, G, low, np.zeros(n + p), np.zeros(n + p)])
        """packed_limit_step's buffers (wmm.control.qp_assembly: its blocks, in this order):
        τ_max and the spin projector Π (0 × 0 for none); the iteration cap, the previous and
        the current working sets; the QP's H, g, G, low, start and x."""
        self._tau, self._slack = np.empty(n), np.empty(p)
        """limit_step's outputs, new ones once a Solution holds them."""
        self._no_slack = np.zeros(p)
        self._no_slack.flags.writeable = False

    def error(self, X: np.ndarray) -> np.ndarray:
        """The nominal controller's task error."""
        return self.nominal.error(X)

    def lyapunov(self, terms: Terms) -> float:
        """The nominal controller's Lyapunov function (no longer guaranteed to decrease)."""
        return self.nominal.lyapunov(terms)

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        """τ from the QP (τ_nom itself where it is feasible)."""
        return self.solve(robot, terms).tau

    def state_derivative(self, robot: Robot, terms: Terms) -> np.ndarray:
        """ẏ = [q̇, v̇] under this state's torque (``solve``'s): the closed loop's right-hand
        side (wmm.simulation.simulate.ClosedLoop), where the QP runs in the same compiled call
        (wmm.control.qp_assembly.packed_limit_rate); wmm.dynamics.reduced.state_derivative's
        numbers bit for bit."""
        rate = np.empty(len(terms.qdot) + len(terms.v))
        self.solve(robot, terms, rate)
        return rate

    def solve(self, robot: Robot, terms: Terms, rate: np.ndarray | None = None) -> Solution:
        """The QP at this state; asked again with the same ``terms`` object, the same answer;
        with ``rate``, ẏ under its torque written there (``state_derivative``).

        The simulator records each step's end state (after ``after_step``) and the next step's
        first stage evaluates it again, with the same ``terms``: one QP. Nor is it solved twice
        at the same state asked with another ``terms`` object: the QP is a
        function of (t, q, v) and τ_nom (its rows depend on the state only), and its optimum is
        unique, so where both repeat the last evaluation's, so does its solution (counted in
        the statistics as the evaluation it stands for). τ_nom is evaluated each time: the
        nominal controller's discrete state may have changed in between (``after_step``)."""
        last = self.last
        if last is not None and terms is self._last_terms:
            solution, written = last, None
        else:
            # float64 and contiguous, as the compiled feasibility test takes it (a no-op for
            # arrays that are already)
            tau_nominal = np.ascontiguousarray(self.nominal.torque(robot, terms), dtype=float)
            nominal = tau_nominal.tobytes()
            if last is not None and nominal == self._last_nominal and self._same_state(terms):
                solution, written = last, None
            else:
                stack = self.stack
                problem = (limit_qp(robot, terms, self.barriers) if stack is None
                           else stack(robot, terms))
                solution, written = self._solve_qp(problem, tau_nominal, robot, terms, rate)
            self._record(solution)
            self.last, self._last_terms = solution, terms
            self._state_terms, self._last_nominal = terms, nominal
        if rate is not None:
            if written is None:  # a known answer: ẏ under its torque
                write_state_derivative(robot, terms, solution.tau, rate)
            else:
                check_definite(written)
        return solution

    def _same_state(self, terms: Terms) -> bool:
        """Whether ``terms`` are at the (t, q, v) of ``_state_terms``: the same object (Terms
        are never written to: wmm.simulation.simulate.ClosedLoop.state_terms), or equal t and
        the same bytes of q and v."""
        known = self._state_terms
        return known is not None and (terms is known or (
            terms.t == known.t and terms.q.tobytes() == known.q.tobytes()
            and terms.v.tobytes() == known.v.tobytes()))

    def after_step(self, robot: Robot, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """The nominal controller's, if it has one; after it τ_nom is evaluated anew, even for
        the same ``terms`` object."""
        self._last_terms = None
        hook = controller_after_step(self.nominal)
        if hook is not None:
            hook(robot, t, q, v)

    def recorders(self) -> dict[str, Recorder]:
        """The nominal controller's records, and ``qp_slack``: the largest slack at the sample
        (the cached solve)."""
        return {**controller_recorders(self.nominal),
                "qp_slack": lambda robot, terms, tau, t: float(
                    self.solve(robot, terms).largest_slack)}

    def report(self, robot: Robot, arrays: Mapping[str, np.ndarray],
               extremes: Mapping[str, np.ndarray]) -> dict[str, Any]:
        """The ``limits`` entry of summary.json: the bounds (SI), worst excess over every step,
        QP counts (and the nominal controller's entries)."""
        limits = self.limits
        slack = arrays.get("qp_slack", np.zeros(1))
        return {**controller_report(self.nominal, robot, arrays, extremes), "limits": {
            "torque": limits.torque.tolist(),
            "speed": [float(c) if np.isfinite(c) else None for c in limits.speed],
            "position": {robot.joint_names[j]: list(r) for j, r in limits.position.items()},
            "max_violation": violations(robot, limits, extremes),
            "slack_samples": int((slack > SLACK_TOLERANCE).sum()),
            "qp": self.statistics.as_dict(),
        }}

    def _solve_qp(self, problem: LimitQP, tau_nominal: np.ndarray, robot: Robot, terms: Terms,
                  rate: np.ndarray | None) -> tuple[Solution, int | None]:
        """τ_nom where it satisfies the QP (its unique optimum, no solve), else the QP in
        x = [τ, δ] by the active-set method (wmm.control.active_set), from the previous working
        set, else from τ = clip(τ_nom) with δ = max(b̂ − Â τ, 0): H_ττ = W (+ the spin term), g_τ
        = −W τ_nom, the rows [Â I] x ≥ b̂, δ ≥ 0, ±τ ≥ −τ_max; the answer clipped to the box and
        δ ≥ 0. One compiled call (wmm.control.qp_assembly.limit_step), which also writes ẏ
        under the answer into ``rate`` if given (packed_limit_rate); with dposv's info there
        (None without ``rate``)."""
        factor = 0.0
        if self._spin is not None:  # more wheels than base velocities: W is only semidefinite
            factor = SPIN_WEIGHT * problem.W[self._spin_columns, self._spin_columns].mean()
        tau, slack = self._tau, self._slack
        arguments = (tau_nominal, problem.W, problem.A, problem.b, factor, self._ints,
                     self._floats, self._work, tau, slack)
        if rate is None:
            status, largest = self._step(*arguments)
            info = None
        else:
            status, largest, info = self._step_rate(
                *arguments, self._dposv, terms.qdot, robot.reduced_input, terms.reduced_bias,
                terms.reduced_mass, rate)
        if status == self._nominal:  # τ and the slack untouched: kept for the next call
            return Solution(tau_nominal, self._no_slack, True, False, 0.0), info
        self._tau, self._slack = np.empty(self._n), np.empty(self._p)
        return Solution(tau, slack, status == self._solved, True, largest), info

    def _record(self, solution: Solution) -> None:
        stats = self.statistics
        stats.evaluations += 1
        if not solution.active:  # τ_nom: solved, no slack — no other count moves
            return
        stats.solves += 1
        worst = solution.largest_slack
        stats.max_slack = max(stats.max_slack, worst)
        stats.slack_evaluations += worst > SLACK_TOLERANCE
        stats.failures += not solution.solved


def violations(robot: Robot, limits: Limits, arrays: Mapping[str, np.ndarray]) -> dict[str, float]:
    """The worst excess over each limit along a run (0 where it held): ``arrays`` are the
    samples, or the extremes over every step (rows [min, max], SimulationResult.extremes)."""
    tau_names = [f"tau_{name}" for name in (*robot.wheel_names, *robot.arm_joint_names)]
    speed_names = [*robot.base_velocity_names, *(f"rate_{name}" for name in robot.arm_joint_names)]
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
