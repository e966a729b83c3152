"""The APF law's arithmetic (wmm.control.apf, eq. 19 without J⁻¹), in numba.

The math is documented where it is used (wmm.control.apf's module docstring): with e = X_d − X
and Ẋ = J v, the generalized force u = Sᵀ G + Jᵀ (K e − K_D Ẋ), and the paper's law's torque
τ = (Sᵀ B)⁻¹ u. The operations are those of the readable formulation in the same order (the
matrix products by np.dot, as numpy's), so the results are the same numbers; the readable
formulation is the reference in tests/test_apf_kernel.py.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def apf_force(J, v, S, G, K, KD, goal, X):
    """u = Sᵀ G + Jᵀ (K (X_d − X) − K_D J v)."""
    return np.dot(S.T, G) + np.dot(J.T, np.dot(K, goal - X) - np.dot(KD, np.dot(J, v)))



@njit(cache=True)
def write_apf_torque(J, v, S, G, K, KD, goal, X, reduced_input_inverse, tau):
    """τ = (Sᵀ B)⁻¹ u with u = ``apf_force``'s, in one call, into ``tau`` (an array returned
    to Python costs a call of numba's unpickler, to box it)."""
    tau[:] = np.dot(reduced_input_inverse, apf_force(J, v, S, G, K, KD, goal, X))
