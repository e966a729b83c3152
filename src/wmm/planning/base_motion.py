"""How the base moves along a planned path: the one interface the search, the shortcutting and
the timing use for every base kind.

A planned path is rows q_k = [x, y, φ, θ...]. What the planner needs from the base is small:
the planar point it plans (``point`` and its inverse ``platform``), OMPL's space of that point
and heading with its local paths (``state_space``), the base part of the reduced steps
Δσ_k (``steps``: v = Δσ_k ṡ along segment k, wmm.planning.reference) and the knots where the
base must stop (``cusps``). Two kinds:

**Axle** (differential drive, skid steer: the rolling constraint at the axle midpoint P, eq. 1).
The point is P = C + R(φ) o (o the axle offset in the platform frame, wmm.model.base); the
space is Reeds–Shepp curves of P with turning radius ρ, along which P has no lateral velocity,
so the base can follow them (v1 forward, v2 = v1 κ). The base steps are [Δs_k, Δφ_k], Δs_k the
signed forward travel of P, (P_{k+1} − P_k) · e_f(φ̄_k) with φ̄_k = (φ_k + φ_{k+1})/2 (exactly 0
below ROUNDING: a turn in place moves C about P, not P); where Δs changes sign (a cusp) the
robot stops. The path is then made turn–drive–turn legs (wmm.planning.shortcut).

**Holonomic** (omnidirectional: m = 0, v = [v_x, v_y, ω] the platform's twist in its own frame,
wmm.model.omni_base). The point is C itself; the space is SE(2) with straight local paths
(x, y linear, φ the shorter way round): a holonomic base drives any such segment, so OMPL's own
shortcutting (straight segments) gives a drivable path and no turn–drive–turn pass is needed.
Along segment k (p linear, φ linear in s) the body-frame velocity is R(φ(s))ᵀ Δp_k ṡ; the base
step is its value at the segment's mid heading,

    Δσ_k = [R(φ̄_k)ᵀ Δp_k, Δφ_k],   R(φ̄)ᵀ Δp = (Δx cos φ̄ + Δy sin φ̄, −Δx sin φ̄ + Δy cos φ̄),

which differs from the true body velocity inside the segment by a rotation of at most |Δφ_k|/2
(≤ 0.005 rad at the plan's 1 cm resolution with the SE(2) metric's heading weight 0.5); the
tracking law closes the gap (wmm.control.holonomic_tracking). No cusps: a change of direction is
a corner of the polyline, which the timing's bending bound |σ''| ṡ² ≤ a/2 already slows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from wmm.model.robot import Robot

ROUNDING = 1e-12
"""m: P's travel below this is rounding (a turn in place moves C about P, not P)."""


def wrap_angle(angle: float) -> float:
    """The angle on [−π, π)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


class BaseMotion(Protocol):
    """What the planner needs to know of how the base moves (module docstring)."""

    @property
    def holonomic(self) -> bool:
        """Whether any straight SE(2) segment is drivable (no turn–drive–turn pass)."""
        ...

    def point(self, q: np.ndarray) -> tuple[float, float]:
        """The planned point of configuration q."""
        ...

    def platform(self, px: float, py: float, phi: float) -> tuple[float, float]:
        """C = (x, y) from the planned point and the heading (the inverse of ``point``)."""
        ...

    def state_space(self, turning_radius: float) -> Any:
        """OMPL's space of the planned point and heading (bounds not set)."""
        ...

    def steps(self, q: np.ndarray) -> np.ndarray:
        """The base part of Δσ_k between consecutive rows of q, (N − 1) × base columns."""
        ...

    def cusps(self, steps: np.ndarray) -> np.ndarray:
        """(N,) booleans: the knots where the base must stop (ends excluded)."""
        ...


@dataclass(frozen=True)
class AxleMotion:
    """A base with a rolling constraint at its axle midpoint P (module docstring)."""

    offset: tuple[float, float]
    """o: P's offset from C in the platform frame (m)."""
    holonomic: bool = False

    def point(self, q: np.ndarray) -> tuple[float, float]:
        c, s = math.cos(q[2]), math.sin(q[2])
        ox, oy = self.offset
        return q[0] + c * ox - s * oy, q[1] + s * ox + c * oy

    def platform(self, px: float, py: float, phi: float) -> tuple[float, float]:
        c, s = math.cos(phi), math.sin(phi)
        ox, oy = self.offset
        return px - (c * ox - s * oy), py - (s * ox + c * oy)

    def state_space(self, turning_radius: float) -> Any:
        from ompl import base as ob

        return ob.ReedsSheppStateSpace(turning_radius)

    def steps(self, q: np.ndarray) -> np.ndarray:
        c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
        ox, oy = self.offset
        p = np.stack([q[:, 0] + c * ox - s * oy, q[:, 1] + s * ox + c * oy], axis=1)
        heading = (q[1:, 2] + q[:-1, 2]) / 2
        forward = np.diff(p[:, 0]) * np.cos(heading) + np.diff(p[:, 1]) * np.sin(heading)
        forward = np.where(np.abs(forward) > ROUNDING, forward, 0.0)
        return np.stack([forward, np.diff(q[:, 2])], axis=1)

    def cusps(self, steps: np.ndarray) -> np.ndarray:
        return np.r_[False, steps[1:, 0] * steps[:-1, 0] < 0, False]


@dataclass(frozen=True)
class HolonomicMotion:
    """An omnidirectional base: C moves in any direction (module docstring)."""

    holonomic: bool = True

    def point(self, q: np.ndarray) -> tuple[float, float]:
        return float(q[0]), float(q[1])

    def platform(self, px: float, py: float, phi: float) -> tuple[float, float]:
        return px, py

    def state_space(self, turning_radius: float) -> Any:
        from ompl import base as ob

        return ob.SE2StateSpace()

    def steps(self, q: np.ndarray) -> np.ndarray:
        heading = (q[1:, 2] + q[:-1, 2]) / 2
        c, s = np.cos(heading), np.sin(heading)
        dx, dy = np.diff(q[:, 0]), np.diff(q[:, 1])
        return np.stack([c * dx + s * dy, -s * dx + c * dy, np.diff(q[:, 2])], axis=1)

    def cusps(self, steps: np.ndarray) -> np.ndarray:
        return np.zeros(len(steps) + 1, dtype=bool)


def base_motion(robot: Robot) -> BaseMotion:
    """The base motion of the robot's kind: holonomic for an omnidirectional base, else the
    axle at the robot's offset."""
    if robot.base_kind == "omnidirectional":
        return HolonomicMotion()
    return AxleMotion(tuple(robot.axle.offset))
