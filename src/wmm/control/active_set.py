"""A dense primal active-set solver for the small strictly convex QPs of the limit filter.

Problem (wmm.control.limits builds it)::

    min ½ xᵀ H x + gᵀ x    s.t.  G x ≥ low        (H symmetric positive definite)

For a working set 𝒲 of rows held as equalities, the equality-constrained problem is one KKT
solve::

    [ H    −G_𝒲ᵀ ] [ x ]   [ −g    ]
    [ G_𝒲   0    ] [ μ ] = [ low_𝒲 ]

and x is the optimum iff it satisfies every row and μ ≥ 0 (KKT conditions; the optimum of a
strictly convex QP is unique). The solver (Nocedal & Wright, "Numerical Optimization",
Algorithm 16.3) keeps a feasible iterate: it moves toward the working-set optimum, stops at the
first row it would break and adds it, or, at the working-set optimum, drops the row with the
most negative multiplier. Rows are added only when the step decreases them, so 𝒲 stays
linearly independent and the KKT matrix invertible. The answer is exact up to round-off (no
iteration tolerance), so that within one active set the limited RHS is as smooth as the
nominal one.

Warm start. Along a trajectory the active set rarely changes: the previous working set is tried
first, and accepted after one KKT solve if its solution is feasible with μ ≥ 0. Otherwise the
iteration starts from the feasible point and working set the caller gives.
"""

from __future__ import annotations

import numpy as np
from numba import njit

FEASIBILITY = 1e-12
"""Relative round-off allowed on a row (of the scale 1 + |low|) and on a multiplier's sign."""
SOLVED, ITERATION_LIMIT, SINGULAR = 0, 1, 2
"""Statuses: the optimum was found; the iteration cap was reached or a KKT matrix was singular
(then x is the last feasible iterate)."""


@njit(cache=True)
def _working_optimum(H, g, G, low, working, x, mu):
    """x, μ of the working-set problem (μ[i] for the rows i of 𝒲, 0 elsewhere); False if the
    KKT matrix is singular."""
    n, rows = len(g), len(low)
    k = 0
    for i in range(rows):
        k += working[i]
    size = n + k
    kkt, rhs = np.zeros((size, size)), np.empty(size)
    for r in range(n):
        for c in range(n):
            kkt[r, c] = H[r, c]
        rhs[r] = -g[r]
    slot = n
    for i in range(rows):
        if working[i]:
            for c in range(n):
                kkt[slot, c] = G[i, c]
                kkt[c, slot] = -G[i, c]
            rhs[slot] = low[i]
            slot += 1
    for j in range(size):  # Gaussian elimination with partial pivoting
        pivot = j
        for r in range(j + 1, size):
            if abs(kkt[r, j]) > abs(kkt[pivot, j]):
                pivot = r
        if kkt[pivot, j] == 0.0:
            return False
        if pivot != j:
            for c in range(size):
                kkt[j, c], kkt[pivot, c] = kkt[pivot, c], kkt[j, c]
            rhs[j], rhs[pivot] = rhs[pivot], rhs[j]
        for r in range(j + 1, size):
            factor = kkt[r, j] / kkt[j, j]
            if factor != 0.0:
                for c in range(j, size):
                    kkt[r, c] -= factor * kkt[j, c]
                rhs[r] -= factor * rhs[j]
    for r in range(size - 1, -1, -1):
        total = rhs[r]
        for c in range(r + 1, size):
            total -= kkt[r, c] * rhs[c]
        rhs[r] = total / kkt[r, r]
    for c in range(n):
        x[c] = rhs[c]
    slot = n
    for i in range(rows):
        mu[i] = 0.0
        if working[i]:
            mu[i] = rhs[slot]
            slot += 1
    return True


@njit(cache=True)
def _row(G, i, x):
    total = 0.0
    for c in range(len(x)):
        total += G[i, c] * x[c]
    return total


@njit(cache=True)
def _optimal(G, low, working, x, mu):
    """x satisfies every row and the working rows' multipliers are non-negative."""
    for i in range(len(low)):
        if _row(G, i, x) < low[i] - FEASIBILITY * (1.0 + abs(low[i])):
            return False
        if working[i] and mu[i] < -FEASIBILITY * (1.0 + abs(mu[i])):
            return False
    return True


@njit(cache=True)
def solve(H, g, G, low, previous, start, working, x, max_iterations):
    """Minimize ½ xᵀ H x + gᵀ x s.t. G x ≥ low (module docstring); returns (status,
    KKT solves).

    ``previous`` (0/1 per row): the last working set, tried first. ``start``, ``working``: a
    feasible point and a linearly independent working set of rows active there, to iterate
    from otherwise. On return ``x`` is the solution and ``working`` its working set.
    """
    n, rows = len(g), len(low)
    mu, target = np.zeros(rows), np.empty(n)
    if _working_optimum(H, g, G, low, previous, x, mu) and _optimal(G, low, previous, x, mu):
        for i in range(rows):
            working[i] = previous[i]
        return SOLVED, 1
    for c in range(n):
        x[c] = start[c]
    for iteration in range(max_iterations):
        if not _working_optimum(H, g, G, low, working, target, mu):
            return SINGULAR, iteration + 1
        step_norm, x_norm = 0.0, 0.0
        for c in range(n):
            step_norm = max(step_norm, abs(target[c] - x[c]))
            x_norm = max(x_norm, abs(x[c]))
        if step_norm <= FEASIBILITY * (1.0 + x_norm):
            worst, drop = 0.0, -1
            for i in range(rows):
                if working[i] and mu[i] < worst:
                    worst, drop = mu[i], i
            if drop < 0 or worst >= -FEASIBILITY * (1.0 + abs(worst)):
                for c in range(n):
                    x[c] = target[c]
                return SOLVED, iteration + 1
            working[drop] = 0
            continue
        alpha, block = 1.0, -1
        for i in range(rows):
            if not working[i]:
                change = _row(G, i, target) - _row(G, i, x)
                if change < 0.0:
                    room = (low[i] - _row(G, i, x)) / change
                    if room < alpha:
                        alpha, block = max(room, 0.0), i
        for c in range(n):
            x[c] += alpha * (target[c] - x[c])
        if block >= 0:
            working[block] = 1
    return ITERATION_LIMIT, max_iterations
