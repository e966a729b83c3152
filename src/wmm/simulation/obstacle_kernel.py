"""The obstacle controller's force u_ext = u_rep + u_vortex of a state, in one compiled call.

The readable path (wmm.control.obstacle_apf.ObstacleAPFController.obstacle_force) goes from
the state through wmm.world.proximity.ObstacleDistances (its compiled GJK path) to a list of
Proximity records, then sums the forces in Python. The compiled closed loop
(wmm.simulation.compiled) has already computed, at the state, the joint placements ᵒM_j and
the world-frame joint Jacobians J (Pinocchio's ``crba`` with Convention.WORLD, or
``computeAllTerms``) and S (the kernel's ``prepare``); from those live buffers one call here

1. places the bodies, ᵒM_b = ᵒM_j(b) · ʲM_b, and the obstacles at t: p_0 + w t, or on their
   waypoints p(t) = interp(t; t_i, p_i) + w t with velocity ṗ(t) = (p_{i+1} − p_i) /
   (t_{i+1} − t_i) + w on its segment, w outside (wmm.world.obstacles);
2. measures ρ, n and the witness p_b of every pair within the influence distance ρ0
   (wmm.world.convex_distance.pair_distances: bounding balls and separating planes cull the
   others, which keep lower bounds ≥ ρ0);
3. per pair within ρ0: J S of its body's joint (the columns of J of the supporting joints),
   J_p S = (J S)_v − [p_b]× (J S)_ω and ∇_v ρ = nᵀ J_p S (wmm.world.proximity);
4. sums u_rep = Σ f(ρ_k) ∇_v ρ_k (wmm.control.repulsion), u_vortex = κ Σ f(ρ_k) (ẑ × n_k)ᵀ
   J_p,k S with ẑ × n = (−n_y, n_x, 0) (wmm.control.vortex), and Σ φ_rep(ρ_k) for the records.

Each step is the readable path's arithmetic in its order (the same compiled functions where
they are compiled there), so the force is bit-identical to it (tests/test_obstacle_kernel.py).
A pair the GJK leaves unsolved (the shapes touch or penetrate: a collision) is coal's: the call
returns their number without a force, and the caller takes the readable path for that state.

The constants and work arrays travel in three flat buffers, their blocks addressed through the
header of ``ints`` (as the kernel's consts and index): numba unboxes every array argument at
every call, and the 36 arrays of a direct call cost more than its arithmetic.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit

from wmm.control.repulsion import RHO_FLOOR
from wmm.world.convex_distance import pair_distances, shape_parameters
from wmm.world.proximity import (
    GJK_TOLERANCE,
    ObstacleDistances,
    _joint_jacobians,
    _place_shapes,
    _place_waypointed,
    _Shapes,
    _supporting_columns,
    _witness_jacobians,
    block,
    pack_blocks,
)


@njit(cache=True)
def _firas(eta, rho0, floor, square, rho):
    """(f(ρ), φ_rep(ρ)) as wmm.control.repulsion.FIRAS computes them, in its order of
    operations; ``square`` = 2.0 arrives as a value so that (…)² is C's pow(…, 2), as Python's
    ``**2`` is (a constant 2 would be folded into a product, which differs from pow in the last
    bit for about one ρ in a thousand)."""
    if rho >= rho0:
        return 0.0, 0.0
    rho = max(rho, floor)
    return (eta * (1.0 / rho - 1.0 / rho0) / rho**square,
            0.5 * eta * (1.0 / rho - 1.0 / rho0) ** square)


# the blocks of the flat buffers: their starts and shapes (three dimensions) in the header of
# ``ints``; float constants, integer constants, float work (the last state's numbers)
SIZES, BOUNDS, FIXED, STARTS, DRIFTS, TIMES, POINTS, WAYPOINT_DRIFTS, CARRIED, GAINS, \
    KINDS, FIRST, SECOND, CARRIERS, MOVERS, WAYPOINTED, SEGMENTS, SLOTS, OBSTACLE_OF_PAIR, OUT, \
    PLACEMENTS, DISTANCE, NORMAL, BODY_POINT, OBSTACLE_POINT, REACH, VELOCITIES = range(27)
BLOCKS = 27
"""Blocks SIZES … GAINS are floats, KINDS … OUT ints, PLACEMENTS … VELOCITIES work
(wmm.world.proximity.pack_blocks)."""


@njit(cache=True)
def obstacle_terms(rotations, translations, J, S, consts, ints, floats, work, flags, t,
                   with_potential):
    """u_ext = u_rep + u_vortex at the state of the joint placements (rotations,
    translations), J and S, time t, into consts at ints[OUT] (and there Σ φ_rep too if
    ``with_potential``): the shapes and pairs as wmm.world.proximity keeps them, in the blocks
    of ``floats``, ``ints`` and ``work``; flags: exact, unsolved per pair. Returns the number
    of pairs left to coal (then nothing is written: the caller's readable path answers)."""
    placements = block(work, ints, PLACEMENTS)
    distance, reach = block(work, ints, DISTANCE)[0, 0], block(work, ints, REACH)[0, 0]
    normal, body_point = block(work, ints, NORMAL)[0], block(work, ints, BODY_POINT)[0]
    velocities = block(work, ints, VELOCITIES)[0]
    exact, unsolved = flags[0], flags[1]
    waypointed = block(ints, ints, WAYPOINTED)[0]
    _place_shapes(placements, rotations, translations, block(ints, ints, CARRIERS)[0, 0],
                  block(floats, ints, FIXED), block(ints, ints, MOVERS)[0, 0],
                  block(floats, ints, STARTS)[0], block(floats, ints, DRIFTS)[0], t)
    _place_waypointed(placements, velocities, waypointed[0], waypointed[1],
                      block(floats, ints, TIMES)[0, 0], block(floats, ints, POINTS)[0],
                      block(ints, ints, SEGMENTS)[0, 0],
                      block(floats, ints, WAYPOINT_DRIFTS)[0], t)
    gains = block(floats, ints, GAINS)[0, 0]
    eta, rho0, gain, floor, square = gains[0], gains[1], gains[2], gains[3], gains[4]
    exact[:] = False
    reach[:] = rho0
    shrink = len(distance) < 0  # False, as a value: a literal would compile pair_distances anew
    left, least = pair_distances(
        block(ints, ints, KINDS)[0, 0], block(floats, ints, SIZES)[0],
        block(floats, ints, BOUNDS)[0, 0], placements, block(ints, ints, FIRST)[0, 0],
        block(ints, ints, SECOND)[0, 0], reach, shrink, distance, normal, body_point,
        block(work, ints, OBSTACLE_POINT)[0], exact, unsolved, GJK_TOLERANCE)
    if left:
        return left
    out = block(ints, ints, OUT)[0, 0]
    force, potential = consts[out[0]:out[0] + S.shape[1]], consts[out[1]:out[1] + 1]
    for c in range(len(force)):
        force[c] = 0.0
    if with_potential:
        potential[0] = 0.0
    chosen = np.empty(len(distance), dtype=np.int64)  # the pairs within ρ0, as proximities
    count = 0
    for k in range(len(distance)):
        if least < rho0 and distance[k] < rho0:
            chosen[count] = k
            count += 1
    if count == 0:
        return 0
    slots, obstacles = block(ints, ints, SLOTS)[0, 0], block(ints, ints, OBSTACLE_OF_PAIR)[0, 0]
    chosen_slots, normals = np.empty(count, dtype=np.int64), np.empty((count, 3))
    points, obstacle_velocities = np.empty((count, 3)), np.empty((count, 3))
    for m in range(count):
        k = chosen[m]
        chosen_slots[m] = slots[k]
        for axis in range(3):
            normals[m, axis], points[m, axis] = normal[k, axis], body_point[k, axis]
            obstacle_velocities[m, axis] = velocities[obstacles[k], axis]
    point_jacobians, gradients, _ = _witness_jacobians(
        _joint_jacobians(block(floats, ints, CARRIED), J, S), chosen_slots, points, normals,
        obstacle_velocities)
    swirl = np.zeros(len(force))
    for m in range(count):
        rho = distance[chosen[m]]
        magnitude, phi = _firas(eta, rho0, floor, square, rho)
        nx, ny = normals[m, 0], normals[m, 1]
        for c in range(len(force)):
            force[c] += magnitude * gradients[m, c]
            swirl[c] += magnitude * (-ny * point_jacobians[m, 0, c]
                                     + nx * point_jacobians[m, 1, c])
        if with_potential:
            potential[0] += phi
    if gain != 0.0:
        for c in range(len(force)):
            force[c] += gain * swirl[c]
    return 0


class ObstacleTerms:
    """The arguments of ``obstacle_terms`` for one obstacle controller, read from the compiled
    loop's Pinocchio ``data`` (live views of its joint placements and J), its S (a live view
    of the kernel state) and the kernel's ``consts`` (u_ext and its potential at
    ``force_at``, ``potential_at``): ``arguments(t, with_potential)`` completes them."""

    def __init__(self, distances: ObstacleDistances, eta: float, rho0: float, vortex: float,
                 data: pin.Data, S: np.ndarray, consts: np.ndarray, force_at: int,
                 potential_at: int):
        geometry, world = distances.geometry, distances.world
        bodies = geometry.geometryObjects[:len(distances.body_names)]
        joints = sorted({body.parentJoint for body in bodies})
        parameters = [shape_parameters(g.geometry) for g in geometry.geometryObjects]
        pairs = np.array([(b, distances.obstacle_ids[k]) for b, k in distances.pairs],
                         dtype=np.int64).reshape(-1, 2)
        shapes = _Shapes(geometry, parameters, pairs, joints, data,  # type: ignore[arg-type]
                         world, distances.obstacle_ids)
        count = len(distances.pairs)
        self.ints, self.floats, self.work, _ = pack_blocks(
            [shapes.sizes, shapes.bounds, shapes.fixed, shapes.starts, shapes.drifts,
             shapes.times, shapes.points, shapes.waypoint_drifts,
             _supporting_columns(distances.model, joints),
             np.array([eta, rho0, vortex, RHO_FLOOR, 2.0])],
            [shapes.kinds, shapes.first, shapes.second, shapes.carriers, shapes.mover_index,
             shapes.waypoint_index, shapes.segments,
             np.array([joints.index(bodies[b].parentJoint) for b, _ in distances.pairs],
                      dtype=np.int64),
             np.array([k for _, k in distances.pairs], dtype=np.int64),
             np.array([force_at, potential_at], dtype=np.int64)],
            [shapes.placements, np.empty(count), np.empty((count, 3)), np.empty((count, 3)),
             np.empty((count, 3)), np.empty(count), shapes.velocities.copy()])
        self.fixed = (shapes.rotations, shapes.translations, data.J, S, consts, self.ints,
                      self.floats, self.work, np.zeros((2, count), dtype=bool))

    def arguments(self, t: float, with_potential: bool) -> tuple:
        """Every argument of ``obstacle_terms`` at time t."""
        return (*self.fixed, t, with_potential)
