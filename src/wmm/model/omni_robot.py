"""A mobile manipulator on an omnidirectional base: the Robot with no rolling constraint.

q = [x, y, φ, arm joints] as for the differential drive; v = [v_x, v_y, ω, θ̇...] (the
platform's twist in its own frame, then the arm rates), q̇ = S(q) v with S = R̃(φ) ⊕ I and
m = 0 (wmm.model.omni_base). τ = [wheel torques (one per wheel), arm torques], B = R̃(φ) Hᵀ ⊕ I,
so Sᵀ B = Hᵀ ⊕ I is constant, n × (N_w − 3 + n), and the controllers' τ = (Sᵀ B)⁺ u gives the
reduced force u exactly with the least wheel torques. Mass matrix, Coriolis, gravity, the task
and its Jacobian J = J_full S are the Robot's (Pinocchio), unchanged.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from wmm.model.omni_base import OmniBase, OmniGeometry
from wmm.model.robot import Robot


class OmniRobot(Robot):
    """A Robot whose base is an :class:`~wmm.model.omni_base.OmniBase` (holonomic, m = 0)."""

    @property
    def base_kind(self) -> str:
        """"omnidirectional"."""
        return "omnidirectional"

    base_columns = 3
    base_velocity_names = ("vx", "vy", "omega")

    def __repr__(self) -> str:
        return (f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, n_reduced={self.n_reduced}, "
                f"base=omnidirectional ({len(self.wheel_ids)} wheels, "
                f"r={self.axle.wheel_radius:g} m), ee_frame={self.ee_frame!r})")

    def _base_geometry(self) -> Any:
        """The wheel centres in the platform frame at the neutral pose, the rollers' angles."""
        base: OmniBase = self.base  # type: ignore[assignment]
        pin.framesForwardKinematics(self.model, self.data, pin.neutral(self.model))
        yaw = self.data.oMi[self.model.getJointId(base.yaw_joint)]
        positions = tuple((float(p[0]), float(p[1])) for p in (
            yaw.actInv(self.data.oMf[frame]).translation for frame in self.wheel_ids))
        if base.roller_angles is None:
            return OmniGeometry.standard(positions, base.wheel_radius)
        return OmniGeometry(positions, base.wheel_radius, base.roller_angles)

    def _geometry_note(self) -> str:
        angles = [round(math.degrees(a), 6) for a in self.axle.roller_angles]
        centres = [(round(x, 6), round(y, 6)) for x, y in self.axle.positions]
        return f"{len(self.wheel_ids)} wheels at {centres} m from C, roller angles {angles}°"

    def _base_params(self) -> dict[str, float]:
        return {"r": self.axle.wheel_radius}

    @property
    def wheel_names(self) -> tuple[str, ...]:
        """The wheel frames' names, in the order of τ's first entries."""
        return tuple(self.model.frames[frame].name for frame in self.wheel_ids)

    @property
    def n_constraints(self) -> int:
        """m = 0: no rolling constraint."""
        return 0

    def constraint_matrix(self, q: np.ndarray) -> np.ndarray:
        """A(q): no rows (0 × n)."""
        self._vector(q, self.nq, "q")
        return np.zeros((0, self.nv))

    def constraint_and_input(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A(q) (no rows) and B(q), read-only (Robot.constraint_and_input's contract)."""
        A, B = self.constraint_matrix(q), self.input_matrix(q)
        A.setflags(write=False)
        B.setflags(write=False)
        return A, B

    def constraint_matrix_rate(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Ȧ: no rows."""
        self._vector(q, self.nq, "q")
        self._vector(qdot, self.nv, "q̇")
        return np.zeros((0, self.nv))

    def input_matrix(self, q: np.ndarray) -> np.ndarray:
        """B(q) = R̃(φ) Hᵀ ⊕ I for τ = [wheel torques, arm torques] (wmm.model.omni_base)."""
        q = self._vector(q, self.nq, "q")
        wheels = self.axle.reduced_wheel_matrix()
        B = np.zeros((self.nv, self.n_inputs))
        c, s = math.cos(q[2]), math.sin(q[2])
        B[:3, :wheels.shape[1]] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ wheels
        B[list(self.arm_indices), range(wheels.shape[1], self.n_inputs)] = 1.0
        return B

    def wheel_speeds(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """ψ̇ = H [v_x, v_y, ω] (rad/s, counted positive rolling forward)."""
        self._vector(q, self.nq, "q")
        v = self._vector(v, self.n_reduced, "v")
        return self.axle.wheel_speed_matrix() @ v[:3]
