"""The limit QP's matrices from the barrier rows, in numba (wmm.control.limits.limit_qp).

With the reduced dynamics v̇ = P τ + v̇₀ (wmm.dynamics.reduced), P = (SᵀMS)⁻¹ SᵀB and
v̇₀ = −(SᵀMS)⁻¹ Sᵀh, the barrier rows a v̇ + c τ + b ≥ 0 become, normalized::

    A = a P + c,   s_k = ‖A_k‖ (1 where A_k = 0),   Â_k = A_k / s_k,   b̂_k = −(b_k + a_k v̇₀) / s_k

and the metric is W = (SᵀB)ᵀ P, symmetrized as ½ (W + Wᵀ). P and v̇₀ come from one Cholesky
factorization SᵀMS = L Lᵀ (two triangular solves per column). The same arithmetic as the readable
formulation (numpy and LAPACK, kept in tests/test_qp_assembly.py as the reference) up to the
order of the sums: the two agree to round-off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def assemble(reduced_mass, reduced_input, generalized, a, b, direct, W, A, b_hat):
    """Fill W (m × m), A (p × m) and b_hat (p) from SᵀMS (n × n), SᵀB (n × m), Sᵀh (n), the
    rows a (p × n), b (p) and c = ``direct`` (p × m); False if SᵀMS is not positive definite."""
    n, m, p = reduced_input.shape[0], reduced_input.shape[1], len(b)
    L = np.zeros((n, n))
    for j in range(n):
        diagonal = reduced_mass[j, j]
        for k in range(j):
            diagonal -= L[j, k] * L[j, k]
        if not diagonal > 0.0:
            return False
        L[j, j] = math.sqrt(diagonal)
        for i in range(j + 1, n):
            value = reduced_mass[i, j]
            for k in range(j):
                value -= L[i, k] * L[j, k]
            L[i, j] = value / L[j, j]
    solved = np.empty((n, m + 1))  # columns: P, then −v̇₀
    for column in range(m + 1):
        for i in range(n):  # L y = rhs
            value = reduced_input[i, column] if column < m else generalized[i]
            for k in range(i):
                value -= L[i, k] * solved[k, column]
            solved[i, column] = value / L[i, i]
        for i in range(n - 1, -1, -1):  # Lᵀ x = y
            value = solved[i, column]
            for k in range(i + 1, n):
                value -= L[k, i] * solved[k, column]
            solved[i, column] = value / L[i, i]
    for r in range(m):
        for c in range(m):
            value = 0.0
            for k in range(n):
                value += reduced_input[k, r] * solved[k, c]
            W[r, c] = value
    for r in range(m):
        for c in range(r + 1, m):
            W[r, c] = W[c, r] = 0.5 * (W[r, c] + W[c, r])
    for row in range(p):
        norm, drift = 0.0, b[row]
        for k in range(n):
            drift -= a[row, k] * solved[k, m]
        for c in range(m):
            value = direct[row, c]
            for k in range(n):
                value += a[row, k] * solved[k, c]
            A[row, c] = value
            norm += value * value
        scale = math.sqrt(norm) if norm > 0.0 else 1.0
        for c in range(m):
            A[row, c] /= scale
        b_hat[row] = -drift / scale
    return True
