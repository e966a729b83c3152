"""The planned stack's limit QP (wmm.control.stack_qp) in few compiled calls: the distance
screen with the assembly, the pairs' rows with the assembly.

The distance measure's screen (wmm.control.distance_kernel ``screen``) decides from its bound
whether any pair may be within reach; where none may, every distance row is zero with h its
lower bound reach − margin (wmm.control.distance_barrier), and the QP is
wmm.control.qp_assembly ``packed_stack`` of those rows. ``screened_stack`` makes both in one
call, the kernels' own arithmetic on the same numbers, so the QP is the one the two calls make
(tests/test_stack_qp.py); where the screen does not rule every pair out it assembles nothing
and the caller measures the pairs (DistanceMeasure.near_pairs); where some are within reach,
``near_stack`` makes their rows (distance_kernel ``distance_rows``) and the QP in one call.
"""

from __future__ import annotations

from numba import njit

from wmm.control.distance_kernel import (
    CONSTANTS,
    DRIFT,
    GRADIENT,
    JOINT_OF_PAIR,
    LOWER,
    NO_GRADIENT,
    NO_RATE,
    RATE,
    SPHERE,
    distance_rows,
    screen,
)
from wmm.control.qp_assembly import packed_stack
from wmm.flat_buffers import block, vector

NOT_RULED_OUT, ASSEMBLED, NOT_DEFINITE = range(3)
"""``screened_stack``'s answers: some pair may be within reach (nothing assembled); the QP
assembled; SᵀMS not positive definite (packed_stack's False)."""


@njit(cache=True)
def screened_stack(velocities, placements, screen_ints, screen_floats, screen_work, t, v, q, S,
                   qdot, drift_q, com, com_rate, com_accel, com_jacobian, reduced_mass,
                   generalized, ints, floats, work):
    """``screen(velocities, placements, screen_ints, screen_floats, screen_work, t)``; where it
    rules every pair out, ``packed_stack`` (its arguments after t) with the distance rows
    (h = the screen's LOWER, zero ∂h/∂q·S, drift and rate: NO_GRADIENT, NO_RATE). Returns
    NOT_RULED_OUT, ASSEMBLED or NOT_DEFINITE."""
    if not screen(velocities, placements, screen_ints, screen_floats, screen_work, t):
        return NOT_RULED_OUT
    no_rate = vector(screen_work, screen_ints, NO_RATE)
    if packed_stack(v, q, S, qdot, drift_q, com, com_rate, com_accel, com_jacobian,
                    vector(screen_work, screen_ints, LOWER),
                    block(screen_work, screen_ints, NO_GRADIENT)[0], no_rate, no_rate,
                    reduced_mass, generalized, ints, floats, work):
        return ASSEMBLED
    return NOT_DEFINITE


@njit(cache=True)
def near_stack(carried, J, S, slots, chosen, distance, normal, body_point, obstacle_point,
               velocity, obstacle_of_pair, centres, velocities, placements, screen_ints,
               screen_floats, screen_work, accelerations, v, q, qdot, drift_q, com, com_rate,
               com_accel, com_jacobian, reduced_mass, generalized, ints, floats, work):
    """For a state with pairs within reach (``chosen``, measured): their rows by
    ``distance_rows`` (its arguments: ObstacleDistances.row_arguments, the bodies' origins
    ``centres``, the joints' live views, the margin, spheres and joints of the screen's
    blocks; h the screen's LOWER, the other rows its GRADIENT, DRIFT, RATE, zero for the pairs
    left out), then ``packed_stack`` of them (S the rows' own); packed_stack's answer."""
    h = vector(screen_work, screen_ints, LOWER)
    dh = block(screen_work, screen_ints, GRADIENT)[0]
    drift, rate = vector(screen_work, screen_ints, DRIFT), vector(screen_work, screen_ints, RATE)
    dh[:] = 0.0
    drift[:] = 0.0
    rate[:] = 0.0
    distance_rows(carried, J, S, slots, chosen, distance, normal, body_point, obstacle_point,
                  velocity, obstacle_of_pair, vector(screen_ints, screen_ints, SPHERE), centres,
                  vector(screen_ints, screen_ints, JOINT_OF_PAIR), placements, velocities,
                  accelerations, vector(screen_floats, screen_ints, CONSTANTS)[0], h, dh, drift,
                  rate)
    return packed_stack(v, q, S, qdot, drift_q, com, com_rate, com_accel, com_jacobian, h, dh,
                        drift, rate, reduced_mass, generalized, ints, floats, work)
