"""The omnidirectional base: mecanum (or omni) wheels, a holonomic platform, no constraint.

The base moves in the plane through the joints x, y, φ ahead of the arm, as for the
differential drive (wmm.model.base), but it can move sideways: there is no rolling constraint
(m = 0, A(q) has no rows) and the reduced velocities are the platform's twist in its own frame
plus the arm rates, v = [v_x, v_y, ω, θ̇...] (n of them). With R(φ) the heading's rotation::

    q̇ = S(q) v,   S = R̃(φ) ⊕ I,   R̃(φ) = [[cos φ, −sin φ, 0], [sin φ, cos φ, 0], [0, 0, 1]]

so ẋ = v_x cos φ − v_y sin φ, ẏ = v_x sin φ + v_y cos φ, φ̇ = ω; S is orthogonal in its base
block, and Ṡ v = ∂S/∂φ ω · v has the rows x, y: ω (−v_x sin φ − v_y cos φ), ω (v_x cos φ −
v_y sin φ).

Wheels (locked, massless rollers in the sense of the paper). Wheel i sits at (x_i, y_i) in the
platform frame (its joint's child frame at the neutral pose), radius r, rolling forward along
the platform's x axis; its rollers touch the floor along the direction d_i = (cos β_i, sin β_i)
(β_i = ±45° for mecanum wheels, the roller angle). A roller turns freely about its own axis, so
the only velocity the wheel imposes is along d_i: the wheel centre's velocity
u_i = (v_x − ω y_i, v_y + ω x_i) must have the part along d_i that the wheel's rolling gives,
r ψ̇_i (e_x · d_i) = u_i · d_i, i.e.::

    ψ̇_i = H_i v_base,   H_i = [1, tan β_i, x_i tan β_i − y_i] / r      (the wheel speeds)

(for the usual layout, front right β = +45°: ψ̇ = (v_x + v_y + (l_x + l_y) ω) / r). By virtual
work, a torque τ_i on wheel i gives the platform the generalized force H_iᵀ τ_i on v_base, so::

    Sᵀ B = Hᵀ ⊕ I          (3 × N_w base block, then the arm joints direct)

and B = S⁻ᵀ (Sᵀ B) = R̃(φ) Hᵀ ⊕ I. With four wheels τ has n + 1 entries for n velocities; H must
have rank 3 (refused otherwise: e.g. all rollers parallel). The controllers' torque
τ = (Sᵀ B)⁺ u is the least-squares (minimum-norm) set of wheel torques that gives the reduced
force u exactly: Sᵀ B (Sᵀ B)⁺ = I. The default roller angles are the standard mecanum layout
(rollers forming an X seen from above): β_i = −45° · sign(x_i y_i).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wmm.errors import InputError


@dataclass(frozen=True)
class OmniBase:
    """Names of the planar base joints and the wheel frames, the radius and roller angles.

    As for wmm.model.base.DiffDriveBase, x, y, φ are the model's first three joints. The wheels
    are locked (massless rollers); ``roller_angles`` (radians, one per wheel) default to the
    standard mecanum layout (:meth:`OmniGeometry.standard`)."""

    wheel_radius: float
    wheel_frames: tuple[str, ...]
    roller_angles: tuple[float, ...] | None = None
    x_joint: str = "x"
    y_joint: str = "y"
    yaw_joint: str = "phi"

    @property
    def input_wheel_links(self) -> tuple[tuple[str, ...], ...]:
        """The URDF wheel link behind each wheel torque (one each)."""
        return tuple((frame,) for frame in self.wheel_frames)

    @property
    def wheel_joints(self) -> None:
        """No wheel joints: the wheels of an omnidirectional base are locked."""
        return None


@dataclass(frozen=True)
class OmniGeometry:
    """Wheel centres (x_i, y_i) in the platform frame, their radius and roller angles β_i."""

    positions: tuple[tuple[float, float], ...]
    wheel_radius: float
    roller_angles: tuple[float, ...]
    """Radians, one per wheel."""

    def __post_init__(self) -> None:
        if len(self.positions) != len(self.roller_angles) or len(self.positions) < 3:
            raise InputError(f"an omnidirectional base needs at least 3 wheels, each with a "
                             f"roller angle (got {len(self.positions)} wheels, "
                             f"{len(self.roller_angles)} angles)")
        if not (math.isfinite(self.wheel_radius) and self.wheel_radius > 0):
            raise InputError(f"wheel radius must be positive, got {self.wheel_radius}")
        if any(abs(math.cos(beta)) < 1e-6 for beta in self.roller_angles):
            raise InputError("a roller angle of ±90° transmits no rolling (the roller axis "
                             "along the axle)")
        if np.linalg.matrix_rank(self.wheel_speed_matrix()) < 3:
            raise InputError("the wheels cannot move the platform in every direction (their "
                             "roller geometry has rank < 3)")

    @classmethod
    def standard(cls, positions: tuple[tuple[float, float], ...],
                 wheel_radius: float) -> OmniGeometry:
        """The usual mecanum layout: β_i = −45° · sign(x_i y_i)."""
        angles = tuple(-math.copysign(math.pi / 4, x * y) for x, y in positions)
        return cls(positions, wheel_radius, angles)

    def wheel_speed_matrix(self) -> np.ndarray:
        """H (N_w × 3): the wheel speeds ψ̇ = H [v_x, v_y, ω]."""
        return np.array([[1.0, math.tan(beta), x * math.tan(beta) - y]
                         for (x, y), beta in zip(self.positions, self.roller_angles,
                                                 strict=True)]) / self.wheel_radius

    def null_space(self, q: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Fill the base block (rows and columns 0–2) of S(q) = R̃(φ) into ``out``."""
        c, s = math.cos(q[2]), math.sin(q[2])
        out[0, 0], out[0, 1], out[1, 0], out[1, 1], out[2, 2] = c, -s, s, c, 1.0
        return out

    def null_space_derivative(self, q: np.ndarray, omega: float) -> np.ndarray:
        """∂S/∂φ · ω for the base block (rows x, y; columns v_x, v_y)."""
        c, s = math.cos(q[2]), math.sin(q[2])
        return omega * np.array([[-s, -c], [c, -s]])

    def drift(self, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Fill Ṡ v (rows x, y) into ``out``."""
        c, s = math.cos(q[2]), math.sin(q[2])
        vx, vy, omega = float(v[0]), float(v[1]), float(v[2])
        out[0] = omega * (-s * vx - c * vy)
        out[1] = omega * (c * vx - s * vy)
        return out

    def reduced_wheel_matrix(self) -> np.ndarray:
        """Hᵀ (3 × N_w): the base block of Sᵀ B acting on v_base from the wheel torques."""
        return self.wheel_speed_matrix().T
