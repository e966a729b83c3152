"""The tip margin's arithmetic from the centroidal momentum's rate, compiled (numba): the last
step of wmm.dynamics.contact.tipping_test, after its Pinocchio call.

From ḣ_G = (ḣ_lin, ḣ_ang) at the centre of mass c, the base pose (x, y, φ), m g and the floor
height z_f (wmm.dynamics.contact's module docstring):

    F = ḣ_lin − m g   (F_z ≤ 0, or NaN: no pushing contact can carry it, margin −∞),
    a = c − (x, y, z_f),   n_ō = ḣ_ang + a × F   (its x and y components),
    p = Rᵀ(φ) (−n_ō,y, n_ō,x) / F_z   (the zero-moment point in the platform frame),
    margin = min over the edges (u, c) of u · p − c,

each operation in the order Python evaluates the readable formulas, so the value is theirs bit
for bit (the first least edge distance, as Python's ``min``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def tip_margin(rate: np.ndarray, com: np.ndarray, q: np.ndarray, weight: np.ndarray,
               floor: float, edges: np.ndarray) -> float:
    """The margin (m) from ḣ_G (``rate``), c, q's (x, y, φ), m g (``weight``), z_f and the
    support's edges (rows u_x, u_y, c)."""
    fx, fy, fz = rate[0] - weight[0], rate[1] - weight[1], rate[2] - weight[2]
    if not fz > 0:
        return -math.inf
    ax, ay, az = com[0] - q[0], com[1] - q[1], com[2] - floor
    nx, ny = rate[3] + ay * fz - az * fy, rate[4] + az * fx - ax * fz
    cos, sin = math.cos(q[2]), math.sin(q[2])
    px, py = (cos * -ny + sin * nx) / fz, (-sin * -ny + cos * nx) / fz
    least = edges[0, 0] * px + edges[0, 1] * py - edges[0, 2]
    for edge in range(1, len(edges)):
        distance = edges[edge, 0] * px + edges[edge, 1] * py - edges[edge, 2]
        if distance < least:
            least = distance
    return least
