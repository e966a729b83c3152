"""Artificial-potential-field control, PD plus gravity (eq. 13–19), and its Lyapunov function.

The attractive potential is φ_art(X) = ½ eᵀ K e with e = X_d − X (eq. 15, 19); its force is
F_art = −∇φ_art = K e. The paper's law (19), in task space::

    τ = B̄⁻¹ [Ḡ − ∇φ_art − K_D Ẋ] = B̄⁻¹ [Ḡ + K e − K_D Ẋ]

needs J⁻¹ (B̄ = J⁻ᵀ Sᵀ B, Ḡ = J⁻ᵀ Sᵀ G). Multiplying through by Jᵀ gives the same torque
without inverting J, which is the form used here::

    τ = (Sᵀ B)⁻¹ [Sᵀ G + Jᵀ (K e − K_D Ẋ)],   Ẋ = J v

Sᵀ B is constant and invertible for a differential drive (wmm.base), so the law is defined
everywhere, singular J included. With it the closed loop is
Sᵀ M S v̇ + Sᵀ(M Ṡ + C S) v = Jᵀ (K e − K_D J v), and (Appendix B, in reduced velocities)

    V = φ_art + ½ vᵀ Sᵀ M S v,     dV/dt = −Ẋᵀ K_D Ẋ ≤ 0

using the skew-symmetry of d(SᵀMS)/dt − 2 Sᵀ(M Ṡ + C S). V is a Lyapunov function, but
dV/dt = 0 only says Ẋ = 0: where J is singular that does not force v = 0 (docs/errata.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .robot import Robot, Terms
from .task_space import task_space_model


def _spd(name: str, matrix: np.ndarray, size: int) -> np.ndarray:
    matrix = np.asarray(matrix, dtype=float)
    if matrix.ndim == 1:
        matrix = np.diag(matrix)
    if matrix.shape != (size, size) or not np.all(np.isfinite(matrix)):
        raise InputError(f"{name} must be {size} finite numbers (a diagonal) or a {size}x{size} "
                         "matrix")
    if not np.allclose(matrix, matrix.T) or np.linalg.eigvalsh(matrix).min() <= 0:
        raise InputError(f"{name} must be symmetric positive definite")
    return matrix


@dataclass(frozen=True)
class APFController:
    """PD-plus-gravity on the attractive potential ½ (X_d − X)ᵀ K (X_d − X)."""

    goal: np.ndarray
    K: np.ndarray
    KD: np.ndarray

    @classmethod
    def create(cls, goal: np.ndarray, K: np.ndarray, KD: np.ndarray) -> APFController:
        """Validate the goal (4 finite numbers) and the gains (SPD), then build."""
        goal = np.asarray(goal, dtype=float)
        if goal.shape != (4,) or not np.all(np.isfinite(goal)):
            raise InputError(f"goal must be 4 finite numbers, got {np.asarray(goal).tolist()}")
        return cls(goal, _spd("K", K, 4), _spd("KD", KD, 4))

    def error(self, X: np.ndarray) -> np.ndarray:
        """e = X_d − X (eq. 15)."""
        return self.goal - X

    def potential(self, X: np.ndarray) -> float:
        """φ_art(X) = ½ eᵀ K e (eq. 19)."""
        e = self.error(X)
        return 0.5 * float(e @ self.K @ e)

    def reduced_force(self, terms: Terms) -> np.ndarray:
        """u = Sᵀ G + Jᵀ (K e − K_D Ẋ): the generalized force the law asks of the inputs."""
        Xdot = terms.J @ terms.v
        return terms.S.T @ terms.G + terms.J.T @ (self.K @ self.error(terms.X) - self.KD @ Xdot)

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        """τ = (Sᵀ B)⁻¹ u — eq. (19) without J⁻¹."""
        return robot.reduced_input_inverse @ self.reduced_force(terms)

    def paper_torque(self, robot: Robot, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Eq. (19) literally, τ = B̄⁻¹ [Ḡ + K e − K_D Ẋ]; only where J is invertible."""
        Xdot = robot.task_jacobian(q) @ v
        model = task_space_model(robot, q, Xdot)
        return np.linalg.solve(model.B_bar, model.G_bar + self.K @ self.error(robot.task(q))
                               - self.KD @ Xdot)

    def lyapunov(self, terms: Terms) -> float:
        """V = φ_art + ½ vᵀ Sᵀ M S v (Appendix B, in reduced velocities)."""
        return self.potential(terms.X) + 0.5 * float(terms.v @ terms.reduced_mass @ terms.v)
