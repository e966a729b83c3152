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
    """The friction rows for tyre friction coefficient ``mu``; ``size`` of them for the robot
    it was made for (:meth:`of`)."""

    mu: float
    size: int

    @classmethod
    def of(cls, robot: Robot, mu: float) -> FrictionBarrier:
        """The rows for ``robot``'s tyres; an InputError where the lateral split is open."""
        support = robot_support(robot)
        if support.roller_angles is not None:
            return cls(mu, 2 * support.tyres)
        axles = support.axles
        if len(axles) > 2:
            x = [round(float(p), 6) for p in support.points[:support.tyres, 0]]
            raise InputError(f"limits.hold_friction: the tyres of {robot.name!r} stand on "
                             f"{len(axles)} axles (x = {x} m in the platform frame); the "
                             "friction rows need one or two (their lateral forces are then fixed)")
        return cls(mu, 2 * support.tyres + sum(2 ** (len(axle) + 1) for axle in axles))

    def rows(self, robot: Robot, terms: Terms) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(a, b, c): the rows a v̇ + c τ + b ≥ 0."""
        support = robot_support(robot)
        cmap = contact_map(robot, terms)
        tyres, n = support.tyres, terms.v.size
        # every map on [v̇, 1, τ]
        torque = np.zeros((1, robot.n_inputs))
        loads = self.mu * np.hstack((cmap.loads[:tyres], np.repeat(torque, tyres, axis=0)))
        forward = np.hstack((cmap.traction, cmap.spin))
        if support.roller_angles is not None:
            along = forward / np.cos(np.asarray(support.roller_angles))[:, None]
            stacked = np.vstack((loads - along, loads + along))
            return stacked[:, :n], stacked[:, n], stacked[:, n + 1:]
        wrench = np.hstack((cmap.wrench, np.repeat(torque, 6, axis=0)))
        heading = cmap.rotation[:, 0]
        lateral = heading[0] * wrench[1] - heading[1] * wrench[0]
        x, y = support.points[:tyres].T
        axles = support.axles
        if len(axles) == 1:
            totals = [lateral]
        else:  # rear (x_b), front (x_a)
            x_b, x_a = (float(x[list(axle)].mean()) for axle in axles)
            moment = wrench[5] + y @ forward
            totals = [(x_a * lateral - moment) / (x_a - x_b),
                      (moment - x_b * lateral) / (x_a - x_b)]
        rows = [loads - forward, loads + forward]
        for axle, total in zip(axles, totals, strict=True):
            index = list(axle)
            signs = np.array(list(itertools.product((-1.0, 1.0), repeat=len(axle) + 1)))
            rows.append(loads[index].sum(axis=0) - signs[:, :-1] @ forward[index]
                        - signs[:, -1:] * total)
        stacked = np.vstack(rows)
        return stacked[:, :n], stacked[:, n], stacked[:, n + 1:]
