"""The timed reference's vector arithmetic on one segment (wmm.planning.reference), in numba.

The math is documented where it is used (wmm.planning.reference's module docstring): on segment
k, with the path fraction f = s − k (ṡ_k τ + ½ s̈_k τ², clipped to [0, 1]) and the path rate
ṡ = ṡ_k + s̈_k τ, both found by Reference.segment_point,

    q_ref = q_k + f (q_{k+1} − q_k),   v_ref = Δσ_k ṡ,   v̇_ref = Δσ_k s̈_k

and at the last knot (the reference has ended) q_ref = q_N, v_ref = v̇_ref = 0. The operations
are those of the readable formulation in the same order, element by element, so the results are
the same numbers; the readable formulation is the reference in tests/test_reference_kernel.py.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def segment_state(knots, steps, k, fraction, rate, sddot, q_ref, v_ref, a_ref):
    """Fill ``q_ref``, ``v_ref``, ``v̇_ref`` on segment k (k = N − 1: held at the last knot)."""
    if k == len(knots) - 1:
        q_ref[:] = knots[k]
        v_ref[:] = 0.0
        a_ref[:] = 0.0
        return
    for i in range(len(q_ref)):
        q_ref[i] = knots[k, i] + fraction * (knots[k + 1, i] - knots[k, i])
    for i in range(len(v_ref)):
        v_ref[i] = steps[k, i] * rate
        a_ref[i] = steps[k, i] * sddot
