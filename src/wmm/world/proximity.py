"""Distances from the robot's control bodies to the obstacles, with witness points and Jacobians.

Control bodies: the robot's collision shapes from the URDF (for the paper's robot the platform
box and the two wheel discs = the footprint, the link 1 and link 2 cylinders) plus a sphere at
the end effector A. One pin.GeometryModel holds
them and the obstacles (attached to the universe, moved to their pose at time t); coal
computes, for each pair (body b, obstacle o), the signed distance ρ (negative when
penetrating), the witness points p_b, p_o and the unit normal n (from the obstacle to the
body, i.e. minus coal's normal).

Derivative. For convex shapes with a unique witness pair, the envelope theorem gives
dρ = nᵀ (dp_b − dp_o) with p_b the body-fixed point at the witness location, so with
J_p = J_lin − [p_b − o_j]× J_ang the world-aligned linear Jacobian of that point (joint j
carries body b) and q̇ = S v::

    ρ̇ = (nᵀ J_p S) v − nᵀ ṗ_obstacle(t)        (gradient · v + rate)

This is smooth where the witness points are unique and move continuously: sphere–anything
and cylinder side–cylinder side. Box–box and cylinder–box pairs (platform or links against
boxes) have kinks where the nearest feature changes (edges, parallel faces): ρ stays
Lipschitz, its gradient jumps there.

``ObstacleDistances.proximities(q, t)`` is the interface for constraint-based controllers
(e.g. a CBF ρ̇ + α ρ ≥ 0 is linear in v through ``gradient``).
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from wmm.errors import InputError
from wmm.model.robot import Robot
from wmm.world.obstacles import World

_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
EE_RADIUS = 0.06
"""Radius of the end-effector control sphere (the URDF's visual ball)."""
GJK_TOLERANCE = 1e-10
"""coal's default 1e-6 leaves errors ~1e-7 m on cylinder pairs; 1e-10 costs nothing measurable."""


@dataclass(frozen=True)
class Proximity:
    """One (control body, obstacle) pair at (q, t)."""

    body: str
    obstacle: int
    distance: float
    """Signed distance ρ (m); negative when penetrating."""
    normal: np.ndarray
    """Unit n, world frame, pointing from the obstacle to the body."""
    body_point: np.ndarray
    obstacle_point: np.ndarray
    point_jacobian: np.ndarray
    """J_p S, 3 × (n−1): velocity of the body point at the witness, ṗ_b = J_p S v."""
    gradient: np.ndarray
    """nᵀ J_p S = ∂ρ/∂q · S, (n−1,)."""
    rate: float
    """∂ρ/∂t = −nᵀ ṗ_obstacle, so ρ̇ = gradient · v + rate."""


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


class ObstacleDistances:
    """Robot control bodies × obstacles, evaluated with Pinocchio and coal."""

    def __init__(self, robot: Robot, world: World):
        self.robot, self.world = robot, world
        self.model, self.data = robot.model, robot.model.createData()
        if robot.collision_model is None:
            raise InputError("obstacles need the robot's collision model (from its URDF)")
        geometry = robot.collision_model.copy()
        geometry.removeAllCollisionPairs()  # pin.appendModel ([[mount]]) pairs base and part
        ee_frame = robot.model.frames[robot.ee_id]
        geometry.addGeometryObject(pin.GeometryObject(
            "ee", ee_frame.parentJoint, robot.ee_id, ee_frame.placement, coal.Sphere(EE_RADIUS)))
        bodies = list(range(geometry.ngeoms))
        self.obstacle_ids = [
            geometry.addGeometryObject(pin.GeometryObject(
                f"obstacle{i}", 0, 0, obstacle.placement(0.0), obstacle.geometry()))
            for i, obstacle in enumerate(world.obstacles)]
        self.pairs = [(b, k) for k in range(len(self.obstacle_ids)) for b in bodies]
        for body, k in self.pairs:
            geometry.addCollisionPair(pin.CollisionPair(body, self.obstacle_ids[k]))
        self.geometry = geometry
        self.body_names = [geometry.geometryObjects[b].name for b in bodies]
        self.geometry_data = pin.GeometryData(geometry)
        for request in self.geometry_data.distanceRequests:
            request.gjk_tolerance = GJK_TOLERANCE
        self._time: float | None = None
        self._state: tuple[float, bytes] | None = None
        self._measured = False
        self._margin: float | None = None

    def _place_obstacles(self, t: float) -> None:
        if self._time == t:
            return
        for k, obstacle in enumerate(self.world.obstacles):
            if obstacle.moving or self._time is None:
                self.geometry.geometryObjects[self.obstacle_ids[k]].placement = \
                    obstacle.placement(t)
        self._time = t

    def _place(self, q: np.ndarray, t: float) -> None:
        """Kinematics, joint Jacobians and every body's placement at (q, t), once per state."""
        state = (t, q.tobytes())
        if state == self._state:
            return
        self._place_obstacles(t)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.geometry, self.geometry_data)
        self._state, self._measured = state, False

    def _update(self, q: np.ndarray, t: float) -> None:
        """Every pair's distance at (q, t), once per state (the obstacle controller and the
        distance barriers ask at the same state)."""
        self._place(q, t)
        if not self._measured:
            pin.computeDistances(self.geometry, self.geometry_data)
            self._measured = True

    def closer_than(self, q: np.ndarray, t: float, reach: np.ndarray) -> list[int]:
        """The pairs k (indices into ``pairs``) with ρ_k < reach[k] at (q, t): coal's collision
        test with a security margin per pair (bounding volumes first), far cheaper than the
        distances; then only these pairs' distances are computed (``proximities(pairs=...)``)."""
        self._place(q, t)
        for request, margin in zip(self.geometry_data.collisionRequests, reach, strict=True):
            request.security_margin = float(margin)
        self._margin = None
        pin.computeCollisions(self.geometry, self.geometry_data, False)
        return [k for k, result in enumerate(self.geometry_data.collisionResults)
                if result.isCollision()]

    def distances(self, q: np.ndarray, t: float) -> np.ndarray:
        """Signed distance of every pair (ordered as ``pairs``) at (q, t)."""
        self._update(q, t)
        return np.array([result.min_distance for result in self.geometry_data.distanceResults])

    def clear(self, q: np.ndarray, t: float, margin: float) -> bool:
        """Whether every pair is at least ``margin`` apart at (q, t): coal's collision test with
        that security margin, stopping at the first pair closer than it (much cheaper than
        every distance; the planners' validity check)."""
        self._place_obstacles(t)
        if margin != self._margin:
            for request in self.geometry_data.collisionRequests:
                request.security_margin = margin
            self._margin = margin
        self._state = None  # the placements move to q; the distances cached are another state's
        return not pin.computeCollisions(self.model, self.data, self.geometry,
                                         self.geometry_data, q, True)

    def clearance(self, q: np.ndarray, t: float) -> float:
        """min over pairs of ρ: distance from the robot to the nearest obstacle (inf: none)."""
        return float(self.distances(q, t).min(initial=np.inf))

    def proximities(self, q: np.ndarray, t: float, within: float = np.inf,
                    pairs: list[int] | None = None) -> list[Proximity]:
        """Every pair with ρ < ``within`` (or only the pairs listed, whatever their distance),
        with witness points, normal, Jacobians and rate."""
        if pairs is None:
            self._update(q, t)
            results = list(enumerate(self.geometry_data.distanceResults))
        else:
            self._place(q, t)
            results = [(k, pin.computeDistance(self.geometry, self.geometry_data, k))
                       for k in pairs]
        S = self.robot.null_space(q)
        out = []
        for k, result in results:
            if result.min_distance >= within:
                continue
            body, obstacle_index = self.pairs[k]
            normal = -np.asarray(result.normal)
            point = np.asarray(result.getNearestPoint1())
            joint = self.geometry.geometryObjects[body].parentJoint
            jacobian = pin.getJointJacobian(self.model, self.data, joint, _WORLD)
            lever = point - self.data.oMi[joint].translation
            point_jacobian = (jacobian[:3] - _skew(lever) @ jacobian[3:]) @ S
            obstacle = self.world.obstacles[obstacle_index]
            out.append(Proximity(self.body_names[body], obstacle_index,
                                 float(result.min_distance), normal, point,
                                 np.asarray(result.getNearestPoint2()), point_jacobian,
                                 normal @ point_jacobian,
                                 float(-normal @ obstacle.velocity(t))))
        return out
