"""The distance measure's rows in one compiled call: the pairs' gradients and rates
(wmm.world.proximity's ``_pair_rows``, from their measurements and the world-frame J) and the
rows of the measure (wmm.control.barrier_kernels ``near_rows``: h, ∂h/∂q·S, the drift nᵀ p̈ at
v̇ = 0, ∂h/∂t; the math: wmm.control.distance_barrier), without a Python array in between.
"""

from __future__ import annotations

from numba import njit

from wmm.control.barrier_kernels import near_rows
from wmm.world.proximity import _pair_rows


@njit(cache=True)
def distance_rows(carried, J, S, slots, chosen, distance, normal, body_point, obstacle_point,
                  velocity, obstacle_of_pair, sphere, centres, joint_of_pair, placements,
                  velocities, accelerations, margin, h, dh, drift, rate):
    """The rows k = chosen[m] of h, dh, drift, rate: ``near_rows`` of the pairs' rows that
    ``_pair_rows`` gathers (its arguments: ObstacleDistances.row_arguments)."""
    distances, normals, points, _, _, gradients, rates = _pair_rows(
        carried, J, S, slots, chosen, distance, normal, body_point, obstacle_point, velocity,
        obstacle_of_pair)
    near_rows(chosen, distances, normals, points, sphere, centres, gradients, rates,
              joint_of_pair, placements, velocities, accelerations, margin, h, dh, drift, rate)
