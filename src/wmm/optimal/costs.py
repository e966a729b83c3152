"""The costs of the reach: task error, torque, reduced velocity, and their terminal weights.

A running node over the interval dt pays (eq. 5 for X; e = X(q) − X_d, τ̄ the torque bounds)::

    ℓ(x, τ) = dt · ½ [ eᵀ W_task e + w_τ |τ / τ̄|² + w_v |v|² ]

and the terminal node ℓ_T(x) = ½ [ eᵀ W_T e + w_vT |v|² ]. Their gradients are exact, their
Hessians Gauss–Newton (the residuals' Jacobians: ∂e/∂q = ∂X/∂q, wmm.optimal.dynamics.task),
which is what crocoddyl's own residual costs do. Dividing τ by its bound makes the torque cost
dimensionless, so the wheels (2 N m) and the elbow (105 N m) of the paper's robot weigh alike.

The controllers of wmm.optimal report to the simulator, as their monitored function V, the
terminal cost's task term plus the kinetic energy, V = ½ eᵀ W_T e + ½ vᵀ Sᵀ M S v
(:meth:`NodeCost.monitored`): a measure of how far the motion is from rest at the goal, not a
Lyapunov function (nothing makes it decrease for an open-loop torque).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wmm.model.terms import Terms


@dataclass(frozen=True)
class NodeCost:
    """The weights of one node: ``dt`` 0 marks the terminal node (no torque, no dt factor)."""

    goal: np.ndarray
    task: np.ndarray
    velocity: float
    torque: float
    torque_scale: np.ndarray
    """τ̄: the torque bounds (N m)."""
    dt: float = 0.0

    @property
    def factor(self) -> float:
        return self.dt if self.dt > 0 else 1.0

    def value(self, X: np.ndarray, v: np.ndarray, tau: np.ndarray | None) -> float:
        """ℓ at (X, v, τ) (τ None: the terminal node)."""
        e = X - self.goal
        total = e @ (self.task * e) + self.velocity * (v @ v)
        if tau is not None:
            scaled = tau / self.torque_scale
            total += self.torque * (scaled @ scaled)
        return 0.5 * self.factor * float(total)

    def monitored(self, terms: Terms) -> float:
        """V = ½ eᵀ W e + ½ vᵀ Sᵀ M S v at the simulator's terms (W: this node's task weights)."""
        e = terms.X - self.goal
        return 0.5 * float(e @ (self.task * e) + terms.v @ terms.reduced_mass @ terms.v)

    def derivatives(self, X: np.ndarray, task_jacobian: np.ndarray, v: np.ndarray,
                    tau: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                     np.ndarray]:
        """(ℓ_x, ℓ_xx, ℓ_u, ℓ_uu): exact gradients, Gauss–Newton Hessians; x = (q, v)."""
        nq, nv = task_jacobian.shape[1], len(v)
        weighted = task_jacobian.T * self.task
        gradient_x = np.concatenate((weighted @ (X - self.goal), self.velocity * v))
        hessian_x = np.zeros((nq + nv, nq + nv))
        hessian_x[:nq, :nq] = weighted @ task_jacobian
        hessian_x[nq:, nq:] = self.velocity * np.eye(nv)
        curvature = self.torque / self.torque_scale ** 2
        gradient_u = curvature * tau if tau is not None else np.zeros(nv)
        hessian_u = np.diag(curvature) if tau is not None else np.zeros((nv, nv))
        f = self.factor
        return f * gradient_x, f * hessian_x, f * gradient_u, f * hessian_u
