"""The reference-tracking law's arithmetic (wmm.control.tracking), in numba.

The math is documented where it is used (wmm.control.tracking's module docstring): the base's
pose error in the platform frame, e = [e_x, e_y, e_φ] = R(φ)ᵀ(P_ref − P), φ_ref − φ (P the axle
midpoint, q[:2] + R(φ) o), the joints' e_θ = θ_ref − θ, found with the reference's q_ref, v_ref,
v̇_ref in one call (wmm.planning.reference_kernel), how far the reference is ahead (the largest
of e_x, e_φ, e_θ signed by v_ref on that axis), the joints' part of the monitored tracking
energy, Kanayama's velocity command and the computed torque
τ = (Sᵀ B)⁻¹ (Sᵀ M S v̇_des + Sᵀ h). The operations are those of the readable formulation in the
same order (the matrix products by np.dot, as numpy's), so the results are the same numbers;
the readable formulation is the reference in tests/test_tracking_kernel.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wmm.planning.reference_kernel import segment_state

K_X, K_Y, K_PHI, K_PHI0, K_V, K_P, K_D = range(7)
"""Positions of TrackingGains' fields in the ``gains`` array."""


@njit(cache=True)
def tracking_errors(q, q_ref, offset, arm, base, joints):
    """Fill ``base`` = [e_x, e_y, e_φ] and ``joints`` = (q_ref − q)[arm]."""
    ox, oy = offset[0], offset[1]
    c, s = math.cos(q[2]), math.sin(q[2])
    c_ref, s_ref = math.cos(q_ref[2]), math.sin(q_ref[2])
    d0 = (q_ref[0] + c_ref * ox - s_ref * oy) - (q[0] + c * ox - s * oy)
    d1 = (q_ref[1] + s_ref * ox + c_ref * oy) - (q[1] + s * ox + c * oy)
    base[0], base[1], base[2] = c * d0 + s * d1, -s * d0 + c * d1, q_ref[2] - q[2]
    for i in range(len(arm)):
        joints[i] = q_ref[arm[i]] - q[arm[i]]


@njit(cache=True)
def reference_errors(knots, steps, k, fraction, rate, sddot, q, offset, arm, base, joints,
                     v_ref, a_ref):
    """Fill ``v_ref``, ``a_ref`` (the reference on segment k, Reference.segment_point) and the
    errors ``base``, ``joints`` of q from its q_ref (``tracking_errors``)."""
    q_ref = np.empty(len(q))
    segment_state(knots, steps, k, fraction, rate, sddot, q_ref, v_ref, a_ref)
    tracking_errors(q, q_ref, offset, arm, base, joints)


@njit(cache=True)
def _first_max(a, b):
    """Python's max(a, b): a unless b > a (NaN and ±0 kept as it keeps them)."""
    return b if b > a else a


@njit(cache=True)
def _first_min(a, b):
    """Python's min(a, b): a unless b < a."""
    return b if b < a else a


@njit(cache=True)
def reference_point(timing, time, two):
    """Reference.segment_point(time) from ``timing`` (Reference.timing: rows t_k, ṡ_k, s̈_k):
    (N − 1, 1, 0, 0) from the end on, else at max(time, 0) the segment k (bisect_right's
    search, clipped to [0, N − 2]), the fraction min(max(ṡ_k τ + ½ s̈_k τ², 0), 1) and the
    rate ṡ_k + s̈_k τ, τ = time − t_k, with Python's min and max; τ² is ``τ ** two``, libm's
    pow as Python's ``τ ** 2`` (``two`` = 2.0 is given at run time so that the power is not
    folded into τ·τ, which differs from pow in the last bit)."""
    times, sdots, sddots = timing[0], timing[1], timing[2]
    last = len(times) - 1
    if time >= times[last]:
        return last, 1.0, 0.0, 0.0
    time = _first_max(time, 0.0)
    low, high = 0, len(times)
    while low < high:
        middle = (low + high) // 2
        if time < times[middle]:
            high = middle
        else:
            low = middle + 1
    k = _first_min(_first_max(low - 1, 0), last - 1)
    tau, sdot, sddot = time - times[k], sdots[k], sddots[k]
    fraction = _first_min(_first_max(sdot * tau + 0.5 * sddot * tau ** two, 0.0), 1.0)
    return k, fraction, sdot + sddot * tau, sddot


@njit(cache=True)
def reference_errors_at(timing, clock, two, knots, steps, q, offset, arm, base, joints, v_ref,
                        a_ref):
    """``reference_errors`` at the reference's time ``clock`` (``reference_point``)."""
    k, fraction, rate, sddot = reference_point(timing, clock, two)
    reference_errors(knots, steps, k, fraction, rate, sddot, q, offset, arm, base, joints,
                     v_ref, a_ref)


@njit(cache=True)
def reference_ahead(base, joints, v_ref, standing_speed):
    """The largest of e_x, e_φ and e_θ each times sign(v_ref) on its axis (> 0: the reference
    is ahead), |e_x| for e_x where |v1_ref| ≤ ``standing_speed`` (the base stands)."""
    if abs(v_ref[0]) <= standing_speed:
        ahead = abs(base[0])
    else:
        ahead = base[0] * np.sign(v_ref[0])
    ahead = max(ahead, base[2] * np.sign(v_ref[1]))
    for i in range(len(joints)):
        ahead = max(ahead, joints[i] * np.sign(v_ref[2 + i]))
    return ahead


@njit(cache=True)
def tracking_energy(W, joints, v, v_ref, gains):
    """The monitored ``lyapunov`` while tracking from the base's W: W + ½ ė_θᵀ ė_θ +
    ½ K_P e_θᵀ e_θ (ė_θ = θ̇_ref − θ̇, v[2:]), summed in that order."""
    rate = v_ref[2:] - v[2:]
    return W + np.dot(0.5 * rate, rate) + np.dot(0.5 * gains[K_P] * joints, joints)


REFERENCE_ERROR_JOINTS = 7
"""The most joints ``reference_error`` sums as numpy does (numpy sums 8 or more pairwise)."""


@njit(cache=True)
def reference_error(base, joints):
    """The record ``reference_error``, |P_ref − P| + Σ |e_θ|, as numpy's
    np.hypot(base[0], base[1]) + np.abs(joints).sum() for at most REFERENCE_ERROR_JOINTS joints:
    libm's hypot, and numpy's sum of fewer than 8 entries, in order from 0."""
    total = 0.0
    for value in joints:
        total += abs(value)
    return np.hypot(base[0], base[1]) + total


@njit(cache=True)
def tracking_torque(base, joints, v, v_ref, a_ref, gains, reduced_mass, reduced_bias,
                    reduced_input_inverse):
    """τ from the errors: v̇_des (Kanayama's command on the base rows, the joints' PD), then
    (Sᵀ B)⁻¹ (Sᵀ M S v̇_des + Sᵀ h)."""
    e_x, e_y, e_phi = base[0], base[1], base[2]
    v1_ref, v2_ref = v_ref[0], v_ref[1]
    v1_c = v1_ref * math.cos(e_phi) + gains[K_X] * e_x
    v2_c = (v2_ref + gains[K_Y] * v1_ref * e_y
            + (gains[K_PHI] * abs(v1_ref) + gains[K_PHI0]) * math.sin(e_phi))
    vdot = np.empty(len(v))
    vdot[0] = a_ref[0] + gains[K_V] * (v1_c - v[0])
    vdot[1] = a_ref[1] + gains[K_V] * (v2_c - v[1])
    for i in range(2, len(v)):
        vdot[i] = (a_ref[i] + gains[K_D] * (v_ref[i] - v[i])) + gains[K_P] * joints[i - 2]
    generalized = np.dot(reduced_mass, vdot) + reduced_bias
    return np.dot(reduced_input_inverse, generalized)


@njit(cache=True)
def write_tracking_torque(base, joints, v, v_ref, a_ref, gains, reduced_mass, reduced_bias,
                          reduced_input_inverse, tau):
    """``tracking_torque`` written into ``tau`` (an array returned to Python costs a call of
    numba's unpickler, to box it)."""
    tau[:] = tracking_torque(base, joints, v, v_ref, a_ref, gains, reduced_mass, reduced_bias,
                             reduced_input_inverse)


@njit(cache=True)
def reference_torque(timing, clock, two, knots, steps, q, offset, arm, v, gains, reduced_mass,
                     reduced_bias, reduced_input_inverse, tau, base, joints, v_ref, a_ref):
    """``reference_errors_at`` then ``write_tracking_torque`` at its errors, in one call: τ
    into ``tau``."""
    reference_errors_at(timing, clock, two, knots, steps, q, offset, arm, base, joints, v_ref,
                        a_ref)
    write_tracking_torque(base, joints, v, v_ref, a_ref, gains, reduced_mass, reduced_bias,
                          reduced_input_inverse, tau)
