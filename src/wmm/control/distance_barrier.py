"""Distance barriers for the limit QP: h = ρ − margin for every (control body, obstacle) pair.

ρ is the signed distance of wmm.world.proximity (coal), with unit normal n from the obstacle to the
body and ρ̇ = (nᵀ J_p S) v − nᵀ ṗ_o for the body point p at the witness. The QP (wmm.control.limits)
needs h to relative degree 2, ḧ = (∂h/∂q·S) v̇ + drift, with::

    drift = nᵀ (p̈ at v̇ = 0) − nᵀ p̈_o   (+ ṅᵀ (ṗ − ṗ_o), dropped)

p̈ at v̇ = 0 is the classical acceleration of the body-fixed point at q̈ = Ṡ v: with the joint's
origin o, ω, α and the spatial linear velocity/acceleration v_o, a_o (world axes, Pinocchio's
forward kinematics) and r = p − o, p̈ = a_o + ω × v_o + α × r + ω × (ω × r). Obstacles move with
piecewise-constant velocity (wmm.world.obstacles), so p̈_o = 0 between waypoints.

The dropped term. For a sphere body (the end-effector sphere), p is taken at its centre c and
ρ = dist(c, O) − radius: the distance to a convex set is a convex function of c − p_o, whose
Hessian term ṅᵀ(ċ − ṗ_o) ≥ 0, so dropping it under-estimates ḧ and the barrier stays
conservative (exact for the sign of safety). For the platform box and link cylinders, the
witness slides over the surfaces and the term has no sign: there the barrier is an
approximation (it also inherits ρ's gradient jumps on box–box pairs, wmm.world.proximity).
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from wmm.control.barriers import PositionBarrier
from wmm.control.limits import Limits
from wmm.model.robot import Robot, Terms
from wmm.world.proximity import ObstacleDistances


def _point_drift(data: pin.Data, joint: int, point: np.ndarray) -> np.ndarray:
    """Classical acceleration of the body-fixed ``point`` (world) after forwardKinematics."""
    placement = data.oMi[joint]
    R = placement.rotation
    omega, v_o = R @ data.v[joint].angular, R @ data.v[joint].linear
    alpha, a_o = R @ data.a[joint].angular, R @ data.a[joint].linear
    r = point - placement.translation
    return a_o + _cross(omega, v_o) + _cross(alpha, r) + _cross(omega, _cross(omega, r))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (np.cross costs ~50 µs of axis handling per call)."""
    return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]))


class DistanceMeasure:
    """(h, ∂h/∂q·S, drift) for every pair of ``distances``, obstacles seen at ``terms.t``."""

    def __init__(self, distances: ObstacleDistances, margin: float):
        self.distances, self.margin = distances, margin
        self.size = len(distances.pairs)
        self._data = distances.model.createData()
        geometry = distances.geometry
        self._joints = [geometry.geometryObjects[body].parentJoint for body, _ in distances.pairs]
        self._sphere = [isinstance(geometry.geometryObjects[body].geometry, coal.Sphere)
                        for body, _ in distances.pairs]

    def __call__(self, robot: Robot, terms: Terms
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        near = self.distances.proximities(terms.q, terms.t)
        pin.forwardKinematics(robot.model, self._data, terms.q, terms.qdot,
                              robot.null_space_rate(terms.q, terms.v))
        placements = self.distances.geometry_data.oMg
        h, drift, rate = np.empty(self.size), np.empty(self.size), np.empty(self.size)
        dh = np.empty((self.size, len(terms.v)))
        for k, (pair, proximity) in enumerate(zip(self.distances.pairs, near, strict=True)):
            point = (placements[pair[0]].translation if self._sphere[k]
                     else proximity.body_point)
            h[k] = proximity.distance - self.margin
            dh[k] = proximity.gradient
            drift[k] = proximity.normal @ _point_drift(self._data, self._joints[k], point)
            rate[k] = proximity.rate
        return h, dh, drift, rate


def distance_barrier(distances: ObstacleDistances, limits: Limits) -> PositionBarrier:
    """The HOCBF rows ḧ + (α₁ + α₂) ḣ + α₁ α₂ h ≥ 0 for h = ρ − limits.distance_margin."""
    measure = DistanceMeasure(distances, limits.distance_margin)
    return PositionBarrier(measure, measure.size, limits.alpha_position)
