"""Friction rows for the limit QP: the driven wheels' tyre forces inside a linearized cone.

Each driven wheel w carries the forward force f_w and the lateral f_lat,w on the normal load N_w
(wmm.dynamics.contact); it grips while ‖(f_w, f_lat,w)‖ ≤ μ N_w. The cone is replaced by the
inscribed pyramid |f_w| + |f_lat,w| ≤ μ N_w (conservative: at most √2 below the cone, on its
diagonals). The lateral forces are known only through their sum f_lat = e_l · F_xy (the two
wheels act on one line; wmm.dynamics.contact), so the rows ask that *some* split f_lat,r +
f_lat,l = f_lat lies in both pyramids, which holds iff::

    μ N_w ∓ f_w ≥ 0                                   (each wheel, 4 rows)
    μ (N_r + N_l) − s_r f_r − s_l f_l − s f_lat ≥ 0   (s_r, s_l, s = ±1, 8 rows)

(the pyramids' lateral room μ N_w − |f_w| must add up to |f_lat|). N_w (the two-sided load map
wmm.model.support.Support.load_map: the loads while no contact lifts, exact for three
contacts), f_w and F are affine in v̇ at the state (wmm.dynamics.contact.contact_map), so
these are rows a v̇ + b ≥ 0 of relative degree 0: they hold the acceleration, hence τ, at the
current state. The reported friction use splits f_lat by the loads; a split within the
pyramids exists whenever the rows hold, so the reported use may still exceed the pyramid's by
the split rule (docs/contact.md).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from wmm.dynamics.contact import contact_map
from wmm.model.robot import Robot, Terms

_SIGNS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
"""(s_r, s_l, s) of the eight shared rows."""


@dataclass(frozen=True)
class FrictionBarrier:
    """The twelve pyramid rows for tyre friction coefficient ``mu``."""

    mu: float
    size: int = 12

    def rows(self, robot: Robot, terms: Terms) -> tuple[np.ndarray, np.ndarray]:
        cmap = contact_map(robot, terms)
        loads, forward = self.mu * cmap.loads[:2], cmap.traction
        heading = cmap.rotation[:, 0]
        lateral = heading[0] * cmap.wrench[1] - heading[1] * cmap.wrench[0]
        own = np.vstack((loads - forward, loads + forward))
        shared = (loads.sum(axis=0) - _SIGNS[:, :1] * forward[0] - _SIGNS[:, 1:2] * forward[1]
                  - _SIGNS[:, 2:] * lateral)
        stacked = np.vstack((own, shared))
        return stacked[:, :-1], stacked[:, -1]
