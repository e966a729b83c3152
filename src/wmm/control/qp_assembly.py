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

from wmm.control.active_set import solve
from wmm.control.barrier_kernels import com_rows
from wmm.dynamics.reduced_kernel import state_rate
from wmm.flat_buffers import block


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


@njit(cache=True)
def _rows_times(A, tau):
    """Â τ by BLAS as numpy's ``A @ τ`` computes it: a dot product for one row, else a
    matrix-vector product (bit for bit)."""
    if len(A) == 0:
        return np.empty(0)
    return np.dot(A, tau) if len(A) > 1 else np.array([np.dot(A[0], tau)])


@njit(cache=True)
def nominal_feasible(tau, torque, A, b):
    """Whether τ_nom already satisfies the QP: |τ_i| ≤ τ_max,i and Â τ ≥ b̂ (the readable
    test's answer bit for bit: ``_rows_times``)."""
    for i in range(len(tau)):
        if not abs(tau[i]) <= torque[i]:
            return False
    rows = _rows_times(A, tau)
    for k in range(len(b)):
        if not rows[k] >= b[k]:
            return False
    return True


@njit(cache=True)
def _maximum(a, b):
    """np.maximum(a, b): NaN if either is, else the larger, b where they compare equal (numpy
    2's choice between ±0)."""
    return a if a > b or math.isnan(a) else b


@njit(cache=True)
def _minimum(a, b):
    """np.minimum(a, b), as ``_maximum``."""
    return a if a < b or math.isnan(a) else b


NOMINAL = -1
"""``limit_step``'s answer where τ_nom satisfies the QP (no solve)."""


@njit(cache=True)
def limit_step(tau_nominal, torque, W, A, b, spin, spin_factor, H, g, G, low, previous, start,
               working, x, max_iterations, tau, slack):
    """One evaluation of the limit QP (wmm.control.limits.LimitedController._solve_qp): (NOMINAL,
    0) if τ_nom satisfies it (``nominal_feasible``); else the QP in x = [τ, δ] (H's and G's slack
    blocks, g's and low's slack entries set by the caller) gets H_ττ = W + ``spin_factor`` Π
    (Π = ``spin``, none if it is empty), g_τ = (−W) τ_nom, G's rows Â, low's b̂, and is solved
    by the active-set method (wmm.control.active_set.solve) from ``previous``, else from
    τ = clip(τ_nom) with δ = max(b̂ − Â τ, 0) and the rows active there; returns its status and
    the largest slack (``slack.max(initial=0.0)``), ``previous`` its working set, ``tau`` =
    clip(x_τ), ``slack`` = max(x_δ, 0). The readable numpy set-up's arithmetic bit for bit
    (``_rows_times``, ``_maximum``; bounds τ_max > 0)."""
    if nominal_feasible(tau_nominal, torque, A, b):
        return NOMINAL, 0.0
    n, p = len(torque), len(b)
    for r in range(n):
        for c in range(n):
            H[r, c] = W[r, c]
            if spin.size:
                H[r, c] += spin_factor * spin[r, c]
    gradient = np.dot(-W, tau_nominal)
    for r in range(n):
        g[r] = gradient[r]
        tau[r] = _minimum(_maximum(tau_nominal[r], -torque[r]), torque[r])
        start[r] = tau[r]
        working[2 * p + r], working[2 * p + n + r] = tau[r] == -torque[r], tau[r] == torque[r]
    rows = _rows_times(A, tau)
    for k in range(p):
        for c in range(n):
            G[k, c] = A[k, c]
        low[k] = b[k]
        room = b[k] - rows[k]
        start[n + k] = _maximum(room, 0.0)
        working[k], working[p + k] = room > 0.0, room <= 0.0
    status, _ = solve(H, g, G, low, previous, start, working, x, max_iterations)
    for i in range(len(working)):
        previous[i] = working[i]
    for r in range(n):
        tau[r] = _minimum(_maximum(x[r], -torque[r]), torque[r])
    largest = 0.0
    for k in range(p):
        slack[k] = _maximum(x[n + k], 0.0)
        largest = _maximum(largest, slack[k])
    return status, largest


@njit(cache=True)
def _hocbf_block(a, b, row, dh_rows, h, drift, rate, v, alpha_sum, alpha_product):
    """Rows row… of a = ∂h/∂q·S and b = drift + (α₁ + α₂) (∂h/∂q·S v + rate) + α₁ α₂ h, the
    arithmetic of wmm.control.barrier_kernels.hocbf_offsets."""
    for k in range(len(h)):
        rate_k = rate[k]
        for c in range(len(v)):
            a[row + k, c] = dh_rows[k, c]
            rate_k += dh_rows[k, c] * v[c]
        b[row + k] = drift[k] + alpha_sum * rate_k + alpha_product * h[k]


@njit(cache=True)
def assemble_stack(v, q, S, qdot, drift_q, speed_index, speed_bounds, range_take, range_sign,
                   range_offset, com_normals, com_offsets, com_margin, com, com_rate, com_accel,
                   com_jacobian, given_h, given_dh, given_drift, given_rate, alphas,
                   reduced_mass, reduced_input, generalized, a, b, direct, W, A, b_hat):
    """``assemble`` for the rows of the planned stack (wmm.control.stack_qp), in this order:
    the speed rows [−e_k; e_k], α_s (c − v, c + v) (wmm.control.barriers.SpeedBarrier), the
    joint ranges (JointRangeMeasure), the centre of mass's edges
    (wmm.control.barrier_kernels.com_rows; none if ``com_offsets`` is empty) and rows given as
    a measure's (h, ∂h/∂q·S, drift, rate) (a distance measure's), the last three by their
    HOCBF with α = ``alphas`` [α_s, then α₁ + α₂ and α₁ α₂ per measure]; the scratch ``a``,
    ``b`` of the stack's size and ``direct`` zero. The same arithmetic as the barriers' own
    rows (±1 products, the same sums in the same order). False if SᵀMS is not positive
    definite."""
    nr, row = len(v), 0
    bounded = len(speed_index)
    for k in range(bounded):
        j, bound = speed_index[k], speed_bounds[k]
        for c in range(nr):  # [−e_k; e_k] as SpeedBarrier's, −0 entries included
            a[k, c], a[bounded + k, c] = -0.0, 0.0
        a[k, j], a[bounded + k, j] = -1.0, 1.0
        b[k], b[bounded + k] = alphas[0] * (bound - v[j]), alphas[0] * (bound + v[j])
    row = 2 * bounded
    ranges = len(range_take)
    for k in range(ranges):
        j, sign = range_take[k], range_sign[k]
        rate_k = 0.0
        for c in range(nr):
            a[row + k, c] = sign * S[j, c]
            rate_k += a[row + k, c] * v[c]
        b[row + k] = (sign * drift_q[j] + alphas[1] * rate_k
                      + alphas[2] * (sign * q[j] + range_offset[k]))
    row += ranges
    edges = len(com_offsets)
    if edges:
        h, drift = np.empty(edges), np.empty(edges)
        com_rows(com_normals, com_offsets, com_margin, com, com_rate, com_accel, com_jacobian,
                 S, q, qdot, drift_q, h, a[row:row + edges], drift)
        _hocbf_block(a, b, row, a[row:row + edges], h, drift, np.zeros(edges), v, alphas[3],
                     alphas[4])
        row += edges
    _hocbf_block(a, b, row, given_dh, given_h, given_drift, given_rate, v, alphas[5],
                 alphas[6])
    return assemble(reduced_mass, reduced_input, generalized, a, b, direct, W, A, b_hat)


SPEED_BOUNDS, RANGE_SIGN, RANGE_OFFSET, COM_NORMALS, COM_OFFSETS, COM_MARGIN, ALPHAS, \
    REDUCED_INPUT, SPEED_INDEX, RANGE_TAKE, ROWS, OFFSETS, DIRECT, METRIC, NORMALIZED, \
    NORMALIZED_OFFSETS = range(16)
"""``packed_stack``'s blocks (wmm.flat_buffers.pack_blocks: floats, ints, work), the fixed
arguments of ``assemble_stack`` in its order: floats speed_bounds, range_sign, range_offset,
com_normals, com_offsets, [com_margin], alphas, SᵀB; ints speed_index, range_take; work the
scratch a, b, direct (zero) and the outputs W, A, b_hat."""


@njit(cache=True)
def packed_stack(v, q, S, qdot, drift_q, com, com_rate, com_accel, com_jacobian, given_h,
                 given_dh, given_drift, given_rate, reduced_mass, generalized, ints, floats,
                 work):
    """``assemble_stack`` with its fixed arguments read from the blocks of ``ints``,
    ``floats``, ``work`` (SPEED_BOUNDS … NORMALIZED_OFFSETS); the others are the state's."""
    return assemble_stack(
        v, q, S, qdot, drift_q, block(ints, ints, SPEED_INDEX)[0, 0],
        block(floats, ints, SPEED_BOUNDS)[0, 0], block(ints, ints, RANGE_TAKE)[0, 0],
        block(floats, ints, RANGE_SIGN)[0, 0], block(floats, ints, RANGE_OFFSET)[0, 0],
        block(floats, ints, COM_NORMALS)[0], block(floats, ints, COM_OFFSETS)[0, 0],
        block(floats, ints, COM_MARGIN)[0, 0, 0], com, com_rate, com_accel, com_jacobian,
        given_h, given_dh, given_drift, given_rate, block(floats, ints, ALPHAS)[0, 0],
        reduced_mass, block(floats, ints, REDUCED_INPUT)[0], generalized,
        block(work, ints, ROWS)[0], block(work, ints, OFFSETS)[0, 0],
        block(work, ints, DIRECT)[0], block(work, ints, METRIC)[0],
        block(work, ints, NORMALIZED)[0], block(work, ints, NORMALIZED_OFFSETS)[0, 0])


TORQUE, SPIN, ITERATIONS, PREVIOUS, WORKING, HESSIAN, GRADIENT, CONSTRAINTS, LOW, START, \
    SOLUTION = range(11)
"""``packed_limit_step``'s blocks (pack_blocks: floats, ints, work), the fixed arguments of
``limit_step``: floats τ_max, Π (0 × 0 for none); ints [max_iterations], previous, working;
work H, g, G, low, start, x."""


@njit(cache=True)
def packed_limit_step(tau_nominal, W, A, b, spin_factor, ints, floats, work, tau, slack):
    """``limit_step`` with its fixed arguments read from the blocks of ``ints``, ``floats``,
    ``work`` (TORQUE … SOLUTION); τ_nom, the QP (W, Â, b̂), the spin factor and the outputs
    are the call's."""
    return limit_step(
        tau_nominal, block(floats, ints, TORQUE)[0, 0], W, A, b, block(floats, ints, SPIN)[0],
        spin_factor, block(work, ints, HESSIAN)[0], block(work, ints, GRADIENT)[0, 0],
        block(work, ints, CONSTRAINTS)[0], block(work, ints, LOW)[0, 0],
        block(ints, ints, PREVIOUS)[0, 0], block(work, ints, START)[0, 0],
        block(ints, ints, WORKING)[0, 0], block(work, ints, SOLUTION)[0, 0],
        block(ints, ints, ITERATIONS)[0, 0, 0], tau, slack)


@njit(cache=True)
def packed_limit_rate(tau_nominal, W, A, b, spin_factor, ints, floats, work, tau, slack, dposv,
                      qdot, reduced_input, reduced_bias, reduced_mass, rate):
    """``packed_limit_step``, then ẏ = [q̇, v̇] under its torque (τ_nom where it answers NOMINAL,
    else ``tau``) into ``rate`` (wmm.dynamics.reduced_kernel.state_rate, ``dposv`` its
    address): (status, largest slack, dposv's info)."""
    status, largest = packed_limit_step(tau_nominal, W, A, b, spin_factor, ints, floats, work,
                                        tau, slack)
    info = state_rate(dposv, qdot, reduced_input, tau_nominal if status == NOMINAL else tau,
                      reduced_bias, reduced_mass, rate)
    return status, largest, info
