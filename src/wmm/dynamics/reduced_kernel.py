"""The closed loop's state derivative's arithmetic (wmm.dynamics.reduced.state_derivative), in
numba.

ẏ = [q̇, v̇] with q̇ = S v (the Terms') and v̇ from Sᵀ M S v̇ = Sᵀ B τ − Sᵀ h: ``state_rate_rhs``
writes q̇ and the right-hand side Sᵀ B τ − Sᵀ h into ẏ, and ``state_rate`` then leaves v̇ there
by LAPACK's dposv, the very routine scipy's ``lapack.dposv`` calls, on the same column-major
copy of the upper triangle (wmm.dynamics.multiplier_kernel). The product is np.dot's (BLAS, as
numpy's ``Sᵀ B @ τ``) and the difference element by element, so the numbers are those of
``reduced_force(robot, tau) - terms.reduced_bias`` and of scipy's solve (tests/test_reduced.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from wmm.dynamics.multiplier_kernel import lapack_solve_spd


@njit(cache=True)
def state_rate_rhs(qdot, reduced_input, tau, reduced_bias, rate):
    """Fill ``rate`` = [q̇, Sᵀ B τ − Sᵀ h]."""
    n = len(qdot)
    for i in range(n):
        rate[i] = qdot[i]
    force = np.dot(reduced_input, tau)
    for i in range(len(force)):
        rate[n + i] = force[i] - reduced_bias[i]


@njit(cache=True)
def state_rate(dposv, qdot, reduced_input, tau, reduced_bias, reduced_mass, rate):
    """Fill ``rate`` = [q̇, v̇], v̇ = (Sᵀ M S)⁻¹ (Sᵀ B τ − Sᵀ h); dposv's info (≠ 0: Sᵀ M S not
    positive definite, v̇ then meaningless). ``dposv``: multiplier_kernel.DPOSV."""
    state_rate_rhs(qdot, reduced_input, tau, reduced_bias, rate)
    n = len(qdot)
    _, vdot, info = lapack_solve_spd(dposv, reduced_mass, rate[n:])
    rate[n:] = vdot
    return info
