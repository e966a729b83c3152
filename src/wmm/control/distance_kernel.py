"""The distance measure's two compiled calls (wmm.control.distance_barrier.DistanceMeasure).

``screen``: every pair's reach and whether the bound from the reference state rules every pair
out (wmm.control.barrier_kernels ``distance_screen``), its fixed arrays in three flat buffers
(wmm.flat_buffers: a few arguments keep numba's call cheap). ``distance_rows``: the pairs'
gradients and rates (wmm.world.proximity's ``gather_pair_rows``, from their measurements and the
world-frame J) and the rows of the measure (wmm.control.barrier_kernels ``near_rows``: h,
∂h/∂q·S, the drift nᵀ p̈ at v̇ = 0, ∂h/∂t; the math: wmm.control.distance_barrier), without a
Python array in between.
"""

from __future__ import annotations

from numba import njit

from wmm.control.barrier_kernels import distance_screen, near_rows
from wmm.flat_buffers import block, vector
from wmm.world.proximity import gather_pair_rows

RADIUS, STARTS, DRIFTS, CONSTANTS, JOINTS, JOINT_OF_PAIR, OBSTACLE_OF_PAIR, MOVING, DRIFTING, \
    REFERENCED, SPHERE, OBSTACLE_SPEED, POSITIONS, REACH, LOWER, REFERENCE_PLACEMENTS, \
    REFERENCE_POSITIONS, REFERENCE_DISTANCES, NO_GRADIENT, NO_RATE, GRADIENT, DRIFT, \
    RATE = range(23)
"""``screen``'s blocks (pack_blocks: floats, ints, work): R_b per pair, p_0 and w of the moving
obstacles (rows), [margin, α₁, δ, sure]; the pairs' joints, each pair's joint and obstacle,
the moving obstacles, the drifting rows, [1 if there is a reference state, else 0], per pair
its body if that is a sphere, else −1; ‖ṗ_o‖ per obstacle and the moving obstacles' centres
(rows), written by the caller and by the screen (``distance_screen``'s arguments), the
screen's outputs reach and h = reach − margin, the reference state (the joints' placements,
the moving obstacles' centres, every pair's distance: written by the caller), the zero rows
∂h/∂q·S (pairs × reduced velocities) and drift = rate (pairs) of the pairs left out (never
written), and the rows ∂h/∂q·S, drift and rate of a state with pairs within reach
(wmm.control.stack_kernel.near_stack)."""


@njit(cache=True)
def screen(velocities, placements, ints, floats, work, t):
    """``distance_screen`` with its fixed arrays, the reference state and the outputs in the
    blocks of ``ints``, ``floats``, ``work`` (RADIUS … REFERENCE_DISTANCES; no reference
    distances where REFERENCED is 0), and h = reach − margin into LOWER (the lower bound of
    each pair's h: wmm.control.distance_barrier); ``velocities`` and ``placements`` are
    Pinocchio's live views."""
    constants = vector(floats, ints, CONSTANTS)
    reach, h = vector(work, ints, REACH), vector(work, ints, LOWER)
    distances = vector(work, ints, REFERENCE_DISTANCES)
    if vector(ints, ints, REFERENCED)[0] == 0:
        distances = distances[:0]
    answer = distance_screen(
        velocities, placements, vector(ints, ints, JOINTS), vector(work, ints, OBSTACLE_SPEED),
        vector(ints, ints, JOINT_OF_PAIR), vector(ints, ints, OBSTACLE_OF_PAIR),
        vector(floats, ints, RADIUS), constants[0], constants[1], constants[2],
        block(work, ints, REFERENCE_PLACEMENTS)[0], distances, vector(ints, ints, MOVING),
        vector(ints, ints, DRIFTING), block(floats, ints, STARTS)[0],
        block(floats, ints, DRIFTS)[0], t, block(work, ints, POSITIONS)[0],
        block(work, ints, REFERENCE_POSITIONS)[0], constants[3], reach)
    for k in range(len(reach)):
        h[k] = reach[k] - constants[0]
    return answer


@njit(cache=True)
def distance_rows(carried, J, S, slots, chosen, distance, normal, body_point, obstacle_point,
                  velocity, obstacle_of_pair, sphere, centres, joint_of_pair, placements,
                  velocities, accelerations, margin, h, dh, drift, rate):
    """The rows k = chosen[m] of h, dh, drift, rate: ``near_rows`` of the pairs' rows that
    ``gather_pair_rows`` gathers (its arguments: ObstacleDistances.row_arguments)."""
    distances, normals, points, _, _, gradients, rates = gather_pair_rows(
        carried, J, S, slots, chosen, distance, normal, body_point, obstacle_point, velocity,
        obstacle_of_pair)
    near_rows(chosen, distances, normals, points, sphere, centres, gradients, rates,
              joint_of_pair, placements, velocities, accelerations, margin, h, dh, drift, rate)
