"""The crocoddyl action model of one node: an RK4 step of the reduced dynamics and its cost.

crocoddyl's differential action models integrate with q̇ = v (its integrators step q by the
state's own velocity); here q̇ = S(q) v with v of smaller size than q, so the node is a discrete
action model (``crocoddyl.ActionModelAbstract``) on the vector state x = (q, v) ∈ R^(n + n − m)
(``crocoddyl.StateVector``; nq = nv, wmm.optimal.dynamics) that integrates f itself. With τ
held over the interval h = dt (what the simulator's open-loop replay holds, too)::

    k1 = f(x, τ), k2 = f(x + h/2 k1, τ), k3 = f(x + h/2 k2, τ), k4 = f(x + h k3, τ)
    x⁺ = x + h/6 (k1 + 2 k2 + 2 k3 + k4)

and, by the chain rule on each stage (K_i = ∂k_i/∂x, L_i = ∂k_i/∂τ, f_x, f_u at the stage's
point, wmm.optimal.dynamics)::

    K1 = f_x,  K2 = f_x (I + h/2 K1),  K3 = f_x (I + h/2 K2),  K4 = f_x (I + h K3)
    L1 = f_u,  L2 = f_x h/2 L1 + f_u,  L3 = f_x h/2 L2 + f_u,  L4 = f_x h L3 + f_u
    ∂x⁺/∂x = I + h/6 (K1 + 2 K2 + 2 K3 + K4),  ∂x⁺/∂τ = h/6 (L1 + 2 L2 + 2 L3 + L4)

The cost is wmm.optimal.costs at the node's start. The torque box |τ| ≤ τ̄ is the model's
``u_lb``/``u_ub``, held by crocoddyl's box-FDDP. The terminal node (``terminal=True``) has no
step: x⁺ = x and its cost is the terminal one. A trial rollout of the line search that leaves
the finite states (a NaN, a reduced mass no longer positive definite) costs +∞, so the line
search rejects it and shortens its step; linearized at such a state, the node's Jacobians are
NaN, so the backward pass fails and the solver says so (an exception raised here would abort
the process from inside crocoddyl's C++).
"""

from __future__ import annotations

import crocoddyl
import numpy as np

from wmm.optimal.costs import NodeCost
from wmm.optimal.dynamics import DynamicsData, ReducedDynamics

_STAGES = ((0.0, 1.0), (0.5, 2.0), (0.5, 2.0), (1.0, 1.0))
"""RK4: (the fraction of h at which a stage is taken from the previous one, its weight)."""


class NodeData(crocoddyl.ActionDataAbstract):
    """One node's scratch: a DynamicsData per RK4 stage (Pinocchio data included)."""

    def __init__(self, model: NodeModel):
        crocoddyl.ActionDataAbstract.__init__(self, model)
        self.stages = [model.dynamics.create_data() for _ in _STAGES]


class NodeModel(crocoddyl.ActionModelAbstract):
    """A node of the reach: RK4 step of ``dynamics`` over ``cost.dt`` (0: terminal), its cost."""

    def __init__(self, dynamics: ReducedDynamics, cost: NodeCost, bound: np.ndarray):
        crocoddyl.ActionModelAbstract.__init__(self, crocoddyl.StateVector(dynamics.nx),
                                               dynamics.nu, 1)
        self.dynamics, self.cost = dynamics, cost
        self.u_lb, self.u_ub = -bound, bound

    def createData(self) -> NodeData:
        return NodeData(self)

    @property
    def terminal(self) -> bool:
        return self.cost.dt == 0

    def _task(self, data: NodeData, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.dynamics.task(data.stages[0], x[:self.dynamics.nq])

    def _step(self, stages: list[DynamicsData], x: np.ndarray, u: np.ndarray,
              derivatives: bool) -> None:
        """The RK4 stages at (x, u); with their Jacobians if ``derivatives``."""
        h, previous_rate = self.cost.dt, np.zeros_like(x)
        for (fraction, _), stage in zip(_STAGES, stages, strict=True):
            point = x + fraction * h * previous_rate
            if derivatives:
                self.dynamics.calc_diff(stage, point, u)
            else:
                self.dynamics.calc(stage, point, u)
            previous_rate = stage.xdot

    def calc(self, data: NodeData, x: np.ndarray, u: np.ndarray | None = None) -> None:
        x = np.asarray(x)
        nq = self.dynamics.nq
        X, _ = self._task(data, x)
        if self.terminal or u is None:
            data.xnext[:] = x
            data.cost = self.cost.value(X, x[nq:], None)
        else:
            u = np.asarray(u)
            data.cost = self.cost.value(X, x[nq:], u)
            try:
                with np.errstate(invalid="ignore", over="ignore"):
                    self._step(data.stages, x, u, derivatives=False)
                    increment = sum(weight * stage.xdot for (_, weight), stage
                                    in zip(_STAGES, data.stages, strict=True))
                    data.xnext[:] = x + self.cost.dt / 6 * increment
            except (ValueError, np.linalg.LinAlgError):
                data.xnext[:] = np.nan
        if not (np.isfinite(data.cost) and np.all(np.isfinite(data.xnext))):
            data.cost = np.inf  # a trial rollout left the finite states: the line search rejects it

    def calcDiff(self, data: NodeData, x: np.ndarray,
                 u: np.ndarray | None = None) -> None:
        x = np.asarray(x)
        nq, nx = self.dynamics.nq, self.dynamics.nx
        X, task_jacobian = self._task(data, x)
        terminal = self.terminal or u is None
        tau = None if terminal else np.asarray(u)
        Lx, Lxx, Lu, Luu = self.cost.derivatives(X, task_jacobian, x[nq:], tau)
        data.Lx[:], data.Lxx[:, :] = Lx, Lxx
        data.Lu[:], data.Luu[:, :] = Lu, Luu
        data.Lxu[:, :] = 0.0
        if tau is None:
            data.Fx[:, :] = np.eye(nx)
            data.Fu[:, :] = 0.0
            return
        try:
            with np.errstate(invalid="ignore", over="ignore"):
                self._step(data.stages, x, tau, derivatives=True)
        except (ValueError, np.linalg.LinAlgError):  # a diverged state: nothing to linearize
            data.Fx[:, :], data.Fu[:, :] = np.nan, np.nan  # the backward pass fails, not Python
            return
        h, identity = self.cost.dt, np.eye(nx)
        state_jacobian, input_jacobian = np.zeros((nx, nx)), np.zeros((nx, self.dynamics.nu))
        previous_x, previous_u = np.zeros((nx, nx)), np.zeros((nx, self.dynamics.nu))
        for (fraction, weight), stage in zip(_STAGES, data.stages, strict=True):
            stage_x = stage.Fx @ (identity + fraction * h * previous_x)
            stage_u = stage.Fx @ (fraction * h * previous_u) + stage.Fu
            state_jacobian += weight * stage_x
            input_jacobian += weight * stage_u
            previous_x, previous_u = stage_x, stage_u
        data.Fx[:, :] = identity + h / 6 * state_jacobian
        data.Fu[:, :] = h / 6 * input_jacobian
