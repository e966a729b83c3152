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
J_p = J_v − [p_b]× J_ω the world-aligned linear Jacobian of that point ((J_v, J_ω): the columns
of Pinocchio's world-frame data.J, the spatial velocity at the world origin, of the joints
supporting the joint that carries body b) and q̇ = S v::

    ρ̇ = (nᵀ J_p S) v − nᵀ ṗ_obstacle(t)        (gradient · v + rate)

This is smooth where the witness points are unique and move continuously: sphere–anything
and cylinder side–cylinder side. Box–box and cylinder–box pairs (platform or links against
boxes) have kinks where the nearest feature changes (edges, parallel faces): ρ stays
Lipschitz, its gradient jumps there.

From Pinocchio's world-frame J of the state (computed once), the pairs' joint Jacobians J S
(one per carrying joint), point Jacobians, gradients and rates are one compiled call
(``gather_pair_rows``), as arrays (``pair_rows``), as one Proximity per pair (``proximities``), or
inside a caller's compiled call from their arguments (``row_arguments``: the distance
barriers' rows, wmm.control.distance_kernel).

Two paths give ρ, n and the witnesses. When every control body is a box, cylinder or sphere
(the paper's robot, the skid steer) the compiled GJK of wmm.world.convex_distance measures all
pairs of a state in one call, coal only the pairs it leaves unsolved (touching, penetrating);
a robot with a mesh body uses coal's ``computeDistances`` throughout. The compiled ρ agree
with coal's to its GJK tolerance (tests/test_convex_distance.py). On the compiled path the
clearance of a new state (the record of every step and sample) is one forward kinematics and
one compiled call, ``_least_distance`` (the placements and the pairs, from the flat buffers of
``pack_blocks``); the joint Jacobians are computed only when ``proximities`` needs them.

One forward kinematics per state. A caller that has run Pinocchio's kinematics at q on
``data`` (the distance barriers: centerOfMass at (q, q̇, Ṡ v), whose joint placements are
forwardKinematics(q)'s bit for bit) says so (``kinematics_at``); the measurements at q then
read those placements, and data.J comes from them by computeJointJacobians without q (the
same products as with q), or is the caller's where its jacobianCenterOfMass followed (the
distance barriers' centre of mass: the same products again). ``_kinematics`` tracks which q
data.oMi holds, so a state measured earlier is placed anew where data.oMi is read (coal's
unsolved pairs, ``body_placement``).

``ObstacleDistances.proximities(q, t)`` is the interface for constraint-based controllers
(e.g. a CBF ρ̇ + α ρ ≥ 0 is linear in v through ``gradient``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
from numba import njit

from wmm.errors import InputError
from wmm.flat_buffers import block, pack_blocks
from wmm.model.robot import Robot
from wmm.world.convex_distance import bounding_radius, pair_distances, shape_parameters
from wmm.world.obstacles import World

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


@dataclass(frozen=True)
class PairRows:
    """Pairs at (q, t) as arrays, row m for the m-th pair asked for (Proximity's fields)."""

    distances: np.ndarray
    normals: np.ndarray
    body_points: np.ndarray
    obstacle_points: np.ndarray
    point_jacobians: np.ndarray
    gradients: np.ndarray
    rates: np.ndarray


@njit(cache=True)
def _witness_jacobians(joint_jacobians, slots, points, normals, velocities):
    """Per pair m, from the world-frame J S of its joint (slot slots[m]: the spatial velocity
    at the world origin, (v_O, ω)): J_p S = (J S)_v − [p]× (J S)_ω, the gradient nᵀ J_p S and
    the rate −nᵀ ṗ_obstacle."""
    count, columns = len(slots), joint_jacobians.shape[2]
    point_jacobians = np.empty((count, 3, columns))
    gradients = np.zeros((count, columns))
    rates = np.empty(count)
    for m in range(count):
        js, n = joint_jacobians[slots[m]], normals[m]
        px, py, pz = points[m, 0], points[m, 1], points[m, 2]
        for c in range(columns):
            point_jacobians[m, 0, c] = js[0, c] - (py * js[5, c] - pz * js[4, c])
            point_jacobians[m, 1, c] = js[1, c] - (pz * js[3, c] - px * js[5, c])
            point_jacobians[m, 2, c] = js[2, c] - (px * js[4, c] - py * js[3, c])
            for i in range(3):
                gradients[m, c] += n[i] * point_jacobians[m, i, c]
        rates[m] = -(n[0] * velocities[m, 0] + n[1] * velocities[m, 1] + n[2] * velocities[m, 2])
    return point_jacobians, gradients, rates


@njit(cache=True)
def _joint_jacobians(carried, J, S):
    """(mask ∘ J) S per carrying joint (mask: ``_supporting_columns``): the world-frame
    Jacobian of its spatial velocity at the origin, in reduced velocities, (joints, 6, nr).
    Each entry is Σ_k in k's order; numpy's ``(mask * J) @ S`` (BLAS: its own order, fused
    multiply-adds) agrees to round-off, and exactly where every product is exact and at most
    two are non-zero (the planar bases: S's cos φ, sin φ meet J's unit base columns)."""
    count, nv, nr = carried.shape[0], J.shape[1], S.shape[1]
    out = np.empty((count, 6, nr))
    for slot in range(count):
        for row in range(6):
            for column in range(nr):
                total = 0.0
                for k in range(nv):
                    total += carried[slot, 0, k] * J[row, k] * S[k, column]
                out[slot, row, column] = total
    return out


@njit(cache=True)
def gather_pair_rows(carried, J, S, slots, chosen, distance, normal, body_point,
                     obstacle_point, velocity, obstacle_of_pair):
    """The pairs ``chosen`` (indices into the per-pair arrays distance … obstacle_of_pair;
    ``velocity`` per obstacle) gathered in their order, with their J_p S, gradients and rates
    (``_joint_jacobians`` of the world-frame J, then ``_witness_jacobians``)."""
    count = len(chosen)
    distances, pair_slots = np.empty(count), np.empty(count, dtype=np.int64)
    normals, body_points = np.empty((count, 3)), np.empty((count, 3))
    obstacle_points, velocities = np.empty((count, 3)), np.empty((count, 3))
    for m in range(count):
        k = chosen[m]
        distances[m], pair_slots[m] = distance[k], slots[k]
        for axis in range(3):
            normals[m, axis], body_points[m, axis] = normal[k, axis], body_point[k, axis]
            obstacle_points[m, axis] = obstacle_point[k, axis]
            velocities[m, axis] = velocity[obstacle_of_pair[k], axis]
    point_jacobians, gradients, rates = _witness_jacobians(
        _joint_jacobians(carried, J, S), pair_slots, body_points, normals, velocities)
    return distances, normals, body_points, obstacle_points, point_jacobians, gradients, rates


@njit(cache=True)
def _place_shapes(placements, rotations, translations, carriers, fixed, movers, starts, drifts,
                  t):
    """Bodies b: ᵒM_b = ᵒM_j(b) · ʲM_b (as updateGeometryPlacements: R = R_j R_b,
    p = R_j p_b + p_j; R_j, p_j: views of Pinocchio's data.oMi[j]); the obstacles ``movers``
    without waypoints: centre p_0 + w t."""
    for b in range(len(carriers)):
        rotation, translation = rotations[carriers[b]], translations[carriers[b]]
        for row in range(3):
            for column in range(4):
                value = 0.0
                for inner in range(3):
                    value += rotation[row, inner] * fixed[b, inner, column]
                if column == 3:
                    value += translation[row]
                placements[b, row, column] = value
        placements[b, 3, 3] = 1.0
    for m in range(len(movers)):
        for axis in range(3):
            placements[movers[m], axis, 3] = starts[m, axis] + drifts[m, axis] * t


@njit(cache=True)
def _place_waypointed(placements, velocities, objects, obstacles, times, points, segments,
                      drifts, t):
    """The obstacles on waypoints at time t (objects: their indices among the shapes,
    obstacles: in the world; their waypoints at segments[m]:segments[m + 1] of times, points):
    the centre p(t) + w t into their placement, ṗ(t) into velocities. p(t) as np.interp
    computes it (Obstacle.position): on the segment i with t_i ≤ t < t_{i+1}, slope · (t − t_i)
    + p_i, p_i at t = t_i; p_0 before the first waypoint, the last one from it on; ṗ(t) as
    Obstacle.velocity."""
    for m in range(len(objects)):
        first, last = segments[m], segments[m + 1]
        segment = -1  # the last waypoint at or before t (np.searchsorted(…, "right") − 1)
        while first + segment + 1 < last and times[first + segment + 1] <= t:
            segment += 1
        inside = 0 <= segment < last - first - 1
        at = first + max(segment, 0)
        for axis in range(3):
            velocity, position = drifts[m, axis], points[at, axis]
            if inside:
                slope = ((points[at + 1, axis] - points[at, axis])
                         / (times[at + 1] - times[at]))
                velocity = slope + drifts[m, axis]
                if times[at] != t:
                    position = slope * (t - times[at]) + points[at, axis]
            placements[objects[m], axis, 3] = position + drifts[m, axis] * t
            velocities[obstacles[m], axis] = velocity


@njit(cache=True)
def _least(values):
    """``values.min(initial=np.inf)``: the least entry, NaN if one is (as numpy's), inf for
    none; compiled, as numpy's reduction costs ~ an aba call on a few entries."""
    least = np.inf
    for value in values:
        if math.isnan(value):
            return value
        if value < least:
            least = value
    return least


@njit(cache=True)
def _closer(distance, reach):
    """``np.flatnonzero(distance < reach)`` (int64 indices), compiled as ``_least``."""
    return np.flatnonzero(distance < reach)


# the blocks of _Shapes's buffers: float constants, integer constants, float work
SIZES, BOUNDS, FIXED, STARTS, DRIFTS, TIMES, POINTS, WAYPOINT_DRIFTS, KINDS, FIRST, SECOND, \
    CARRIERS, MOVERS, WAYPOINTED, SEGMENTS, NEAREST, PLACEMENTS, DISTANCE, NORMAL, BODY_POINT, \
    OBSTACLE_POINT, REACH, VELOCITIES = range(23)


@njit(cache=True)
def _place_all(rotations, translations, floats, ints, work, t):
    """Every shape placed at the joint placements (rotations, translations) and time t, the
    obstacles on waypoints' velocities too (the blocks of _Shapes); returns the placements."""
    placements, waypointed = block(work, ints, PLACEMENTS), block(ints, ints, WAYPOINTED)[0]
    _place_shapes(placements, rotations, translations, block(ints, ints, CARRIERS)[0, 0],
                  block(floats, ints, FIXED), block(ints, ints, MOVERS)[0, 0],
                  block(floats, ints, STARTS)[0], block(floats, ints, DRIFTS)[0], t)
    _place_waypointed(placements, block(work, ints, VELOCITIES)[0], waypointed[0],
                      waypointed[1], block(floats, ints, TIMES)[0, 0],
                      block(floats, ints, POINTS)[0], block(ints, ints, SEGMENTS)[0, 0],
                      block(floats, ints, WAYPOINT_DRIFTS)[0], t)
    return placements


@njit(cache=True)
def _placed_distances(rotations, translations, floats, ints, work, flags, t, reach, shrink):
    """``_place_all``, then the pairs measured by ``pair_distances`` with this reach and
    ``shrink`` (flags: exact, unsolved per pair); returns (pairs left to coal, least ρ
    measured)."""
    placements = _place_all(rotations, translations, floats, ints, work, t)
    flags[0][:] = False
    return pair_distances(block(ints, ints, KINDS)[0, 0], block(floats, ints, SIZES)[0],
                          block(floats, ints, BOUNDS)[0, 0], placements,
                          block(ints, ints, FIRST)[0, 0], block(ints, ints, SECOND)[0, 0],
                          reach, shrink, block(work, ints, DISTANCE)[0, 0],
                          block(work, ints, NORMAL)[0], block(work, ints, BODY_POINT)[0],
                          block(work, ints, OBSTACLE_POINT)[0], flags[0], flags[1],
                          GJK_TOLERANCE)


@njit(cache=True)
def _least_distance(rotations, translations, floats, ints, work, flags, t):
    """Every shape placed at the joint placements (rotations, translations) and time t, and
    every pair measured as far as the least ρ needs: the blocks of _Shapes; flags: exact,
    unsolved per pair. Returns (pairs left to coal, least ρ measured).

    The pair nearest at the last call (NEAREST) first, alone: its ρ = U bounds the least ρ,
    so the others run with reach U and ``shrink`` (pair_distances): each pair nearer than U
    is measured (a solved GJK does not depend on its cutoff), the others keep lower bounds
    ≥ U, and the least ρ is the one the pairs in their order give from reach ∞."""
    placements = _place_all(rotations, translations, floats, ints, work, t)
    exact, unsolved, reach = flags[0], flags[1], block(work, ints, REACH)[0, 0]
    kinds, sizes, bounds = block(ints, ints, KINDS)[0, 0], block(floats, ints, SIZES)[0], \
        block(floats, ints, BOUNDS)[0, 0]
    first, second = block(ints, ints, FIRST)[0, 0], block(ints, ints, SECOND)[0, 0]
    distance, normal = block(work, ints, DISTANCE)[0, 0], block(work, ints, NORMAL)[0]
    body_point, obstacle_point = block(work, ints, BODY_POINT)[0], \
        block(work, ints, OBSTACLE_POINT)[0]
    nearest = block(ints, ints, NEAREST)[0, 0]
    exact[:] = False
    reach[:] = np.inf
    shrink = len(reach) >= 0  # True, as a value: a literal would compile pair_distances anew
    k = nearest[0]
    if k < len(first):
        pair_distances(kinds, sizes, bounds, placements, first[k:k + 1], second[k:k + 1],
                       reach[k:k + 1], shrink, distance[k:k + 1], normal[k:k + 1],
                       body_point[k:k + 1], obstacle_point[k:k + 1], exact[k:k + 1],
                       unsolved[k:k + 1], GJK_TOLERANCE)
        if exact[k]:
            reach[:] = distance[k]
    left, least = pair_distances(kinds, sizes, bounds, placements, first, second, reach,
                                 shrink, distance, normal, body_point, obstacle_point, exact,
                                 unsolved, GJK_TOLERANCE)
    for m in range(len(first)):
        if exact[m] and distance[m] == least:
            nearest[0] = m
    return left, least


def _supporting_columns(model: pin.Model, joints: list[int]) -> np.ndarray:
    """Per joint, 1 on the columns of data.J of the joints supporting it, else 0: (m, 1, nv)."""
    mask = np.zeros((len(joints), 1, model.nv))
    for slot, joint in enumerate(joints):
        for support in model.supports[joint]:
            start, width = model.idx_vs[support], model.nvs[support]
            mask[slot, 0, start:start + width] = 1.0
    return mask


class _Shapes:
    """The compiled path's flat arrays: every geometry's kind, size, bounding radius and
    placement (4 × 4; bodies from their joints' placements, read through live views of
    Pinocchio's data.oMi, obstacles from their motion), the pairs' measurements (ρ, n, the
    witnesses, the reach asked for; exact and unsolved in ``flags``; the pair nearest at the
    last ``_least_distance``) and the obstacles' velocities: views of the buffers ``floats``,
    ``ints``, ``work`` (``pack_blocks``, blocks SIZES … VELOCITIES) that ``_least_distance``
    reads in one call."""

    def __init__(self, geometry: pin.GeometryModel, parameters: list[tuple[int, np.ndarray]],
                 pairs: np.ndarray, joints: list[int], data: pin.Data, world: World,
                 obstacle_ids: list[int]):
        count, obstacles = len(pairs), world.obstacles
        bodies = geometry.geometryObjects[:len(parameters) - len(obstacle_ids)]
        placements = np.zeros((len(parameters), 4, 4))
        for index, obstacle in zip(obstacle_ids, obstacles, strict=True):
            placements[index] = obstacle.placement(0.0).homogeneous
        self.movers = [k for k, o in enumerate(obstacles) if o.moving and len(o.times) == 1]
        """The moving obstacles without waypoints (centre p_0 + w t: placed compiled)."""
        self.waypointed = [k for k, o in enumerate(obstacles) if len(o.times) > 1]
        """The obstacles on waypoints (placed compiled too: ``_place_waypointed``)."""
        walkers = [obstacles[k] for k in self.waypointed]
        self.ints, self.floats, self.work, views = pack_blocks(
            [np.array([size for _, size in parameters]),
             np.array([bounding_radius(kind, size) for kind, size in parameters]),
             np.array([body.placement.homogeneous for body in bodies]).reshape(-1, 4, 4),
             np.array([obstacles[k].points[0] for k in self.movers]).reshape(-1, 3),
             np.array([obstacles[k].drift for k in self.movers]).reshape(-1, 3),
             np.concatenate([np.zeros(0), *[o.times for o in walkers]]),
             np.vstack([np.zeros((0, 3)), *[o.points for o in walkers]]),
             np.array([o.drift for o in walkers]).reshape(-1, 3)],
            [np.array([kind for kind, _ in parameters], dtype=np.int64),
             pairs[:, 0].copy(), pairs[:, 1].copy(),
             np.array([joints.index(body.parentJoint) for body in bodies], dtype=np.int64),
             np.array([obstacle_ids[k] for k in self.movers], dtype=np.int64),
             np.array([[obstacle_ids[k] for k in self.waypointed], self.waypointed],
                      dtype=np.int64).reshape(2, -1),
             np.cumsum([0, *[len(o.times) for o in walkers]], dtype=np.int64),
             np.zeros(1, dtype=np.int64)],
            [placements, np.empty(count), np.empty((count, 3)), np.empty((count, 3)),
             np.empty((count, 3)), np.empty(count),
             np.array([o.velocity(0.0) for o in obstacles]).reshape(-1, 3)])
        (self.sizes, self.bounds, self.fixed, self.starts, self.drifts, self.times, self.points,
         self.waypoint_drifts, self.kinds, self.first, self.second, self.carriers,
         self.mover_index, self.waypoint_index, self.segments, _, self.placements, self.distance,
         self.normal, self.body_point, self.obstacle_point, self.reach,
         self.velocities) = views
        self.flags = np.zeros((2, count), dtype=bool)
        """exact, unsolved per pair."""
        self.rotations = tuple(data.oMi[joint].rotation for joint in joints)
        self.translations = tuple(data.oMi[joint].translation for joint in joints)
        """Views of data.oMi[j] of the carrying joints: the placements of the last kinematics."""


class ObstacleDistances:
    """Robot control bodies × obstacles, evaluated with Pinocchio and coal (or the compiled GJK
    when every body is a primitive shape). On the compiled path geometry_data.oMg (the
    GeometryModel's obstacle poses and the bodies' placements) follows the state only at a coal
    call: ``clear``, or a pair left to coal; ``body_placement`` is the body's at every state."""

    def __init__(self, robot: Robot, world: World, compiled: bool = True):
        """``compiled=False`` keeps coal's path for primitive bodies too (the reference)."""
        self.robot, self.world = robot, world
        self.model, self.data = robot.model, robot.model.createData()
        if robot.collision_model is None:
            raise InputError("obstacles need the robot's collision model (from its URDF)")
        geometry = robot.collision_model.copy()
        geometry.removeAllCollisionPairs()  # ours only: a composed model carries arm × base pairs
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
        joints = sorted({geometry.geometryObjects[b].parentJoint for b in bodies})
        self._slot = np.array([joints.index(geometry.geometryObjects[b].parentJoint)
                               for b, _ in self.pairs], dtype=np.int64)
        self._carried = _supporting_columns(self.model, joints)
        self._world_jacobian = self.data.J
        """data.J, Pinocchio's live view (the 6 × nv matrix createData sized, written in place
        by computeJointJacobians): one wrapper, not one per call (a copy would be refused)."""
        if self._world_jacobian.flags.owndata:
            raise RuntimeError("Pinocchio's data.J is not a view of its Data")
        self._obstacle_of_pair = np.array([k for _, k in self.pairs], dtype=np.int64)
        parameters = [shape_parameters(g.geometry) for g in geometry.geometryObjects]
        primitive = compiled and all(p is not None for p in parameters)
        count = len(self.pairs)
        self._shapes = None if not primitive else _Shapes(
            geometry, parameters,  # type: ignore[arg-type]
            np.array([(b, self.obstacle_ids[k]) for b, k in self.pairs], dtype=np.int64
                     ).reshape(-1, 2), joints, self.data, world, self.obstacle_ids)
        if self._shapes is None:
            self._distance, self._normal = np.empty(count), np.empty((count, 3))
            self._body_point, self._obstacle_point = np.empty((count, 3)), np.empty((count, 3))
            self._exact, self._unsolved = np.zeros((2, count), dtype=bool)
            self._reach = np.empty(count)
            self._velocity = np.array([o.velocity(0.0) for o in world.obstacles]).reshape(-1, 3)
        else:  # the compiled path's buffers (one call measures the clearance: _least_distance)
            shapes = self._shapes
            self._distance, self._normal = shapes.distance, shapes.normal
            self._body_point, self._obstacle_point = shapes.body_point, shapes.obstacle_point
            self._exact, self._unsolved = shapes.flags
            self._reach, self._velocity = shapes.reach, shapes.velocities
        """_exact: which entries of _distance are ρ (the others: lower bounds of ρ, at this
        state)."""
        self._covered, self._least, self._least_known = -np.inf, np.inf, False
        self._moving = [k for k, obstacle in enumerate(world.obstacles) if obstacle.moving]
        self._waypointed = [k for k, o in enumerate(world.obstacles) if len(o.times) > 1]
        """The obstacles whose velocity changes (the others keep their constant w)."""
        self._obstacle_objects = [geometry.geometryObjects[i] for i in self.obstacle_ids]
        self._objects_time = 0.0
        """The time of the obstacles' poses in the GeometryModel (coal's copy)."""
        self._time: float | None = None
        self._state: tuple[float, bytes] | None = None
        self._jacobians: bytes | None = None
        """q (its bytes) of the joint Jacobians in data.J, None when unknown: ours
        (computeJointJacobians: the rows alone read it) or a caller's (``kinematics_at``)."""
        self._kinematics: bytes | None = None
        """q (its bytes) of the joint placements in data.oMi, None when unknown: ours or a
        caller's forward kinematics on ``data`` (``kinematics_at``)."""
        self._measured = False
        self._margin: float | None = None

    @property
    def compiled(self) -> bool:
        """Whether the compiled GJK measures the pairs (every body a box, cylinder or sphere)."""
        return self._shapes is not None

    def _place_obstacles(self, t: float) -> None:
        """The obstacles' velocities at time t (anew only where waypoints make them change);
        on coal's path their poses too."""
        if self._time == t:
            return
        for k in self._waypointed:
            self._velocity[k] = self.world.obstacles[k].velocity(t)
        self._time = t
        if self._shapes is None:
            self._pose_obstacles()

    def _pose_obstacles(self) -> None:
        """coal's copy of the moving obstacles' poses at the current time, before a coal call
        (the compiled path places its own copy: ``_place``)."""
        if self._time is None or self._objects_time == self._time:
            return
        for k in self._moving:
            self._obstacle_objects[k].placement = self.world.obstacles[k].placement(self._time)
        self._objects_time = self._time

    def body_placement(self, body: int) -> pin.SE3:
        """ᵒM_b = ᵒM_j(b) · ʲM_b of control body ``body`` (an index into the GeometryModel) at the
        last state measured: geometry_data.oMg[body] after updateGeometryPlacements (the same
        product), which the compiled path does not call."""
        if self._state is not None:
            self._forward(np.frombuffer(self._state[1]), self._state[1])
        placed = self.geometry.geometryObjects[body]
        return self.data.oMi[placed.parentJoint] * placed.placement

    def kinematics_at(self, q: np.ndarray, jacobians: bool = False) -> None:
        """A caller has just run a forward kinematics at q on ``data`` (e.g. Pinocchio's
        centerOfMass at (q, q̇, a): the joint placements of forwardKinematics(q), bit for bit):
        the measurements at q use them instead of their own pass. data.J, which
        jacobianCenterOfMass rewrites, is taken as unknown unless ``jacobians``: the caller's
        jacobianCenterOfMass followed that pass (its backward pass writes every joint's
        columns oMi.act(S), computeJointJacobians' own products: tests/test_proximity_rows.py),
        and the rows at q read it as it is."""
        key = q.tobytes()
        self._kinematics, self._jacobians = key, key if jacobians else None

    def _forward(self, q: np.ndarray, key: bytes) -> None:
        """data.oMi at q (its bytes ``key``): Pinocchio's forward kinematics unless there."""
        if self._kinematics != key:
            pin.forwardKinematics(self.model, self.data, q)
            self._kinematics = key

    def _place(self, q: np.ndarray, t: float) -> None:
        """Kinematics and every body's placement at (q, t), once per state (coal's path:
        geometry_data.oMg; the compiled path: its own copy)."""
        state = (t, q.tobytes())
        if state == self._state:
            return
        self._place_obstacles(t)
        self._forward(q, state[1])
        if self._shapes is None:
            pin.updateGeometryPlacements(self.model, self.data, self.geometry, self.geometry_data)
        else:
            shapes = self._shapes
            _place_shapes(shapes.placements, shapes.rotations, shapes.translations,
                          shapes.carriers, shapes.fixed, shapes.mover_index, shapes.starts,
                          shapes.drifts, t)
            for k in self._waypointed:
                shapes.placements[self.obstacle_ids[k], :3, 3] = self.world.obstacles[k].position(t)
        self._exact.fill(False)
        self._state, self._measured = state, False

    def _keep(self, k: int, result: coal.DistanceResult) -> None:
        """Pair k's distance, normal (obstacle → body: minus coal's) and witnesses from coal."""
        self._distance[k] = result.min_distance
        self._normal[k] = -np.asarray(result.normal)
        self._body_point[k] = result.getNearestPoint1()
        self._obstacle_point[k] = result.getNearestPoint2()
        self._exact[k] = True

    def _update(self, q: np.ndarray, t: float, within: float = np.inf,
                reach: np.ndarray | None = None, least: bool = False) -> None:
        """The distances at (q, t) of every pair with ρ < ``within`` (or ρ_k < reach[k]; with
        ``least``: also the least ρ), once per state as far as already known (the obstacle
        controller and the distance barriers ask at the same state). Coal's path measures
        every pair; the compiled one leaves lower bounds where a pair is shown far enough
        apart, and coal the pairs it does not solve. Keeps ``_covered`` (every pair with ρ
        below it is measured) and ``_least`` (the least ρ measured). At a new state on the
        compiled path the placements and the measurements are one compiled call
        (``_placed_distances``)."""
        state, shapes = (t, q.tobytes()), self._shapes
        fresh = shapes is not None and state != self._state
        if not fresh:
            self._place(q, t)
            if self._measured and self._known(within, reach, least):
                return
        if shapes is None:  # the witnesses are read for the pairs asked for only
            pin.computeDistances(self.geometry, self.geometry_data)
            self._distance[:] = [result.min_distance
                                 for result in self.geometry_data.distanceResults]
            self._exact.fill(True)
            covered, smallest = np.inf, float(self._distance.min(initial=np.inf))
        else:
            if reach is None:
                self._reach.fill(within)
            covered = within if reach is None else float(_least(reach))
            wanted = self._reach if reach is None else reach
            if fresh:  # _place's work in the same call (the obstacles at t: _place_all)
                self._forward(q, state[1])
                left_to_coal, smallest = _placed_distances(
                    shapes.rotations, shapes.translations, shapes.floats, shapes.ints,
                    shapes.work, shapes.flags, t, wanted, least)
                self._time, self._state, self._measured = t, state, False
            else:
                left_to_coal, smallest = pair_distances(
                    shapes.kinds, shapes.sizes, shapes.bounds, shapes.placements, shapes.first,
                    shapes.second, wanted, least, self._distance, self._normal,
                    self._body_point, self._obstacle_point, self._exact, self._unsolved,
                    GJK_TOLERANCE)
            if left_to_coal:
                smallest = self._measure_unsolved(q, smallest)
            if least:  # a pair was skipped once shown no nearer than the least so far
                covered = min(covered, smallest)
        self._covered = max(self._covered, covered) if self._measured else covered
        # the least ρ measured is the least ρ when every pair nearer than it is measured
        self._least = smallest
        self._least_known = least or smallest < self._covered or self._covered == np.inf
        self._measured = True

    def _measure_unsolved(self, q: np.ndarray, smallest: float) -> float:
        """coal's distances of the pairs the compiled GJK left unsolved at q; the least of
        ``smallest`` and theirs."""
        self._forward(q, q.tobytes())
        self._pose_obstacles()
        pin.updateGeometryPlacements(self.model, self.data, self.geometry, self.geometry_data)
        for k in np.flatnonzero(self._unsolved).tolist():
            self._keep(k, pin.computeDistance(self.geometry, self.geometry_data, k))
            smallest = min(smallest, float(self._distance[k]))
        return smallest

    def _known(self, within: float, reach: np.ndarray | None, least: bool) -> bool:
        """Whether this state's measurements already answer the ask of ``_update``."""
        if least:
            return self._least_known
        if reach is None:
            return within <= self._covered
        return bool(np.all(self._exact | (self._distance >= reach)))

    def closer_than(self, q: np.ndarray, t: float, reach: np.ndarray) -> list[int]:
        """The pairs k (indices into ``pairs``) with ρ_k < reach[k] at (q, t). The compiled
        path measures every pair (one call); coal's path runs its collision test with a security
        margin per pair (bounding volumes first), far cheaper than its distances, and then only
        these pairs' distances are computed (``proximities(pairs=...)``)."""
        if self._shapes is not None:
            self._update(q, t, reach=np.asarray(reach, dtype=float))
            return _closer(self._distance, reach).tolist()
        self._place(q, t)
        for request, margin in zip(self.geometry_data.collisionRequests, reach, strict=True):
            request.security_margin = float(margin)
        self._margin = None
        pin.computeCollisions(self.geometry, self.geometry_data, False)
        return [k for k, result in enumerate(self.geometry_data.collisionResults)
                if result.isCollision()]

    def within_reach(self, q: np.ndarray, t: float, reach: np.ndarray) -> np.ndarray:
        """``closer_than(q, t, reach)`` as an array, those pairs measured for their rows
        (``row_arguments``)."""
        if self._shapes is None:
            return self._chosen(q, t, np.inf, self.closer_than(q, t, reach))
        self._update(q, t, reach=reach)
        return _closer(self._distance, reach)

    def distances(self, q: np.ndarray, t: float) -> np.ndarray:
        """Signed distance of every pair (ordered as ``pairs``) at (q, t)."""
        self._update(q, t)
        return self._distance.copy()

    def clear(self, q: np.ndarray, t: float, margin: float) -> bool:
        """Whether every pair is at least ``margin`` apart at (q, t): coal's collision test with
        that security margin, stopping at the first pair closer than it (much cheaper than
        every distance; the planners' validity check — on both paths: one C++ call with the
        kinematics, faster than the compiled path's placement copy)."""
        self._place_obstacles(t)
        self._pose_obstacles()
        if margin != self._margin:
            for request in self.geometry_data.collisionRequests:
                request.security_margin = margin
            self._margin = margin
        self._state = None  # the placements move to q; the distances cached are another state's
        self._kinematics = None
        return not pin.computeCollisions(self.model, self.data, self.geometry,
                                         self.geometry_data, q, True)

    def clearance(self, q: np.ndarray, t: float) -> float:
        """min over pairs of ρ: distance from the robot to the nearest obstacle (inf: none).
        At a new state on the compiled path: the kinematics and one compiled call
        (``_least_distance``: the placements and ``_update(least=True)``'s measurements), coal
        for the pairs it leaves unsolved."""
        state, shapes = (t, q.tobytes()), self._shapes
        if shapes is None or state == self._state:
            self._update(q, t, least=True)
            return self._least
        self._forward(q, state[1])
        left, least = _least_distance(shapes.rotations, shapes.translations, shapes.floats,
                                      shapes.ints, shapes.work, shapes.flags, t)
        self._time, self._state = t, state  # _least_distance placed the obstacles at t
        if left:
            least = self._measure_unsolved(q, least)
        self._covered, self._least, self._least_known, self._measured = least, least, True, True
        return least

    def body_position(self, body: int) -> np.ndarray:
        """ᵒp_b, the origin of control body ``body``'s placement at the last state placed: on the
        compiled path the row ``_place`` computed (bit-identical to ``body_placement``'s product,
        tests/test_proximity_rows.py), else ``body_placement``'s."""
        if self._shapes is None:
            return self.body_placement(body).translation
        return self._shapes.placements[body, :3, 3]

    def body_positions(self) -> np.ndarray:
        """Every control body's ``body_position`` (rows, in the GeometryModel's order) at the
        last state placed: on the compiled path a view of the placements ``_place`` computed."""
        if self._shapes is None:
            return np.array([self.body_placement(body).translation
                             for body in range(len(self.body_names))])
        return self._shapes.placements[:len(self.body_names), :3, 3]

    def _chosen(self, q: np.ndarray, t: float, within: float, pairs: list[int] | None
                ) -> np.ndarray:
        """The pairs ``proximities`` returns (module docstring), measured at (q, t)."""
        if pairs is None:
            self._update(q, t, within)
            if self._least >= within:  # every pair nearer than within is measured: none
                return np.zeros(0, dtype=np.int64)
            chosen = np.flatnonzero(self._distance < within)
            if self._shapes is None:
                results = self.geometry_data.distanceResults
                for k in chosen.tolist():
                    self._keep(k, results[k])
            return chosen
        if self._shapes is not None:
            self._place(q, t)
            if not (self._measured and all(self._exact[k] for k in pairs)):  # closer_than's
                reach = np.full(len(self.pairs), -np.inf)
                reach[pairs] = np.inf
                self._update(q, t, reach=reach)
        else:
            self._place(q, t)
            for k in pairs:
                self._keep(k, pin.computeDistance(self.geometry, self.geometry_data, k))
        return np.array(pairs, dtype=np.int64)

    def pair_rows(self, q: np.ndarray, t: float, pairs: list[int],
                  null_space: np.ndarray | None = None) -> PairRows:
        """The pairs listed (indices into ``pairs``) at (q, t) as arrays, one row per pair in
        their order: what ``proximities(q, t, pairs=pairs)`` returns, without a Python object
        per pair; ``null_space``: S(q) if the caller has it (Terms.S)."""
        return self._rows(q, self._chosen(q, t, np.inf, pairs), null_space)

    def _rows(self, q: np.ndarray, chosen: np.ndarray, null_space: np.ndarray | None = None
              ) -> PairRows:
        """The measured pairs ``chosen`` with their Jacobians and rates: one compiled call
        (``gather_pair_rows``)."""
        return PairRows(*gather_pair_rows(*self.row_arguments(q, chosen, null_space)))

    def row_arguments(self, q: np.ndarray, chosen: np.ndarray,
                      null_space: np.ndarray | None = None) -> tuple:
        """``gather_pair_rows``' arguments for the measured pairs ``chosen`` at the last state
        placed (q), from data.J (computed once per state): for a compiled caller that goes on from
        their rows (wmm.control.distance_kernel); ``null_space``: S(q) if the caller has it."""
        key = q.tobytes()
        if self._jacobians != key:
            if self._kinematics == key:  # data.J from the placements there (bit for bit)
                pin.computeJointJacobians(self.model, self.data)
            else:
                pin.computeJointJacobians(self.model, self.data, q)
                self._kinematics = key
            self._jacobians = key
        if null_space is None:
            null_space = self.robot.null_space(q)
        return (self._carried, self._world_jacobian, null_space, self._slot, chosen,
                self._distance, self._normal, self._body_point, self._obstacle_point,
                self._velocity, self._obstacle_of_pair)

    def proximities(self, q: np.ndarray, t: float, within: float = np.inf,
                    pairs: list[int] | None = None) -> list[Proximity]:
        """Every pair with ρ < ``within`` (or only the pairs listed, whatever their distance),
        with witness points, normal, Jacobians and rate."""
        chosen = self._chosen(q, t, within, pairs)
        if len(chosen) == 0:
            return []
        rows = self._rows(q, chosen)
        return [Proximity(self.body_names[self.pairs[k][0]], self.pairs[k][1],
                          float(rows.distances[m]), rows.normals[m], rows.body_points[m],
                          rows.obstacle_points[m], rows.point_jacobians[m], rows.gradients[m],
                          float(rows.rates[m]))
                for m, k in enumerate(chosen.tolist())]
