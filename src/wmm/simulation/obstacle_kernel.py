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
    _place_shapes,
    _Shapes,
    _supporting_columns,
    _witness_jacobians,
)


@njit(cache=True)
def _place_waypointed(placements, velocities, objects, obstacles, times, points, segments,
                      drifts, t):
    """The obstacles on waypoints at time t (objects: their indices among the shapes,
    obstacles: in the world; their waypoints at segments[m]:segments[m + 1] of times, points):
    the centre interp(t) + w t into their placement, ṗ(t) into velocities."""
    for m in range(len(objects)):
        first, last = segments[m], segments[m + 1]
        stamps = times[first:last]
        for axis in range(3):
            placements[objects[m], axis, 3] = (np.interp(t, stamps, points[first:last, axis])
                                               + drifts[m, axis] * t)
        segment = np.searchsorted(stamps, t, side="right") - 1
        for axis in range(3):
            velocity = drifts[m, axis]
            if 0 <= segment < last - first - 1:
                slope = ((points[first + segment + 1, axis] - points[first + segment, axis])
                         / (stamps[segment + 1] - stamps[segment]))
                velocity = slope + drifts[m, axis]
            velocities[obstacles[m], axis] = velocity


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


@njit(cache=True)
def _joint_jacobians(carried, J, S):
    """(mask ∘ J) S per carrying joint: the world-frame Jacobian of its spatial velocity at the
    origin, in reduced velocities, (joints, 6, nr)."""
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
def obstacle_terms(rotations, translations, J, S, kinds, sizes, bounds, placements, first,
                   second, carriers, fixed, movers, starts, drifts, waypointed, times, points,
                   segments, waypoint_drifts, distance, normal, body_point, obstacle_point,
                   exact, unsolved, reach, slots, carried, obstacle_of_pair, velocities, gains,
                   t, force, potential, with_potential):
    """force ← u_rep + u_vortex at the state of the joint placements (rotations,
    translations), J and S, time t (and potential[0] ← Σ φ_rep if ``with_potential``); the
    shapes and pairs as wmm.world.proximity keeps them, gains = (η, ρ0, κ, ρ_floor, 2.0).
    Returns the number of pairs left to coal (then nothing is written: the caller's readable
    path answers)."""
    _place_shapes(placements, rotations, translations, carriers, fixed, movers, starts, drifts,
                  t)
    _place_waypointed(placements, velocities, waypointed[0], waypointed[1], times, points,
                      segments, waypoint_drifts, t)
    eta, rho0, gain, floor, square = gains[0], gains[1], gains[2], gains[3], gains[4]
    exact[:] = False
    reach[:] = rho0
    left, least = pair_distances(kinds, sizes, bounds, placements, first, second, reach, False,
                                 distance, normal, body_point, obstacle_point, exact, unsolved,
                                 GJK_TOLERANCE)
    if left:
        return left
    chosen = np.flatnonzero(distance < rho0) if least < rho0 else np.empty(0, dtype=np.int64)
    for c in range(len(force)):
        force[c] = 0.0
    if with_potential:
        potential[0] = 0.0
    if len(chosen) == 0:
        return 0
    normals = normal[chosen]
    point_jacobians, gradients, _ = _witness_jacobians(
        _joint_jacobians(carried, J, S), slots[chosen], body_point[chosen], normals,
        velocities[obstacle_of_pair[chosen]])
    swirl = np.zeros(len(force))
    for m in range(len(chosen)):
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
    loop's Pinocchio ``data`` (live views of its joint placements and J) and its S (a live
    view of the kernel state): ``arguments(t, with_potential)`` completes them for a call."""

    def __init__(self, distances: ObstacleDistances, eta: float, rho0: float, vortex: float,
                 data: pin.Data, S: np.ndarray, force: np.ndarray, potential: np.ndarray):
        geometry, world = distances.geometry, distances.world
        bodies = geometry.geometryObjects[:len(distances.body_names)]
        joints = sorted({body.parentJoint for body in bodies})
        parameters = [shape_parameters(g.geometry) for g in geometry.geometryObjects]
        pairs = np.array([(b, distances.obstacle_ids[k]) for b, k in distances.pairs],
                         dtype=np.int64).reshape(-1, 2)
        shapes = _Shapes(geometry, parameters, pairs, joints, data,  # type: ignore[arg-type]
                         world, distances.obstacle_ids)
        stepped = [k for k, obstacle in enumerate(world.obstacles) if len(obstacle.times) > 1]
        waypoints = [world.obstacles[k] for k in stepped]
        count = len(distances.pairs)
        self.fixed = (shapes.rotations, shapes.translations, data.J, S, shapes.kinds,
                      shapes.sizes, shapes.bounds, shapes.placements, shapes.first,
                      shapes.second, shapes.carriers, shapes.fixed, shapes.mover_index,
                      shapes.starts, shapes.drifts,
                      np.array([[distances.obstacle_ids[k] for k in stepped], stepped],
                               dtype=np.int64).reshape(2, -1),
                      np.concatenate([np.zeros(0), *[o.times for o in waypoints]]),
                      np.vstack([np.zeros((0, 3)), *[o.points for o in waypoints]]),
                      np.cumsum([0, *[len(o.times) for o in waypoints]], dtype=np.int64),
                      np.array([o.drift for o in waypoints]).reshape(-1, 3),
                      np.empty(count), np.empty((count, 3)), np.empty((count, 3)),
                      np.empty((count, 3)), np.zeros(count, dtype=bool),
                      np.zeros(count, dtype=bool), np.empty(count),
                      np.array([joints.index(bodies[b].parentJoint) for b, _ in distances.pairs],
                               dtype=np.int64),
                      _supporting_columns(distances.model, joints),
                      np.array([k for _, k in distances.pairs], dtype=np.int64),
                      np.array([o.velocity(0.0) for o in world.obstacles]).reshape(-1, 3),
                      np.array([eta, rho0, vortex, RHO_FLOOR, 2.0]))
        self.force, self.potential = force, potential

    def arguments(self, t: float, with_potential: bool) -> tuple:
        """Every argument of ``obstacle_terms`` at time t."""
        return (*self.fixed, t, self.force, self.potential, with_potential)
