"""Robot.terms' small products after Pinocchio's calls, in one numba call.

From S(q) (n × (n − m)), M (CRBA), h (RNEA at q̈ = Ṡ v) and the end effector's frame Jacobian
J_full (6 × n, world axes, at its origin p_A, computeFrameJacobian)::

    X = [p_A, φ],   J = [J_full,lin S ; S_φ],   Sᵀ M S,   Sᵀ h

(S_φ, the row of φ in S, is ∂φ/∂v: J's heading row, see Robot.task_jacobian). The operations are
those of the readable formulation in the same order — the products by np.dot, as numpy's
``@`` (the same BLAS routines on the same operands), ``(Sᵀ M) S`` left to right — so the results
are the same numbers; tests/test_terms_kernel.py compares them bit for bit with numpy's. The
caller allocates the outputs (numba's own new arrays would cost more to hand back than the
products).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_YAW = 2
"""Index of φ in q (as wmm.model.robot's)."""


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
