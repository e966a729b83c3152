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
from wmm.flat_buffers import block
from wmm.world.proximity import gather_pair_rows

RADIUS, STARTS, DRIFTS, CONSTANTS, JOINTS, JOINT_OF_PAIR, OBSTACLE_OF_PAIR, MOVING, DRIFTING, \
    OBSTACLE_SPEED, POSITIONS = range(11)
"""``screen``'s blocks (pack_blocks: floats, ints, work): R_b per pair, p_0 and w of the moving
obstacles (rows), [margin, α₁, δ, sure]; the pairs' joints, each pair's joint and obstacle,
the moving obstacles, the drifting rows; ‖ṗ_o‖ per obstacle and the moving obstacles' centres
(rows), written by the caller and by the screen (``distance_screen``'s arguments)."""


@njit(cache=True)
def screen(velocities, placements, ints, floats, work, reference_placements,
           reference_distances, reference_positions, t, reach, h):
    """``distance_screen`` with its fixed arrays read from the blocks of ``ints``, ``floats``,
    ``work`` (RADIUS … POSITIONS), and h = reach − margin (the lower bound of each pair's h:
    wmm.control.distance_barrier); ``velocities`` and ``placements`` are Pinocchio's live
    views, the reference's arrays, ``reach`` and ``h`` the call's."""
    constants = block(floats, ints, CONSTANTS)[0, 0]
    answer = distance_screen(
        velocities, placements, block(ints, ints, JOINTS)[0, 0],
        block(work, ints, OBSTACLE_SPEED)[0, 0], block(ints, ints, JOINT_OF_PAIR)[0, 0],
        block(ints, ints, OBSTACLE_OF_PAIR)[0, 0], block(floats, ints, RADIUS)[0, 0],
        constants[0], constants[1], constants[2], reference_placements, reference_distances,
        block(ints, ints, MOVING)[0, 0], block(ints, ints, DRIFTING)[0, 0],
        block(floats, ints, STARTS)[0], block(floats, ints, DRIFTS)[0], t,
        block(work, ints, POSITIONS)[0], reference_positions, constants[3], reach)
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
