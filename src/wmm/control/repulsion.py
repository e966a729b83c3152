"""Khatib's FIRAS repulsive potential on the robot's control bodies, in reduced velocities.

For each (body, obstacle) pair with signed distance ρ (wmm.world.proximity) and influence
distance ρ0 > 0, gain η > 0 (Khatib 1986, "Real-time obstacle avoidance")::

    φ_rep(ρ) = ½ η (1/ρ − 1/ρ0)²      for ρ < ρ0,   0 otherwise
    f(ρ)     = −dφ_rep/dρ = η (1/ρ − 1/ρ0) / ρ²  ≥ 0

φ_rep is C¹ at ρ = ρ0 (value and slope vanish). The force f n acts at the witness point p_b
along the normal n (obstacle → body); through J_p S it becomes a reduced generalized force::

    u_rep = Σ f(ρ_k) (J_p,k S)ᵀ n_k = Σ f(ρ_k) ∇_v ρ_k = −(∂/∂q Σ φ_rep) S

which is exactly minus the gradient of Σ φ_rep along the admissible directions (where ρ is
differentiable, see wmm.world.proximity). Added to the APF law (wmm.control.apf, eq. 19 form)
u = Sᵀ G + Jᵀ (K e − K_D Ẋ) + u_rep, static obstacles keep
V = φ_art + Σ φ_rep + ½ vᵀ Sᵀ M S v a Lyapunov function: dV/dt = −Ẋᵀ K_D Ẋ.

ρ ≤ 0 is a collision (the run is reported as collided, wmm.world.outcome); the formulas use
max(ρ, ρ_floor) there so the input stays finite.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wmm.errors import InputError, shown
from wmm.files.tomlfile import is_number
from wmm.world.proximity import Proximity

RHO_FLOOR = 1e-3
"""m: ρ is clamped here from below (only reached in collision)."""


@dataclass(frozen=True)
class FIRAS:
    """φ_rep = ½ η (1/ρ − 1/ρ0)² inside the influence distance ρ0."""

    eta: float
    rho0: float

    def __post_init__(self) -> None:
        for name in ("eta", "rho0"):
            value = getattr(self, name)
            if not (is_number(value) and np.isfinite(value) and value > 0):
                raise InputError(f"planner.{name} must be a positive number, got {shown(value)}")

    def potential(self, rho: float) -> float:
        """φ_rep(ρ)."""
        if rho >= self.rho0:
            return 0.0
        return 0.5 * self.eta * (1.0 / max(rho, RHO_FLOOR) - 1.0 / self.rho0) ** 2

    def magnitude(self, rho: float) -> float:
        """f(ρ) = −dφ_rep/dρ."""
        if rho >= self.rho0:
            return 0.0
        rho = max(rho, RHO_FLOOR)
        return self.eta * (1.0 / rho - 1.0 / self.rho0) / rho**2

    def total_potential(self, proximities: Sequence[Proximity]) -> float:
        """Σ φ_rep over the pairs."""
        return sum(self.potential(p.distance) for p in proximities)

    def reduced_force(self, proximities: Sequence[Proximity], size: int) -> np.ndarray:
        """u_rep = Σ f(ρ_k) ∇_v ρ_k, (n−1,)."""
        force = np.zeros(size)
        for p in proximities:
            force += self.magnitude(p.distance) * p.gradient
        return force
