"""Artificial-potential-field control, PD plus gravity (eq. 13–19), and its Lyapunov function.

The attractive potential is φ_art(X) = ½ eᵀ K e with e = X_d − X (eq. 15, 19); its force is
F_art = −∇φ_art = K e. The paper's law (19), in task space::

    τ = B̄⁻¹ [Ḡ − ∇φ_art − K_D Ẋ] = B̄⁻¹ [Ḡ + K e − K_D Ẋ]

needs J⁻¹ (B̄ = J⁻ᵀ Sᵀ B, Ḡ = J⁻ᵀ Sᵀ G). Multiplying through by Jᵀ gives the same torque
without inverting J, which is the form used here::

    τ = (Sᵀ B)⁻¹ [Sᵀ G + Jᵀ (K e − K_D Ẋ)],   Ẋ = J v

Sᵀ B is constant and invertible for a differential drive (wmm.model.base), so the law is defined
everywhere, singular J included. With it the closed loop is
Sᵀ M S v̇ + Sᵀ(M Ṡ + C S) v = Jᵀ (K e − K_D J v), and (Appendix B, in reduced velocities)

    V = φ_art + ½ vᵀ Sᵀ M S v,     dV/dt = −Ẋᵀ K_D Ẋ ≤ 0

using the skew-symmetry of d(SᵀMS)/dt − 2 Sᵀ(M Ṡ + C S). V is a Lyapunov function, but the
rest states (v = 0) are all q with Jᵀ K e = 0, not only the goal: where J is singular
(θ1 = ±90° for the paper's robot) K e may pull along a direction no joint can move, and some of
these rest states attract. A potential added to φ_art cannot remove them all (docs/errata.md,
Appendix B).

Redundancy (more reduced velocities than task coordinates, e.g. TIAGo: J is 4 × 10). The law
still applies (Sᵀ B is square), but motions in the null space of J are neither driven nor
damped. Two optional terms, both off by default (the paper's law, bit for bit):

* joint damping, u −= D v (D symmetric positive semi-definite, (n−1)×(n−1)):
  dV/dt = −Ẋᵀ K_D Ẋ − vᵀ D v. With D > 0, dV/dt = 0 forces v = 0, and the equilibria are
  Jᵀ K e = 0: e = 0 wherever J has full row rank;
* a posture spring on the directly driven joints, u[arm] −= K_p (θ − θ_ref) (θ = q[arm],
  θ̇ = v[arm], the last entries of v — v[2:] for a differential drive, v[3:] for an
  omnidirectional base — since S is the identity there), with its potential in V:
  V = φ_art + ½ (θ − θ_ref)ᵀ K_p (θ − θ_ref) + ½ vᵀ Sᵀ M S v, dV/dt unchanged. The equilibria
  then balance the two springs, Jᵀ K e = [0, 0, K_p (θ − θ_ref)]: the goal is met exactly
  only if θ_ref is compatible with it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import cast

import numpy as np

from wmm.dynamics.task_space import task_space_model
from wmm.errors import InputError, shown
from wmm.model.robot import Robot, Terms


@cache
def _kernel(name: str) -> Callable[..., np.ndarray]:
    """wmm.control.apf_kernel's function ``name``, imported (with numba) where the law first
    runs."""
    from wmm.control import apf_kernel

    return cast(Callable[..., np.ndarray], getattr(apf_kernel, name))


def _psd(name: str, matrix: np.ndarray | None) -> np.ndarray | None:
    """None, or a finite symmetric positive semi-definite matrix (a 1-D array: its diagonal)."""
    if matrix is None:
        return None
    matrix = np.asarray(matrix, dtype=float)
    if matrix.ndim == 1:
        matrix = np.diag(matrix)
    if (matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]
            or not np.all(np.isfinite(matrix))):
        raise InputError(f"{name} must be finite numbers (a diagonal) or a square matrix")
    if not np.allclose(matrix, matrix.T) or np.linalg.eigvalsh(matrix).min() < 0:
        raise InputError(f"{name} must be symmetric positive semi-definite")
    return matrix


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
    joint_damping: np.ndarray | None = None
    """D, (n−1)×(n−1) on the reduced velocities; None: no joint damping (the paper)."""
    posture_gain: np.ndarray | None = None
    """K_p on θ = q[posture_joints]; None: no posture spring (the paper)."""
    posture_reference: np.ndarray | None = None
    """θ_ref, required with posture_gain."""
    posture_joints: tuple[int, ...] = ()
    """Positions in q of the directly driven joints θ (Robot.arm_indices), whose rates are the
    last entries of v (after the base's)."""

    @classmethod
    def create(cls, goal: np.ndarray, K: np.ndarray, KD: np.ndarray,
               joint_damping: np.ndarray | None = None, posture_gain: np.ndarray | None = None,
               posture_reference: np.ndarray | None = None,
               posture_joints: tuple[int, ...] | None = None) -> APFController:
        """Validate the goal (4 finite numbers), the gains (SPD; D and K_p PSD), then build.

        ``posture_joints`` defaults to the joints right after the base, q[3:3 + len(θ_ref)]
        (Robot.arm_indices for robots whose wheels are not joints).
        """
        goal = np.asarray(goal, dtype=float)
        if goal.shape != (4,) or not np.all(np.isfinite(goal)):
            raise InputError(f"goal must be 4 finite numbers, got {shown(goal.tolist())}")
        gain = _psd("posture gain", posture_gain)
        reference = None if posture_reference is None else np.asarray(posture_reference, float)
        if (gain is None) != (reference is None) or (
                gain is not None and reference is not None
                and (reference.shape != (len(gain),) or not np.all(np.isfinite(reference)))):
            raise InputError("a posture needs a gain and a finite reference of the same size")
        if reference is not None and posture_joints is None:
            posture_joints = tuple(range(3, 3 + len(reference)))
        return cls(goal, _spd("K", K, 4), _spd("KD", KD, 4), _psd("joint damping", joint_damping),
                   gain, reference, tuple(posture_joints or ()))

    def error(self, X: np.ndarray) -> np.ndarray:
        """e = X_d − X (eq. 15)."""
        return self.goal - X

    def potential(self, X: np.ndarray) -> float:
        """φ_art(X) = ½ eᵀ K e (eq. 19)."""
        e = self.error(X)
        return 0.5 * float(e @ self.K @ e)

    def reduced_force(self, terms: Terms) -> np.ndarray:
        """u = Sᵀ G + Jᵀ (K e − K_D Ẋ): the generalized force the law asks of the inputs
        (compiled: wmm.control.apf_kernel)."""
        u = _kernel("apf_force")(terms.J, terms.v, terms.S, terms.G, self.K, self.KD, self.goal,
                         terms.X)
        if self.joint_damping is not None:
            u -= self.joint_damping @ terms.v
        if self.posture_gain is not None:
            u[-len(self.posture_joints):] -= self.posture_gain @ self._posture_error(terms.q)
        return u

    def _posture_error(self, q: np.ndarray) -> np.ndarray:
        """θ − θ_ref (θ = q[posture_joints])."""
        assert self.posture_reference is not None
        return q[list(self.posture_joints)] - self.posture_reference

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        """τ = (Sᵀ B)⁻¹ u — eq. (19) without J⁻¹ (np.dot: BLAS's product, as ``@``'s); the
        paper's law (no joint damping, no posture spring) in one compiled call into a new τ
        (wmm.control.apf_kernel.write_apf_torque), the same numbers."""
        if self.joint_damping is None and self.posture_gain is None:
            inverse = robot.reduced_input_inverse
            tau = np.empty(len(inverse))
            _kernel("write_apf_torque")(terms.J, terms.v, terms.S, terms.G, self.K, self.KD,
                                        self.goal, terms.X, inverse, tau)
            return tau
        return np.dot(robot.reduced_input_inverse, self.reduced_force(terms))

    def paper_torque(self, robot: Robot, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Eq. (19) literally, τ = B̄⁻¹ [Ḡ + K e − K_D Ẋ]; only where J is invertible."""
        Xdot = robot.task_jacobian(q) @ v
        model = task_space_model(robot, q, Xdot)
        return np.linalg.solve(model.B_bar, model.G_bar + self.K @ self.error(robot.task(q))
                               - self.KD @ Xdot)

    def lyapunov(self, terms: Terms) -> float:
        """V = φ_art (+ ½ posture potential) + ½ vᵀ Sᵀ M S v (Appendix B, reduced velocities)."""
        V = self.potential(terms.X) + 0.5 * float(terms.v @ terms.reduced_mass @ terms.v)
        if self.posture_gain is not None:
            theta = self._posture_error(terms.q)
            V += 0.5 * float(theta @ self.posture_gain @ theta)
        return V
