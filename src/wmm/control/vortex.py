"""Escaping APF local minima with a vortex (tangential) field around the obstacles.

Plain APF stalls where the attractive and repulsive forces cancel, e.g. in front of a wall
between start and goal. A vortex field (De Medio & Oriolo 1991; "circulatory" fields) adds,
at each witness point, the FIRAS force rotated by 90° about the vertical::

    t_k = ẑ × n_k,   u_vortex = κ Σ f(ρ_k) (J_p,k S)ᵀ t_k

|t_k| is the horizontal part of n_k, so the field fades smoothly where the normal is vertical
(a body above an obstacle) and is continuous wherever n_k is. The sign of κ fixes one
circulation sense for every obstacle (κ > 0 counter-clockwise seen from above), so
neighbouring obstacles push the same way along a shared wall and the robot slides along it
instead of stalling. The field is not a gradient: with it V = φ_art + Σ φ_rep + kinetic
energy is no longer guaranteed to decrease (dV/dt = −Ẋᵀ K_D Ẋ + vᵀ u_vortex).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wmm.control.repulsion import FIRAS
from wmm.world.proximity import Proximity

_UP = np.array([0.0, 0.0, 1.0])


def vortex_force(firas: FIRAS, gain: float, proximities: Sequence[Proximity],
                 size: int) -> np.ndarray:
    """u_vortex = κ Σ f(ρ_k) (J_p,k S)ᵀ (ẑ × n_k), (n−1,)."""
    force = np.zeros(size)
    for p in proximities:
        force += firas.magnitude(p.distance) * (np.cross(_UP, p.normal) @ p.point_jacobian)
    return gain * force
