"""Centre-of-mass rows for the limit QP: the static tip margin kept above a margin.

The ZMP rows (wmm.control.zmp_barrier) hold the acceleration at the current state; they cannot
keep the robot out of a posture that tips at rest (its centre of mass c beyond an edge), where
no bounded acceleration helps for long. This barrier keeps c's ground projection ``margin``
inside every edge of the support polygon: for edge e (inward unit normal u_e and offset c_e in
the platform frame, wmm.model.support), with n_e = R(φ) u_e in the world, d = c_xy − p_C and
J = [[0, −1], [1, 0]] (so ṅ_e = φ̇ J n_e)::

    h_e = n_eᵀ d − c_e − margin
    ḣ_e = [(J n_e)ᵀ d · S_φ + n_eᵀ (J_c,xy − E_xy) S] v                     =: (∂h/∂q·S) v
    ḧ_e = (∂h/∂q·S) v̇ − φ̇² n_eᵀ d + 2 φ̇ (J n_e)ᵀ ḋ + n_eᵀ (c̈⁰_xy − (Ṡ v)_xy)

S_φ the φ row of S (φ̇ = v2, φ̈ = v̇2), J_c Pinocchio's centre-of-mass Jacobian, E_xy the x, y
rows, and c̈⁰ the centre of mass's acceleration at v̇ = 0 (q̈ = Ṡ v; Pinocchio's centerOfMass
with accelerations). A relative-degree-2 measure, held by the higher-order CBF of
wmm.control.barriers.PositionBarrier with the joint ranges' gains ``alpha_position``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wmm.control.barriers import PositionBarrier
from wmm.dynamics.contact import robot_support
from wmm.model.robot import Robot, Terms


class CentreOfMassMeasure:
    """(h, ∂h/∂q·S, drift, rate) of the module docstring, one row per polygon edge."""

    def __init__(self, robot: Robot, margin: float):
        self.normals, self.offsets = robot_support(robot).edges
        self.margin = margin
        self.size = len(self.offsets)
        self._motion = CentreOfMassMotion(robot)
        """On the robot's Data (that of the robot it is made for)."""
        self._no_rate = np.zeros(self.size)
        self._no_rate.flags.writeable = False
        from wmm.control.barrier_kernels import com_rows  # numba: imported where rows are built

        self._rows = com_rows

    def __call__(self, robot: Robot, terms: Terms
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        drift_q = terms.drift
        com, velocity, accel, jacobian = self._motion(terms, drift_q)
        h, dh, drift = np.empty(self.size), np.empty((self.size, len(terms.v))), np.empty(self.size)
        self._rows(self.normals, self.offsets, self.margin, com, velocity, accel, jacobian,
                   terms.S, terms.q, terms.qdot, drift_q, h, dh, drift)
        return h, dh, drift, self._no_rate


class CentreOfMassMotion:
    """c, ċ, c̈⁰ (at q̈ = Ṡ v) and J_c (3 × nv), world axes, from Pinocchio on one Data (robot.data
    unless given): its forward kinematics at (q, q̇, Ṡ v) are left there. c, ċ, c̈⁰ are live
    views of the Data's buffers, taken once (a Python object per element read costs more than
    Pinocchio's pass)."""

    def __init__(self, robot: Robot, data: pin.Data | None = None):
        self.model = robot.model
        self.data = robot.data if data is None else data
        self._views = self.data.com[0], self.data.vcom[0], self.data.acom[0]

    def __call__(self, terms: Terms, drift_q: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """At ``terms``' (q, q̇) and Ṡ v = ``drift_q``."""
        model, data = self.model, self.data
        pin.centerOfMass(model, data, terms.q, terms.qdot, drift_q)
        jacobian = pin.jacobianCenterOfMass(model, data, True)  # at centerOfMass's kinematics
        return (*self._views, jacobian)


def com_barrier(robot: Robot, margin: float, alpha: tuple[float, float]) -> PositionBarrier:
    """The HOCBF rows ḧ + (α₁ + α₂) ḣ + α₁ α₂ h ≥ 0 for the centre of mass's margin."""
    measure = CentreOfMassMeasure(robot, margin)
    return PositionBarrier(measure, measure.size, alpha)
