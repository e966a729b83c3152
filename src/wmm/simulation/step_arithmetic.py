"""The simulation loop's own per-step arithmetic, compiled (numba): classical RK4's stage
states and combination, the state's divergence check, the step extremes' fold.

One RK4 step from y with step h and stages k₁ … k₄ (wmm.simulation.simulate._rk4_steps):

    y₂ = y + (h/2) k₁,   y₃ = y + (h/2) k₂,   y₄ = y + h k₃,
    y_new = y + (h/6) (((k₁ + 2 k₂) + 2 k₃) + k₄),

each element rounded as numpy rounds those expressions (one product, then one sum, in this
order, no fused multiply-add), so the states are numpy's bit for bit. Every state is a new
array: the caches keep Terms whose q, v are views of it.

The divergence check: every |y_i| ≤ bound, False for a NaN (as ``np.abs(y).max() <= bound``).

The fold of a step's record row into the extremes so far, in place: low = np.minimum(low, row),
high = np.maximum(high, row) with numpy's semantics (a NaN on either side wins; of two equal
values, ±0 included, the row's).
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


@njit(cache=True)
def fold_extremes(low: np.ndarray, high: np.ndarray, row: np.ndarray) -> None:
    """low = np.minimum(low, row), high = np.maximum(high, row), in place."""
    for i in range(len(row)):
        if not (low[i] < row[i] or low[i] != low[i]):
            low[i] = row[i]
        if not (high[i] > row[i] or high[i] != high[i]):
            high[i] = row[i]
