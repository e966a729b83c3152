"""The compiled closed loop: the small-matrix algebra of one RHS and one sample, in numba.

This is a fast copy of the readable formulation, tested against it (tests/test_kernel.py),
whose modules document the math: the reduced dynamics in wmm.dynamics.reduced, the APF law and
its options in wmm.control.apf, the records in wmm.simulation.simulate, λ in wmm.dynamics.kkt.
Pinocchio does the rigid-body work (wmm.simulation.compiled calls it and hands its output
buffers in); these functions only read them.

Two exact rearrangements make the RHS cheaper than the readable one:

* ``crba`` with ``Convention.WORLD`` also fills the joint Jacobians ``data.J`` (spatial, world
  axes, at the world origin) and the joint placements, so the end effector's linear Jacobian
  is J_lin + J_ang × p_A on the joints that support it — no frame-Jacobian call;
* under the APF law gravity cancels: v̇ solves Sᵀ M S v̇ = Sᵀ B τ − Sᵀ h with
  Sᵀ B τ = u = Sᵀ G + Jᵀ (K e − K_D Ẋ) − D v − [0, K_p (θ − θ_ref)] + u_ext and h = h₀ + G,
  so Sᵀ M S v̇ = Jᵀ (K e − K_D Ẋ) − D v − [0, K_p (θ − θ_ref)] + u_ext − Sᵀ h₀ with
  h₀ = M Ṡ v + C q̇ one RNEA on the gravity-free model. The recorded torque still has G (the
  sample kernel gets it from ``computeAllTerms``).

Everything constant travels in two flat arrays built once by wmm.simulation.compiled: ``consts``
(floats) and ``index`` (integers: sizes, then the offsets of the float blocks named by the
constants below, then the index lists); everything computed per call lives in one ``state``
buffer at the offsets of ``_offsets``. Few arguments keep numba's call cheap, and the code
addresses flat row-major matrices by offset: at these sizes numba's array views (slices,
reshapes, each with its reference count) cost more than the arithmetic.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# positions in ``index``
NQ, NV, NR, NC, NP = 0, 1, 2, 3, 4
"""nq, nv, n − m, m (constraints), the number of posture joints."""
S0, OFFSET, EE, EE_MASK, GOAL, K, KD, DAMP, KP, REF, UEXT, PHIEXT, BINV, WHEEL, WHEEL_MASK, \
    POSTURE, WHEEL_INDEX, ARM_INDEX = range(5, 23)
SLOTS = 23
"""Blocks (offsets into ``consts``, or into ``index`` for the last three):
S0 the constant part of S (nv × nr), OFFSET (p_x, p_y), EE the end-effector frame in its joint,
EE_MASK the joints supporting it (1/0, nv), GOAL, K, KD, DAMP (D, nr × nr), KP (K_p), REF (θ_ref),
UEXT the extra force u_ext (nr, set per call), PHIEXT its potential, BINV (Sᵀ B)⁻¹, WHEEL
(r, b, σ_r, σ_l, the two wheel frames in their joints), WHEEL_MASK (2 × nv); POSTURE, WHEEL_INDEX
(empty for massless wheels), ARM_INDEX: positions in q."""


def state_size(nq: int, nv: int, nr: int, m: int) -> int:
    """The length of the ``state`` buffer (see ``_offsets``)."""
    return (nq + nr + 8 * nv + 2 * nv * nr + 2 * nr * nr + 8 * nr + 16
            + 20 + m * nv + nv * nr + (nv + m) * (nv + m + 1))


@njit(cache=True)
def _offsets(index):
    """Where the parts of ``state`` start: y, q̇, Ṡ v, S (nv × nr), the point Jacobians
    (linear, angular: 3 × nv), J S (4 × nr), M S, Sᵀ M S, its Cholesky factor, u, a work
    vector, v̇, θ − θ_ref (nr each), X, e, K e − K_D Ẋ, Ẋ (4 each); for ``record`` then
    J (or J Jᵀ, 4 × 4) and a right-hand side (4), A (m × nv), B (nv × nr), the KKT matrix and
    its right-hand side."""
    nq, nv, nr = index[NQ], index[NV], index[NR]
    qdot = nq + nr
    drift = qdot + nv
    S = drift + nv
    linear = S + nv * nr
    angular = linear + 3 * nv
    JS = angular + 3 * nv
    MS = JS + 4 * nr
    reduced = MS + nv * nr
    factor = reduced + nr * nr
    u = factor + nr * nr
    work = u + nr
    vdot = work + nr
    posture = vdot + nr
    X = posture + nr
    gram = X + 16
    A = gram + 20
    B = A + index[NC] * nv
    kkt = B + nv * nr
    return (qdot, drift, S, linear, angular, JS, MS, reduced, factor, u, work, vdot, posture,
            X, X + 4, X + 8, X + 12, gram, A, B, kkt)


# ---- small dense algebra on flat row-major matrices, addressed by offset (plain loops: at
# these sizes faster than BLAS, and quicker to compile) -------------------------------------

@njit(cache=True)
def _mv(A, a, rows, cols, x, xo, out, oo):
    """out[oo:] = A x, A at A[a:] (rows × cols), x at x[xo:]."""
    for i in range(rows):
        total = 0.0
        for j in range(cols):
            total += A[a + i * cols + j] * x[xo + j]
        out[oo + i] = total


@njit(cache=True)
def _mtv(A, a, rows, cols, x, xo, out, oo):
    """out[oo:] = Aᵀ x (skipping the zeros of A)."""
    for j in range(cols):
        total = 0.0
        for i in range(rows):
            weight = A[a + i * cols + j]
            if weight != 0.0:
                total += weight * x[xo + i]
        out[oo + j] = total


@njit(cache=True)
def _quadratic(A, a, n, x, xo):
    """xᵀ A x, A n × n."""
    total = 0.0
    for i in range(n):
        for j in range(n):
            total += x[xo + i] * A[a + i * n + j] * x[xo + j]
    return total


@njit(cache=True)
def _congruence(M, W, s, n, r, ms, out):
    """W[out:] = Sᵀ M S for S at W[s:] (n × r) and M a 2-D array (W[ms:]: M S). S is mostly
    zeros (the base block, then one unit entry per driven joint): only its nonzeros are used."""
    for i in range(n * r):
        W[ms + i] = 0.0
    for i in range(r * r):
        W[out + i] = 0.0
    for k in range(n):
        for j in range(r):
            weight = W[s + k * r + j]
            if weight != 0.0:
                for i in range(n):
                    W[ms + i * r + j] += M[i, k] * weight
    for k in range(n):
        for i in range(r):
            weight = W[s + k * r + i]
            if weight != 0.0:
                for j in range(r):
                    W[out + i * r + j] += weight * W[ms + k * r + j]


@njit(cache=True)
def _cholesky_solve(W, a, n, b, factor, x):
    """W[x:] = the solution of A x = b, A = W[a:] (n × n) symmetric positive definite, b at
    W[b:], W[factor:] its Cholesky factor; NaN if A is not positive definite (the run then
    stops as diverged)."""
    for j in range(n):
        d = W[a + j * n + j]
        for k in range(j):
            d -= W[factor + j * n + k] ** 2
        if not d > 0.0:
            for i in range(n):
                W[x + i] = np.nan
            return
        pivot = math.sqrt(d)
        W[factor + j * n + j] = pivot
        for i in range(j + 1, n):
            total = W[a + i * n + j]
            for k in range(j):
                total -= W[factor + i * n + k] * W[factor + j * n + k]
            W[factor + i * n + j] = total / pivot
    for i in range(n):
        total = W[b + i]
        for k in range(i):
            total -= W[factor + i * n + k] * W[x + k]
        W[x + i] = total / W[factor + i * n + i]
    for i in range(n - 1, -1, -1):
        total = W[x + i]
        for k in range(i + 1, n):
            total -= W[factor + k * n + i] * W[x + k]
        W[x + i] = total / W[factor + i * n + i]


@njit(cache=True)
def _lu_solve(W, a, n, x):
    """W[x:] ← the solution of A x = W[x:] for A = W[a:] (n × n), and returns det A, by
    Gaussian elimination with partial pivoting, in place (A is overwritten); NaN if A is
    singular."""
    det = 1.0
    for j in range(n):
        pivot = j
        for i in range(j + 1, n):
            if abs(W[a + i * n + j]) > abs(W[a + pivot * n + j]):
                pivot = i
        if pivot != j:
            for k in range(n):
                W[a + j * n + k], W[a + pivot * n + k] = W[a + pivot * n + k], W[a + j * n + k]
            W[x + j], W[x + pivot] = W[x + pivot], W[x + j]
            det = -det
        diagonal = W[a + j * n + j]
        det *= diagonal
        if diagonal == 0.0:
            for i in range(n):
                W[x + i] = np.nan
            return 0.0
        for i in range(j + 1, n):
            factor = W[a + i * n + j] / diagonal
            if factor != 0.0:
                for k in range(j, n):
                    W[a + i * n + k] -= factor * W[a + j * n + k]
                W[x + i] -= factor * W[x + j]
    for i in range(n - 1, -1, -1):
        total = W[x + i]
        for k in range(i + 1, n):
            total -= W[a + i * n + k] * W[x + k]
        W[x + i] = total / W[a + i * n + i]
    return det


# ---- the closed loop ---------------------------------------------------------------------

@njit(cache=True)
def prepare(y, consts, index, state):
    """state ← y, q̇ = S v, Ṡ v and S, for Pinocchio's calls (wmm.model.base.AxleGeometry)."""
    nq, nv, nr = index[NQ], index[NV], index[NR]
    qdot, drift, S = _offsets(index)[:3]
    for i in range(nq + nr):
        state[i] = y[i]
    template = index[S0]
    for i in range(nv * nr):
        state[S + i] = consts[template + i]
    px, py = consts[index[OFFSET]], consts[index[OFFSET] + 1]
    c, s = math.cos(y[2]), math.sin(y[2])
    state[S], state[S + nr] = c, s
    state[S + 1], state[S + nr + 1], state[S + 2 * nr + 1] = py * c + px * s, py * s - px * c, 1.0
    _mv(state, S, nv, nr, state, nq, state, qdot)
    for i in range(nv):
        state[drift + i] = 0.0
    v1, v2 = y[nq], y[nq + 1]
    state[drift] = v2 * (-s * v1 + (px * c - py * s) * v2)
    state[drift + 1] = v2 * (c * v1 + (px * s + py * c) * v2)


@njit(cache=True)
def _point_jacobian(J, R, p, consts, local, mask, W, linear, angular):
    """W[linear:], W[angular:] ← the linear and angular Jacobian (3 × nv each, world axes) of
    the point p + R·consts[local:] fixed to a joint, from the spatial joint Jacobians J at the
    world origin (v = v_O + ω × point), on the joints of consts[mask:]; returns the point."""
    lx, ly, lz = consts[local], consts[local + 1], consts[local + 2]
    px = R[0, 0] * lx + R[0, 1] * ly + R[0, 2] * lz + p[0]
    py = R[1, 0] * lx + R[1, 1] * ly + R[1, 2] * lz + p[1]
    pz = R[2, 0] * lx + R[2, 1] * ly + R[2, 2] * lz + p[2]
    nv = J.shape[1]
    for k in range(nv):
        on = consts[mask + k]
        wx, wy, wz = J[3, k] * on, J[4, k] * on, J[5, k] * on
        W[linear + k] = (J[0, k] + wy * pz - wz * py) * on
        W[linear + nv + k] = (J[1, k] + wz * px - wx * pz) * on
        W[linear + 2 * nv + k] = (J[2, k] + wx * py - wy * px) * on
        W[angular + k], W[angular + nv + k], W[angular + 2 * nv + k] = wx, wy, wz
    return px, py, pz


@njit(cache=True)
def _law(consts, index, state, J, R, p):
    """X (eq. 5), J = J_full S (eq. 7) and u = the APF force less Sᵀ G,
    Jᵀ (K e − K_D Ẋ) − D v − [0, K_p (θ − θ_ref)] + u_ext (wmm.control.apf), into state."""
    nq, nv, nr, n_posture = index[NQ], index[NV], index[NR], index[NP]
    (_, _, S, linear, angular, JS, _, _, _, u, work, _, posture, X, e, pull,
     Xdot) = _offsets(index)[:17]
    W = state
    W[X], W[X + 1], W[X + 2] = _point_jacobian(J, R, p, consts, index[EE], index[EE_MASK], W,
                                               linear, angular)
    W[X + 3] = W[2]
    for i in range(3 * nr):
        W[JS + i] = 0.0
    for k in range(nv):  # J_lin S over the nonzeros of S
        for j in range(nr):
            weight = W[S + k * nr + j]
            if weight != 0.0:
                for i in range(3):
                    W[JS + i * nr + j] += W[linear + i * nv + k] * weight
    for j in range(nr):
        W[JS + 3 * nr + j] = W[S + 2 * nr + j]
    for i in range(4):
        W[e + i] = consts[index[GOAL] + i] - W[X + i]
    _mv(W, JS, 4, nr, W, nq, W, Xdot)
    _mv(consts, index[K], 4, 4, W, e, W, pull)
    _mv(consts, index[KD], 4, 4, W, Xdot, W, work)
    for i in range(4):
        W[pull + i] -= W[work + i]
    _mtv(W, JS, 4, nr, W, pull, W, u)
    _mv(consts, index[DAMP], nr, nr, W, nq, W, work)
    extra = index[UEXT]
    for i in range(nr):
        W[u + i] += consts[extra + i] - W[work + i]
    joints, reference = index[POSTURE], index[REF]
    for k in range(n_posture):
        W[posture + k] = W[index[joints + k]] - consts[reference + k]
    _mv(consts, index[KP], n_posture, n_posture, W, posture, W, work)
    for k in range(n_posture):
        W[u + 2 + k] -= W[work + k]


@njit(cache=True)
def rate(M, J, R, p, h0, consts, index, state, out):
    """out ← ẏ = [S v, v̇] after ``prepare``, ``crba`` (WORLD) and the gravity-free ``rnea``:
    Sᵀ M S v̇ = (the APF force less Sᵀ G) − Sᵀ h₀ (module docstring)."""
    nq, nv, nr = index[NQ], index[NV], index[NR]
    _law(consts, index, state, J, R, p)
    qdot, _, S, _, _, _, MS, reduced, factor, u, work, vdot = _offsets(index)[:12]
    _mtv(state, S, nv, nr, h0, 0, state, work)
    for i in range(nr):
        state[work + i] = state[u + i] - state[work + i]
    _congruence(M, state, S, nv, nr, MS, reduced)
    _cholesky_solve(state, reduced, nr, work, factor, vdot)
    for i in range(nq):
        out[i] = state[qdot + i]
    for i in range(nr):
        out[nq + i] = state[vdot + i]


@njit(cache=True)
def record(M, J, G, bias, R, p, right_R, right_p, left_R, left_p, consts, index, state, states,
           table, sample, stop):
    """The records of states[sample] after ``prepare`` and ``computeAllTerms`` at its (q, q̇),
    into table[sample]: X (4), τ (nr), V, det J (or √det J Jᵀ), |A q̇|, the wheel speeds (2),
    λ (m); then ``prepare`` for states[sample + 1] if sample + 1 < stop (one call less per
    sample).

    ``right_R``, ``right_p``, ``left_R``, ``left_p``: the placements of the wheel frames' joints;
    ``bias`` = C q̇ + G.
    """
    nq, nv, nr, m, n_posture = index[NQ], index[NV], index[NR], index[NC], index[NP]
    _law(consts, index, state, J, R, p)
    (qdot, _, S, linear, angular, JS, MS, reduced, _, u, work, _, posture, X, e, _, _, gram, A,
     B, kkt) = _offsets(index)
    W, row = state, table[sample]
    _mtv(W, S, nv, nr, G, 0, W, work)
    for i in range(nr):
        W[work + i] += W[u + i]
    _mv(consts, index[BINV], nr, nr, W, work, row, 4)  # τ = (Sᵀ B)⁻¹ u
    _congruence(M, W, S, nv, nr, MS, reduced)
    V = (0.5 * _quadratic(consts, index[K], 4, W, e) + 0.5 * _quadratic(W, reduced, nr, W, nq)
         + 0.5 * _quadratic(consts, index[KP], n_posture, W, posture) + consts[index[PHIEXT]])
    for i in range(4):  # J, or J Jᵀ for a redundant robot
        W[gram + 16 + i] = 0.0
        for j in range(4):
            if nr == 4:
                W[gram + 4 * i + j] = W[JS + i * nr + j]
            else:
                total = 0.0
                for k in range(nr):
                    total += W[JS + i * nr + k] * W[JS + j * nr + k]
                W[gram + 4 * i + j] = total
    det = _lu_solve(W, gram, 4, gram + 16)
    wheel = index[WHEEL]
    radius, half_track = consts[wheel], consts[wheel + 1]
    c, s = math.cos(W[2]), math.sin(W[2])
    for k in range(m * nv + nv * nr):
        W[A + k] = 0.0
    for w in range(2):
        R_w, p_w = (right_R, right_p) if w == 0 else (left_R, left_p)
        _point_jacobian(J, R_w, p_w, consts, wheel + 4 + 3 * w, index[WHEEL_MASK] + w * nv, W,
                        linear, angular)
        for k in range(nv):
            W[A + k] += 0.5 * (-s * W[linear + k] + c * W[linear + nv + k])
            forward = c * W[linear + k] + s * W[linear + nv + k]
            if m == 3:
                W[A + (1 + w) * nv + k] = forward - radius * (-s * W[angular + k]
                                                               + c * W[angular + nv + k])
            else:
                W[B + k * nr + w] = forward / radius
    if m == 3:
        wheels = index[WHEEL_INDEX]
        W[B + index[wheels] * nr], W[B + index[wheels + 1] * nr + 1] = consts[wheel + 2:wheel + 4]
    arm = index[ARM_INDEX]
    for k in range(nr - 2):
        W[B + index[arm + k] * nr + 2 + k] = 1.0
    # λ: [M Aᵀ; A 0] [q̈; λ] = [B τ − (C q̇ + G); −Ȧ q̇] (wmm.dynamics.kkt)
    size = nv + m
    rhs = kkt + size * size
    for i in range(size * size):
        W[kkt + i] = 0.0
    for i in range(nv):
        for j in range(nv):
            W[kkt + i * size + j] = M[i, j]
        for k in range(m):
            W[kkt + i * size + nv + k] = W[kkt + (nv + k) * size + i] = W[A + k * nv + i]
        total = -bias[i]
        for j in range(nr):
            total += W[B + i * nr + j] * row[4 + j]
        W[rhs + i] = total
    phidot = W[qdot + 2]
    # −Ȧ q̇: Ȧ[0, :2] = −φ̇ (cos φ, sin φ), a rolling row's Ȧ[k, :2] = φ̇ (−sin φ, cos φ)
    W[rhs + nv] = (c * W[qdot] + s * W[qdot + 1]) * phidot
    for k in range(1, m):
        W[rhs + nv + k] = (s * W[qdot] - c * W[qdot + 1]) * phidot
    residual = 0.0
    for i in range(m):
        total = 0.0
        for k in range(nv):
            total += W[A + i * nv + k] * W[qdot + k]
        residual = max(residual, abs(total))
    _lu_solve(W, kkt, size, rhs)
    for i in range(4):
        row[i] = W[X + i]
    v1, v2 = W[nq], W[nq + 1]
    row[4 + nr] = V
    row[5 + nr] = det if nr == 4 else math.sqrt(max(det, 0.0))
    row[6 + nr] = residual
    row[7 + nr] = (v1 + half_track * v2) / radius
    row[8 + nr] = (v1 - half_track * v2) / radius
    for k in range(m):
        row[9 + nr + k] = W[rhs + nv + k]
    if sample + 1 < stop:
        prepare(states[sample + 1], consts, index, state)
