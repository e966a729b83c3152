"""The paper's task-space form of the dynamics, eq. (10)–(12).

With J square and invertible, v = J⁻¹ Ẋ and q̇ = S̃ Ẋ, S̃ = S J⁻¹ (eq. 10). Multiplying (9) by
S̃ᵀ gives (eq. 11–12)::

    M̄ Ẍ + V̄ Ẋ + Ḡ = B̄ τ,   M̄ = S̃ᵀ M S̃,  V̄ = S̃ᵀ (M dS̃/dt + C S̃),  Ḡ = S̃ᵀ G,  B̄ = S̃ᵀ B

dS̃/dt = Ṡ J⁻¹ − S J⁻¹ J̇ J⁻¹. The product V̄ Ẋ + Ḡ is S̃ᵀ times one RNEA call at q̈ = (dS̃/dt) Ẋ,
which is M (dS̃/dt) Ẋ + C q̇ + G — no differencing of S̃. Everything here fails where det J = 0
(θ1 = ±90° or θ2 = ±90° for the paper's robot); the simulator uses wmm.dynamics.reduced instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wmm.errors import InputError
from wmm.model.robot import Robot

_SINGULAR_CONDITION = 1e12


@dataclass(frozen=True)
class TaskSpaceModel:
    """M̄, V̄, Ḡ, B̄ of eq. (12) at one state, and the task velocity Ẋ."""

    S_tilde: np.ndarray
    S_tilde_rate: np.ndarray
    M_bar: np.ndarray
    V_bar: np.ndarray
    G_bar: np.ndarray
    B_bar: np.ndarray
    Xdot: np.ndarray
    V_bar_Xdot: np.ndarray
    """V̄ Ẋ from one RNEA call (equal to V_bar @ Xdot)."""


def task_space_model(robot: Robot, q: np.ndarray, Xdot: np.ndarray) -> TaskSpaceModel:
    """The task-space terms at (q, Ẋ); raises InputError where J is singular."""
    J = robot.task_jacobian(q)
    if np.linalg.cond(J) > _SINGULAR_CONDITION:
        raise InputError(f"the task Jacobian is singular at q = {np.round(q, 6).tolist()}")
    J_inv = np.linalg.inv(J)
    v = J_inv @ Xdot
    S = robot.null_space(q)
    S_tilde = S @ J_inv
    S_tilde_rate = (robot.null_space_derivative(q, v) - S_tilde @ robot.task_jacobian_rate(q, v)
                    ) @ J_inv
    qdot = S_tilde @ Xdot
    M = robot.mass_matrix(q)
    C = robot.coriolis_matrix(q, qdot)
    G = robot.gravity(q)
    rnea = pin.rnea(robot.model, robot.data, q, qdot, S_tilde_rate @ Xdot)
    return TaskSpaceModel(
        S_tilde=S_tilde,
        S_tilde_rate=S_tilde_rate,
        M_bar=S_tilde.T @ M @ S_tilde,
        V_bar=S_tilde.T @ (M @ S_tilde_rate + C @ S_tilde),
        G_bar=S_tilde.T @ G,
        B_bar=S_tilde.T @ robot.input_matrix(q),
        Xdot=Xdot,
        V_bar_Xdot=S_tilde.T @ rnea - S_tilde.T @ G,
    )


def task_acceleration(model: TaskSpaceModel, tau: np.ndarray) -> np.ndarray:
    """Ẍ = M̄⁻¹ (B̄ τ − V̄ Ẋ − Ḡ), eq. (12)."""
    return np.linalg.solve(model.M_bar, model.B_bar @ tau - model.V_bar_Xdot - model.G_bar)
