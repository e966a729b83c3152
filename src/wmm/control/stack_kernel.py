"""The planned stack's limit QP (wmm.control.stack_qp) where the screen rules every pair out: one
compiled call for the distance screen and the assembly.

The distance measure's screen (wmm.control.distance_kernel ``screen``) decides from its bound
whether any pair may be within reach; where none may, every distance row is zero with h its
lower bound reach − margin (wmm.control.distance_barrier), and the QP is
wmm.control.qp_assembly ``packed_stack`` of those rows. ``screened_stack`` makes both in one
call, the kernels' own arithmetic on the same numbers, so the QP is the one the two calls make
(tests/test_stack_qp.py); where the screen does not rule every pair out it assembles nothing
and the caller measures the pairs (DistanceMeasure.screened_rows) before ``packed_stack``.
"""

from __future__ import annotations

from numba import njit

from wmm.control.distance_kernel import LOWER, NO_GRADIENT, NO_RATE, screen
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
