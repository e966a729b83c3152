"""The differential-drive base: rolling constraint, its null space and the wheel inputs.

The base moves in the plane through three joints ahead of the arm, q = [x, y, φ, ...]: (x, y)
is the point C of the platform that the URDF's yaw joint turns about, φ the heading (the
platform's x axis). The two driven wheels share one axle; P is its midpoint, at the offset
p = (p_x, p_y) from C in the platform frame (the paper: p = (−d, 0)), and b is the half-track.

Rolling without slipping (eq. 1): P has no lateral velocity. With e_f = (cos φ, sin φ) and
e_l = (−sin φ, cos φ)::

    A(q) q̇ = e_l · v_P = −ẋ sin φ + ẏ cos φ + p_x φ̇ = 0        (eq. 1–2, p_x = −d)

The null space of A is spanned by the reduced velocities v = [v1, v2, θ̇...], v1 the forward
speed of P (and of C), v2 = φ̇ (eq. 3–4): q̇ = S(q) v with::

    ẋ = v1 cos φ + v2 (p_y cos φ + p_x sin φ)
    ẏ = v1 sin φ + v2 (p_y sin φ − p_x cos φ)            (for p = (−d, 0): eq. 3)
    φ̇ = v2,  θ̇ = v[2:]

Wheel inputs. A wheel torque τ_w on a massless wheel of radius r pushes the platform with the
force (τ_w / r) e_f at the wheel centre; by virtual work its generalized force is
J_wᵀ e_f τ_w / r, J_w the wheel centre's linear Jacobian. Hence the wheel columns of B(q) and
the wheel speeds ψ̇_w = (J_w q̇)·e_f / r = B_wᵀ q̇. Projected on S, the wheels act on v1 and
v2 only, with a constant matrix, whatever φ and p (the lateral lever p_y cancels)::

    Sᵀ B = [[1/r, 1/r], [b/r, −b/r]] ⊕ I        (right wheel first; the arm joints direct)

so (Sᵀ B)⁻¹ exists for any r, b > 0. The paper's B(q) (appendix A) differs: see docs/errata.md.

Wheels as joints (``wheel_joints`` given; docs/robots.md). Each driven wheel keeps its joint, one
angle ψ_w about the axle, so q = [x, y, φ, ..., ψ_r, ..., ψ_l, ...] (Pinocchio's depth-first
order places the wheels; index maps, never fixed positions). The wheel's contact point c_w =
o_w − r e_z (o_w its centre, on the joint axis) must not slip. Its velocity is
v_w + ω_w × (−r e_z), and with ω_w = φ̇ e_z + ψ̇_w a_w (a_w = σ_w e_l the joint axis,
σ_w = ±1) its forward part gives one rolling row per wheel, next to the lateral row above
(m = 3)::

    e_f · v_w − r e_l · ω_w = e_f · v_w − σ_w r ψ̇_w = 0      (the wheel's rolling row of A)

(its lateral part is the row of eq. 1 at the wheel; the two wheels' rows agree by rigidity, so
their mean, P's row, is kept). Since e_f · v_w = v1 ± b v2 (right: +), S gains the constant
wheel rows ψ̇_w = σ_w (v1 ± b v2) / r; the base rows and Ṡ are those above, the arm rows the
identity, v is unchanged. A wheel torque τ_w (counted positive driving forward) is the joint
torque σ_w τ_w on ψ_w, so B = [σ_r e_ψr, σ_l e_ψl, e_arm...] is constant, and Sᵀ B is the same
matrix as for massless wheels: the controller does not change. The wheels' own inertia now
enters M; as it goes to 0 the reduced dynamics tend to the massless-wheel model above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DiffDriveBase:
    """Names of a URDF's planar base joints and wheels, and the wheel radius.

    The x, y and yaw joints must be the model's first three joints (prismatic along world X,
    prismatic along world Y, revolute about Z), so that q = [x, y, φ, arm...]. The wheel frames
    sit at the wheel centres. ``wheel_joints`` (right, left): the wheels' revolute joints,
    kept in q with rolling constraints; None: massless wheels fixed to the platform.
    """

    wheel_radius: float
    x_joint: str = "x"
    y_joint: str = "y"
    yaw_joint: str = "phi"
    right_wheel_frame: str = "right_wheel"
    left_wheel_frame: str = "left_wheel"
    wheel_joints: tuple[str, str] | None = None
    kind: str = "differential"
    """"differential", or "skid_steer": the wheel frames are then the two virtual wheels on the
    ICR line (wmm.model.skid_steer)."""
    side_links: tuple[tuple[str, ...], tuple[str, ...]] | None = None
    """A skid-steer base's real wheel links, right side then left (each side's torque is split
    equally between them); None: each wheel frame is one wheel."""

    @property
    def wheel_frames(self) -> tuple[str, str]:
        """The wheel frames, right then left."""
        return self.right_wheel_frame, self.left_wheel_frame

    @property
    def input_wheel_links(self) -> tuple[tuple[str, ...], ...]:
        """The URDF wheel links behind each wheel input τ_r, τ_l (two per side for a skid
        steer)."""
        if self.side_links is not None:
            return self.side_links
        return (self.right_wheel_frame,), (self.left_wheel_frame,)


@dataclass(frozen=True)
class AxleGeometry:
    """Where the axle is: P's offset from C in the platform frame, half-track, wheel radius."""

    offset: tuple[float, float]
    half_track: float
    wheel_radius: float

    def null_space(self, q: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Fill the base block (rows 0–2, columns 0–1) of S(q) (eq. 3) into ``out``."""
        px, py = self.offset
        c, s = math.cos(q[2]), math.sin(q[2])
        out[0, 0], out[1, 0] = c, s
        out[0, 1], out[1, 1], out[2, 1] = py * c + px * s, py * s - px * c, 1.0
        return out

    def null_space_derivative(self, q: np.ndarray, phidot: float) -> np.ndarray:
        """∂S/∂φ · φ̇ for the base block (rows x, y; columns v1, v2): the only part that varies."""
        px, py = self.offset
        c, s = math.cos(q[2]), math.sin(q[2])
        return phidot * np.array([[-s, px * c - py * s], [c, px * s + py * c]])

    def drift(self, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Fill Ṡ v (= null_space_derivative(q, v2) @ v[:2] in rows x, y) into ``out``."""
        px, py = self.offset
        c, s = math.cos(q[2]), math.sin(q[2])
        v1, v2 = float(v[0]), float(v[1])
        out[0] = v2 * (-s * v1 + (px * c - py * s) * v2)
        out[1] = v2 * (c * v1 + (px * s + py * c) * v2)
        return out

    def reduced_wheel_matrix(self) -> np.ndarray:
        """The constant 2×2 block of Sᵀ B acting on (v1, v2) from (τ_r, τ_l)."""
        r, b = self.wheel_radius, self.half_track
        return np.array([[1 / r, 1 / r], [b / r, -b / r]])
