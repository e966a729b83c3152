"""The reference-tracking law's arithmetic (wmm.control.tracking), in numba.

The math is documented where it is used (wmm.control.tracking's module docstring): the base's
pose error in the platform frame, e = [e_x, e_y, e_φ] = R(φ)ᵀ(P_ref − P), φ_ref − φ (P the axle
midpoint, q[:2] + R(φ) o), the joints' e_θ = θ_ref − θ, Kanayama's velocity command and the
computed torque τ = (Sᵀ B)⁻¹ (Sᵀ M S v̇_des + Sᵀ h). The operations are those of the readable
formulation in the same order (the matrix products by np.dot, as numpy's), so the results are
the same numbers; the readable formulation is the reference in tests/test_tracking_kernel.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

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
