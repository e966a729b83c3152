"""The barrier rows' small-matrix algebra, in numba: the centre-of-mass and distance measures.

The math is documented where it is used (wmm.control.com_barrier); Pinocchio does the
rigid-body work and these functions only combine its output. The readable numpy formulation
is kept as the reference in tests/test_qp_assembly.py: the two agree to round-off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wmm.control.python_hypot import hypot3


@njit(cache=True)
def com_rows(normals, offsets, margin, com, com_rate, com_accel, com_jacobian, S, q, qdot,
             drift_q, h, dh, drift):
    """Fill h_e, ∂h_e/∂q·S (rows of dh) and the drift of ḧ_e for every support edge e (inward
    unit normal u_e = normals[e] and offset c_e in the platform frame) from the centre of mass
    c, ċ, c̈⁰ (world), its Jacobian J_c (3 × nv, world), S, q, q̇ = S v and Ṡ v."""
    c, s = math.cos(q[2]), math.sin(q[2])
    phi_rate = qdot[2]
    d0, d1 = com[0] - q[0], com[1] - q[1]
    r0, r1 = com_rate[0] - qdot[0], com_rate[1] - qdot[1]
    e0, e1 = com_accel[0] - drift_q[0], com_accel[1] - drift_q[1]
    nv, nr = S.shape
    shifted = np.empty((2, nr))  # J_c,xy S − S_xy
    for row in range(2):
        for col in range(nr):
            value = 0.0
            for k in range(nv):
                value += com_jacobian[row, k] * S[k, col]
            shifted[row, col] = value - S[row, col]
    for e in range(len(offsets)):
        n0 = normals[e, 0] * c - normals[e, 1] * s  # n_e = R(φ) u_e
        n1 = normals[e, 0] * s + normals[e, 1] * c
        along = n0 * d0 + n1 * d1
        across = -n1 * d0 + n0 * d1  # (J n_e)ᵀ d
        h[e] = along - offsets[e] - margin
        for col in range(nr):
            dh[e, col] = across * S[2, col] + n0 * shifted[0, col] + n1 * shifted[1, col]
        drift[e] = (-phi_rate * phi_rate * along + 2.0 * phi_rate * (-n1 * r0 + n0 * r1)
                    + n0 * e0 + n1 * e1)


@njit(cache=True)
def distance_screen(velocities, placements, joints, obstacle_speed, joint_of_pair,
                    obstacle_of_pair, radius, margin, alpha, buffer, reference_placements,
                    reference_distances, moving, drifting, starts, drifts, t, positions,
                    reference_positions, sure, reach):
    """Fill every pair's reach = margin + c/α₁ + δ, c = ‖v_j‖ + ‖ω_j‖ R_b + ‖ṗ_o‖ (the norms
    ``math.hypot``'s, wmm.control.python_hypot; per joint j its spatial velocity (v_j, ω_j), a
    row of ``velocities``; per obstacle o ``obstacle_speed``); return whether every pair's
    distance bound ρ₀ − ‖o_j − o_j,0‖ − √(3 − tr R_j,0ᵀR_j) R_b − ‖Δp_o‖ (per joint its
    placement (R column by column, then o), a row of ``placements`` now and of
    ``reference_placements``, the reference's distances; Δp_o for the ``moving`` obstacles, rows
    of ``positions`` now and of ``reference_positions``, 0 for the others) is at least its
    reach + ``sure`` (False without a reference: ``reference_distances`` empty). ``joints``:
    the joints of the pairs' bodies (``joint_of_pair``'s values), the only rows read. The
    ``drifting`` rows of ``positions`` are set here first, p_0 + w t (rows of ``starts`` and
    ``drifts``); the others (obstacles with waypoints) are the caller's."""
    for i in drifting:
        for c in range(3):
            positions[i, c] = starts[i, c] + drifts[i, c] * t
    linear, angular = np.empty(len(velocities)), np.empty(len(velocities))
    for j in joints:
        linear[j] = hypot3(velocities[j, 0], velocities[j, 1], velocities[j, 2])
        angular[j] = hypot3(velocities[j, 3], velocities[j, 4], velocities[j, 5])
    for k in range(len(reach)):
        j = joint_of_pair[k]
        speed = linear[j] + angular[j] * radius[k] + obstacle_speed[obstacle_of_pair[k]]
        reach[k] = margin + speed / alpha + buffer
    if len(reference_distances) == 0:
        return False
    travel = np.zeros(len(obstacle_speed))
    for i in range(len(moving)):
        squared = 0.0
        for c in range(3):
            step = positions[i, c] - reference_positions[i, c]
            squared += step * step
        travel[moving[i]] = math.sqrt(squared)
    shift, turn = np.empty(len(placements)), np.empty(len(placements))
    for j in joints:
        squared, trace = 0.0, 0.0
        for i in range(3):
            step = placements[j, 9 + i] - reference_placements[j, 9 + i]
            squared += step * step
            for c in range(3):  # R[i, c], column-major
                trace += reference_placements[j, 3 * c + i] * placements[j, 3 * c + i]
        shift[j], turn[j] = math.sqrt(squared), math.sqrt(max(3.0 - trace, 0.0))
    for k in range(len(reach)):
        j = joint_of_pair[k]
        moved = shift[j] + turn[j] * radius[k] + travel[obstacle_of_pair[k]]
        if reference_distances[k] - moved < reach[k] + sure:
            return False
    return True


@njit(cache=True)
def hocbf_offsets(h, dh, drift, rate, v, alpha_sum, alpha_product):
    """b = drift + (α₁ + α₂) (∂h/∂q·S v + rate) + α₁ α₂ h, per row of a relative-degree-2
    measure (wmm.control.barriers.PositionBarrier)."""
    b = np.empty(len(h))
    for k in range(len(h)):
        rate_k = rate[k]
        for c in range(len(v)):
            rate_k += dh[k, c] * v[c]
        b[k] = drift[k] + alpha_sum * rate_k + alpha_product * h[k]
    return b


@njit(cache=True)
def normal_drift(normal, placement, velocity, acceleration, point):
    """nᵀ p̈ at v̇ = 0 for the body-fixed ``point`` (world) of a joint with placement (o, R)
    (R column by column, then o: 12 entries), spatial velocity and acceleration (linear,
    angular; joint axes):
    p̈ = a_o + ω × v_o + α × r + ω × (ω × r), r = p − o, all in world axes
    (wmm.control.distance_barrier)."""
    w, v, al, a = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for i in range(3):
        w[i] = v[i] = al[i] = a[i] = 0.0
        for k in range(3):
            rotation = placement[3 * k + i]  # R[i, k]
            v[i] += rotation * velocity[k]
            w[i] += rotation * velocity[3 + k]
            a[i] += rotation * acceleration[k]
            al[i] += rotation * acceleration[3 + k]
    r0, r1, r2 = (point[0] - placement[9], point[1] - placement[10],
                  point[2] - placement[11])
    u0, u1, u2 = w[1] * r2 - w[2] * r1, w[2] * r0 - w[0] * r2, w[0] * r1 - w[1] * r0  # ω × r
    p0 = a[0] + (w[1] * v[2] - w[2] * v[1]) + (al[1] * r2 - al[2] * r1) + (w[1] * u2 - w[2] * u1)
    p1 = a[1] + (w[2] * v[0] - w[0] * v[2]) + (al[2] * r0 - al[0] * r2) + (w[2] * u0 - w[0] * u2)
    p2 = a[2] + (w[0] * v[1] - w[1] * v[0]) + (al[0] * r1 - al[1] * r0) + (w[0] * u1 - w[1] * u0)
    return normal[0] * p0 + normal[1] * p1 + normal[2] * p2


@njit(cache=True)
def near_rows(pairs, distances, normals, points, sphere, centres, gradients, rates,
              joint_of_pair, placements, velocities, accelerations, margin, h, dh, drift, rate):
    """Row k = pairs[m] of the distance measure from the m-th rows of the pairs' measurements
    (ρ, n, the body-fixed point, ∂ρ/∂q·S, ∂ρ/∂t): h_k = ρ − margin, dh_k, rate_k, and drift_k
    = ``normal_drift`` at its joint (rows joint_of_pair[k] of the joints' ``placements``,
    ``velocities``, ``accelerations``) and its point: the row of ``centres`` (the bodies'
    origins) of its body sphere[k] if that is a sphere (sphere[k] ≥ 0), else points[m]."""
    for m in range(len(pairs)):
        k = pairs[m]
        j = joint_of_pair[k]
        h[k] = distances[m] - margin
        for c in range(dh.shape[1]):
            dh[k, c] = gradients[m, c]
        point = points[m] if sphere[k] < 0 else centres[sphere[k]]
        drift[k] = normal_drift(normals[m], placements[j], velocities[j], accelerations[j],
                                point)
        rate[k] = rates[m]
