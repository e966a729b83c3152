"""The closed loop's state derivative's arithmetic (wmm.dynamics.reduced.state_derivative), in
numba.

ẏ = [q̇, v̇] with q̇ = S v (the Terms') and v̇ from Sᵀ M S v̇ = Sᵀ B τ − Sᵀ h: this kernel writes q̇
and the right-hand side Sᵀ B τ − Sᵀ h into ẏ, where LAPACK's solve then leaves v̇. The product is
np.dot's (BLAS, as numpy's ``Sᵀ B @ τ``) and the difference element by element, so the numbers
are those of ``reduced_force(robot, tau) - terms.reduced_bias`` (tests/test_reduced.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def state_rate_rhs(qdot, reduced_input, tau, reduced_bias, rate):
    """Fill ``rate`` = [q̇, Sᵀ B τ − Sᵀ h]."""
    n = len(qdot)
    for i in range(n):
        rate[i] = qdot[i]
    force = np.dot(reduced_input, tau)
    for i in range(len(force)):
        rate[n + i] = force[i] - reduced_bias[i]
