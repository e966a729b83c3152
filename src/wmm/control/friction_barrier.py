"""Friction rows for the limit QP: every tyre's ground force inside a linearized cone.

Each tyre i carries the forward force f_i and the lateral g_i on the normal load N_i
(wmm.dynamics.contact); it grips while ‖(f_i, g_i)‖ ≤ μ N_i. N_i (the two-sided load map
wmm.model.support.Support.load_map: the loads while no contact lifts, exact for three
contacts), f_i and the ground wrench are affine in v̇ at the state, and f_i also in τ's part
that v̇ does not see (an omnidirectional base's wheel spin mode; wmm.dynamics.contact.contact_map),
so these are rows a v̇ + c τ + b ≥ 0 of relative degree 0: they hold the acceleration and the
torque at the current state.

Mecanum wheels (Support.roller_angles): the ground force is F_i = f_i / cos β_i along the
roller axis, one direction, so the cone is exactly μ N_i ∓ F_i ≥ 0 (2 rows per wheel).

Other tyres: the cone is replaced by the inscribed pyramid |f_i| + |g_i| ≤ μ N_i (conservative:
at most √2 below the cone, on its diagonals). The lateral forces are known only through the
ground's lateral force and yaw moment (wmm.dynamics.contact): the tyres of one axle
(Support.axles, the same x) act on one lateral line and can trade lateral force freely, so what
is fixed is each axle's total G_a — one axle (a differential drive): G = e_l · F_xy; two axles
at x_a, x_b (a skid steer's front and rear): from Σ G = e_l · F_xy and
Σ x_a G_a = n_ō,z + Σ y_i f_i, G_a = (m − x_b G) / (x_a − x_b). The rows ask that *some* split
of each G_a lies in its tyres' pyramids, which holds iff::

    μ N_i ∓ f_i ≥ 0                                   (each tyre, 2 rows)
    Σ_{i ∈ a} (μ N_i − s_i f_i) − s G_a ≥ 0           (each axle, every sign s_i, s = ±1)

(the pyramids' lateral room μ N_i − |f_i| must add up to |G_a|): 12 rows for a differential
drive, 24 for a skid steer. More than two axles leave the totals indeterminate: refused. The
reported friction use splits the lateral force by the loads; a split within the pyramids exists
whenever the rows hold, so the reported use may still exceed the pyramid's by the split rule
(docs/contact.md).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from wmm.dynamics.contact import contact_map, robot_support
from wmm.errors import InputError
from wmm.model.robot import Robot, Terms


@dataclass(frozen=True)
class FrictionBarrier:
    """The friction rows for tyre friction coefficient ``mu``: ``combination`` times the basis
    [N_i, f_i, e_l · F_xy, n_ō,z] (each an affine map of v̇ and τ, wmm.dynamics.contact), a
    constant matrix for the robot it was made for (:meth:`of`)."""

    mu: float
    size: int
    combination: np.ndarray

    @classmethod
    def of(cls, robot: Robot, mu: float) -> FrictionBarrier:
        """The rows for ``robot``'s tyres; an InputError where the lateral split is open."""
        support = robot_support(robot)
        tyres = support.tyres
        loads, forward = np.eye(2 * tyres + 2)[:tyres], np.eye(2 * tyres + 2)[tyres:2 * tyres]
        lateral, yaw = np.eye(2 * tyres + 2)[2 * tyres], np.eye(2 * tyres + 2)[2 * tyres + 1]
        if support.roller_angles is not None:  # the force along the roller, f_i / cos β_i
            along = forward / np.cos(np.asarray(support.roller_angles))[:, None]
            return cls(mu, 2 * tyres, np.vstack((mu * loads - along, mu * loads + along)))
        axles = support.axles
        x, y = support.points[:tyres].T
        if len(axles) > 2:
            raise InputError(f"limits.hold_friction: the tyres of {robot.name!r} stand on "
                             f"{len(axles)} axles (x = {[round(float(p), 6) for p in x]} m in "
                             "the platform frame); the friction rows need one or two (their "
                             "lateral forces are then fixed)")
        if len(axles) == 1:
            totals = [lateral]
        else:  # rear (x_b), front (x_a); m = n_ō,z + Σ y_i f_i
            x_b, x_a = (float(x[list(axle)].mean()) for axle in axles)
            moment = yaw + y @ forward
            totals = [(x_a * lateral - moment) / (x_a - x_b),
                      (moment - x_b * lateral) / (x_a - x_b)]
        rows = [mu * loads - forward, mu * loads + forward]
        for axle, total in zip(axles, totals, strict=True):
            index = list(axle)
            signs = np.array(list(itertools.product((-1.0, 1.0), repeat=len(axle) + 1)))
            rows.append(mu * loads[index].sum(axis=0) - signs[:, :-1] @ forward[index]
                        - signs[:, -1:] * total)
        combination = np.vstack(rows)
        return cls(mu, len(combination), combination)

    def rows(self, robot: Robot, terms: Terms) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(a, b, c): the rows a v̇ + c τ + b ≥ 0."""
        cmap = contact_map(robot, terms)
        tyres, n = len(cmap.traction), terms.v.size
        basis = np.zeros((2 * tyres + 2, n + 1 + robot.n_inputs))
        basis[:tyres, :n + 1] = cmap.loads[:tyres]
        basis[tyres:2 * tyres, :n + 1] = cmap.traction
        basis[tyres:2 * tyres, n + 1:] = cmap.spin
        heading = cmap.rotation[:, 0]
        basis[2 * tyres, :n + 1] = heading[0] * cmap.wrench[1] - heading[1] * cmap.wrench[0]
        basis[2 * tyres + 1, :n + 1] = cmap.wrench[5]
        stacked = self.combination @ basis
        return stacked[:, :n], stacked[:, n], stacked[:, n + 1:]
