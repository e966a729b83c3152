"""ZMP rows for the limit QP: the zero-moment point kept a margin inside the support polygon.

The ZMP in the platform frame is p = Rᵀ(φ)(−n_ō,y, n_ō,x) / F_z (wmm.dynamics.contact); it is at
least ``margin`` inside edge e of the polygon (inward normal u_e, offset c_e; wmm.model.support)
iff u_e · p ≥ c_e + margin. Multiplied by F_z > 0 (the ground pushes; F_z = m (g + a_z) is far
from 0 on any real run) each edge gives one row linear in the ground wrench::

    u_eᵀ Rᵀ (−n_ō,y, n_ō,x) − (c_e + margin) F_z ≥ 0

and the wrench is affine in v̇ (wmm.dynamics.contact.contact_map): rows a v̇ + b ≥ 0 of relative
degree 0, holding the acceleration at the current state. While they hold, every edge keeps a
positive tip margin, so the robot cannot tip about it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wmm.dynamics.contact import contact_map, robot_support
from wmm.model.robot import Robot, Terms


@dataclass(frozen=True)
class ZMPBarrier:
    """One row per edge of the support polygon, the ZMP ``margin`` (m) inside it."""

    margin: float
    size: int

    @classmethod
    def of(cls, robot: Robot, margin: float) -> ZMPBarrier:
        """The rows for ``robot``'s support polygon."""
        return cls(margin, len(robot_support(robot).hull))

    def rows(self, robot: Robot, terms: Terms) -> tuple[np.ndarray, np.ndarray]:
        normals, offsets = robot_support(robot).edges
        cmap = contact_map(robot, terms)
        moments = cmap.rotation.T @ np.vstack((-cmap.wrench[4], cmap.wrench[3]))
        stacked = normals @ moments - (offsets + self.margin)[:, None] * cmap.wrench[2]
        return stacked[:, :-1], stacked[:, -1]
