"""Classical RK4's per-step arithmetic and the state's divergence check, compiled (numba).

One RK4 step from y with step h and stages k₁ … k₄ (wmm.simulation.simulate._rk4_steps):

    y₂ = y + (h/2) k₁,   y₃ = y + (h/2) k₂,   y₄ = y + h k₃,
    y_new = y + (h/6) (((k₁ + 2 k₂) + 2 k₃) + k₄),

each element rounded as numpy rounds those expressions (one product, then one sum, in this
order, no fused multiply-add), so the states are numpy's bit for bit. Every state is a new
array: the caches keep Terms whose q, v are views of it.

The divergence check: every |y_i| ≤ bound, False for a NaN (as ``np.abs(y).max() <= bound``).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def rk4_stage(y: np.ndarray, scale: float, k: np.ndarray) -> np.ndarray:
    """A new array y + scale · k."""
    out = np.empty_like(y)
    for i in range(len(y)):
        out[i] = y[i] + scale * k[i]
    return out


@njit(cache=True)
def rk4_combine(y: np.ndarray, scale: float, k1: np.ndarray, k2: np.ndarray, k3: np.ndarray,
                k4: np.ndarray) -> np.ndarray:
    """A new array y + scale · (((k1 + 2 k2) + 2 k3) + k4)."""
    out = np.empty_like(y)
    for i in range(len(y)):
        out[i] = y[i] + scale * (((k1[i] + 2.0 * k2[i]) + 2.0 * k3[i]) + k4[i])
    return out


@njit(cache=True)
def within_bound(y: np.ndarray, bound: float) -> bool:
    """Every |y_i| ≤ bound (False for a NaN)."""
    for i in range(len(y)):
        if not abs(y[i]) <= bound:
            return False
    return True
