"""Robot.terms' small arithmetic around Pinocchio's calls, in two numba calls.

Before Pinocchio, for a base on one axle (wmm.model.base.AxleGeometry: P at the offset
(p_x, p_y) from C), the state's motion: S(q)'s base block (eq. 3; its constant rows, wheels and
arm, are already in S), q̇ = S v and the drift Ṡ v, whose only nonzero rows are x and y::

    S[:3, :2] = [[c, p_y c + p_x s], [s, p_y s − p_x c], [0, 1]]        (c, s = cos φ, sin φ)
    Ṡ v = v2 [−s v1 + (p_x c − p_y s) v2,  c v1 + (p_x s + p_y c) v2,  0, ...]

After them, from S (n × (n − m)), M (CRBA), h (RNEA at q̈ = Ṡ v) and the end effector's frame
Jacobian J_full (6 × n, world axes, at its origin p_A, computeFrameJacobian)::

    X = [p_A, φ],   J = [J_full,lin S ; S_φ],   Sᵀ M S,   Sᵀ h

(S_φ, the row of φ in S, is ∂φ/∂v: J's heading row, see Robot.task_jacobian). The operations are
those of the readable formulation in the same order — AxleGeometry.null_space's and drift's
IEEE arithmetic (numba's math.cos and math.sin are libm's, as Python's), the products by np.dot,
as numpy's ``@`` (the same BLAS routines on the same operands), ``(Sᵀ M) S`` left to right — so
the results are the same numbers; tests/test_terms_kernel.py compares them bit for bit with
numpy's. The caller allocates the outputs (numba's own new arrays would cost more to hand back
than the arithmetic).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_YAW = 2
"""Index of φ in q (as wmm.model.robot's)."""


@njit(cache=True)
def axle_motion(q, v, offset_x, offset_y, S, qdot, drift):
    """Fill S's base block, qdot = S v and drift = Ṡ v at (q, v) for the axle at the offset
    (p_x, p_y) (module docstring); S's other entries are read, not written."""
    c, s = math.cos(q[_YAW]), math.sin(q[_YAW])
    S[0, 0], S[1, 0] = c, s
    S[0, 1], S[1, 1], S[2, 1] = offset_y * c + offset_x * s, offset_y * s - offset_x * c, 1.0
    qdot[:] = np.dot(S, v)
    v1, v2 = v[0], v[1]
    drift[:] = 0.0
    drift[0] = v2 * (-s * v1 + (offset_x * c - offset_y * s) * v2)
    drift[1] = v2 * (c * v1 + (offset_x * s + offset_y * c) * v2)


@njit(cache=True)
def task_and_reduced(S, M, h, frame_jacobian, ee_position, yaw, X, J, reduced_mass,
                     reduced_bias):
    """Fill X, J, reduced_mass = Sᵀ M S and reduced_bias = Sᵀ h from S, M, h, J_full, p_A and φ
    (module docstring)."""
    X[:3] = ee_position
    X[3] = yaw
    J[:3] = np.dot(frame_jacobian[:3], S)
    J[3] = S[_YAW]
    St = S.T
    reduced_mass[:] = np.dot(np.dot(St, M), S)
    reduced_bias[:] = np.dot(St, h)
