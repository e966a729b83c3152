"""The reduced dynamics as a first-order system ẋ = f(x, τ), with analytic Jacobians.

The state is x = (q, v): q the n generalized coordinates, v the n − m reduced velocities
(eq. 3–4). Every joint of a wmm robot has one coordinate (the planar base is two prismatic
joints and a revolute one, continuous wheels are built as revolute: nq = nv), so q lives in a
vector space and x in R^(n + n − m), tangent space = state space. The system is (eq. 9 reduced,
wmm.dynamics.reduced)::

    q̇ = S(q) v
    v̇ = a(q, v, τ) = (Sᵀ M S)⁻¹ (Sᵀ B τ − Sᵀ h),    h = M Ṡ v + C q̇ + G

Derivatives. Write ID(q, q̇, q̈) = M(q) q̈ + C(q, q̇) q̇ + G(q) (Pinocchio's RNEA). Then a is the
root of the implicit equation::

    F(q, v, a) = Sᵀ(q) ID(q, S v, S a + Ṡ v) − Sᵀ B τ = 0

Sᵀ B is constant (wmm.model.base), so τ enters only through it. With ρ = ID(q, S v, S a + Ṡ v)
(the generalized force of the motion, = B τ − Aᵀ λ), ∂ID/∂q, ∂ID/∂q̇ and M from
``pinocchio.computeRNEADerivatives`` at that point, and the implicit-function theorem::

    ∂a/∂τ = (Sᵀ M S)⁻¹ Sᵀ B
    ∂a/∂v = −(Sᵀ M S)⁻¹ Sᵀ (∂ID/∂q̇ S + M ∂(Ṡ v)/∂v)
    ∂a/∂q = −(Sᵀ M S)⁻¹ [ (∂S/∂q)ᵀ ρ + Sᵀ (∂ID/∂q + ∂ID/∂q̇ ∂(S v)/∂q + M ∂(S a + Ṡ v)/∂q) ]

Only the base block of S varies, and only with φ (wmm.model.base), so every ∂/∂q above is one
column, the φ column: with S' = ∂S/∂φ (rows x, y; columns v1, v2) and S'' = ∂²S/∂φ²,
∂(S v)/∂φ = S' v, ∂(S a)/∂φ = S' a, Ṡ v = v2 S' v gives ∂(Ṡ v)/∂φ = v2 S'' v and
∂(Ṡ v)/∂v = v2 S' + (S' v) e_2ᵀ, and ((∂S/∂φ)ᵀ ρ) = S'ᵀ ρ[x, y]. The q̇ row is
∂(S v)/∂q = S' v in the φ column, ∂(S v)/∂v = S. No differencing anywhere: finite differences
appear only in tests/test_optimal_dynamics.py, which checks these formulas.

Scratch and description are apart (Pinocchio's and crocoddyl's convention):
:class:`ReducedDynamics` is the description, :class:`DynamicsData` one evaluation's scratch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wmm.dynamics.reduced import solve_spd
from wmm.errors import InputError
from wmm.model.robot import Robot

_YAW = 2
_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass
class DynamicsData:
    """The scratch of one evaluation: Pinocchio's data and the latest results."""

    pinocchio: pin.Data
    xdot: np.ndarray
    """f(x, τ) = (S v, a)."""
    Fx: np.ndarray
    """∂f/∂x, (nx × nx)."""
    Fu: np.ndarray
    """∂f/∂τ, (nx × nu)."""


class ReducedDynamics:
    """ẋ = f(x, τ) of a :class:`wmm.Robot` on its reduced velocities, with ∂f/∂x and ∂f/∂τ."""

    def __init__(self, robot: Robot):
        if robot.nq != robot.nv:
            raise InputError(f"optimal control needs one coordinate per joint (nq = nv); "
                             f"{robot.name} has nq = {robot.nq}, nv = {robot.nv}")
        self.robot = robot
        self.nq, self.nu = robot.nq, robot.n_reduced
        self.nx = self.nq + self.nu
        self._px, self._py = robot.axle.offset

    def create_data(self) -> DynamicsData:
        return DynamicsData(self.robot.model.createData(), np.zeros(self.nx),
                            np.zeros((self.nx, self.nx)), np.zeros((self.nx, self.nu)))

    def _base_derivatives(self, phi: float) -> tuple[np.ndarray, np.ndarray]:
        """S' = ∂S/∂φ and S'' = ∂²S/∂φ², the base block (rows x, y; columns v1, v2)."""
        px, py = self._px, self._py
        c, s = math.cos(phi), math.sin(phi)
        first = np.array([[-s, px * c - py * s], [c, px * s + py * c]])
        second = np.array([[-c, -px * s - py * c], [-s, px * c - py * s]])
        return first, second

    def calc(self, data: DynamicsData, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """f(x, τ) into ``data.xdot`` (also returned)."""
        robot, nq = self.robot, self.nq
        q, v = x[:nq], x[nq:]
        S = robot.null_space(q)
        drift = robot.axle.drift(q, v, np.zeros(nq))
        M = pin.crba(robot.model, data.pinocchio, q)  # symmetric (Pinocchio 3 fills both halves)
        h = pin.rnea(robot.model, data.pinocchio, q, S @ v, drift)
        data.xdot[:nq] = S @ v
        data.xdot[nq:] = solve_spd(S.T @ M @ S, robot.reduced_input @ tau - S.T @ h)
        return data.xdot

    def calc_diff(self, data: DynamicsData, x: np.ndarray, tau: np.ndarray) -> None:
        """f, ∂f/∂x and ∂f/∂τ at (x, τ) into ``data`` (the formulas of the module docstring)."""
        robot, nq = self.robot, self.nq
        self.calc(data, x, tau)
        q, v, a = x[:nq], x[nq:], data.xdot[nq:]
        S = robot.null_space(q)
        first, second = self._base_derivatives(float(q[_YAW]))
        drift = robot.axle.drift(q, v, np.zeros(nq))
        qddot = S @ a + drift
        dq, dqdot, M = pin.computeRNEADerivatives(robot.model, data.pinocchio, q, S @ v, qddot)
        rho = data.pinocchio.tau
        v2 = float(v[1])
        # ∂(Ṡ v)/∂v: only rows x, y and columns v1, v2
        drift_v = np.zeros((nq, self.nu))
        drift_v[:2, :2] = v2 * first
        drift_v[:2, 1] += first @ v[:2]
        # the φ column of ∂(S v)/∂q and of ∂(S a + Ṡ v)/∂q
        velocity_phi = np.zeros(nq)
        velocity_phi[:2] = first @ v[:2]
        acceleration_phi = np.zeros(nq)
        acceleration_phi[:2] = first @ a[:2] + v2 * (second @ v[:2])
        dF_dq = S.T @ dq
        dF_dq[:, _YAW] += S.T @ (dqdot @ velocity_phi + M @ acceleration_phi)
        dF_dq[:2, _YAW] += first.T @ rho[:2]
        dF_dv = S.T @ (dqdot @ S + M @ drift_v)
        data.Fx[:nq, :nq] = 0.0
        data.Fx[:nq, _YAW] = velocity_phi
        data.Fx[:nq, nq:] = S
        solved = solve_spd(S.T @ M @ S, np.hstack((dF_dq, dF_dv, robot.reduced_input)))
        data.Fx[nq:, :nq] = -solved[:, :nq]
        data.Fx[nq:, nq:] = -solved[:, nq:self.nx]
        data.Fu[:nq] = 0.0
        data.Fu[nq:] = solved[:, self.nx:]

    def task(self, data: DynamicsData, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """X(q) (eq. 5) and ∂X/∂q (4 × n: the end effector's linear Jacobian, the φ row)."""
        robot = self.robot
        jacobian = np.zeros((4, self.nq))
        jacobian[:3] = pin.computeFrameJacobian(robot.model, data.pinocchio, q, robot.ee_id,
                                                _WORLD)[:3]  # also places the frame (oMf)
        jacobian[3, _YAW] = 1.0
        X = np.append(data.pinocchio.oMf[robot.ee_id].translation, q[_YAW])
        return X, jacobian
