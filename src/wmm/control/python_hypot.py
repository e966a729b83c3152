"""Python's ``math.hypot(x, y, z)`` in numba, bit for bit (CPython 3.11's ``vector_norm``).

The distance barrier's broad phase bounds each joint's speed by ‖v_j‖ + ‖ω_j‖ R_b with the
norms from ``math.hypot`` (wmm.control.distance_barrier); the compiled screen computes them
itself, and the rows must not change by a bit. ``math.hypot`` is not √(x² + y² + z²): with the
largest magnitude m = 2^e f (f ∈ [½, 1)) it scales every entry by 2^−e (exact), splits each
scaled x = hi + lo (Veltkamp, hi with 26 significant bits, so hi², 2 hi lo and lo² are exact
products), sums 1 + Σ x² in three compensated accumulators (Neumaier, the leading 1 keeping
|sum| ≥ every addend), takes h = √(sum − 1) and corrects it once by the same exact split of
h², h + (sum − h²) / (2h): nearly always the correctly rounded norm, 2^e times it. Entries
below 2^−1024 (subnormal m: 2^−e would overflow) are divided by m instead, with one
accumulator. NaN and ∞ as Python: ∞ if any entry is infinite, else NaN if any is NaN.
tests/test_python_hypot.py compares it with ``math.hypot`` itself.
"""

from __future__ import annotations

import math

from numba import njit

PORTED = (3, 11)
"""The CPython version whose math.hypot this is, bit for bit (later ones round differently)."""
_VELTKAMP = 134217729.0
"""2^27 + 1: x · (2^27 + 1) − (x · (2^27 + 1) − x) keeps x's upper 26 significant bits."""


@njit(cache=True)
def hypot3(x, y, z):
    """``math.hypot(x, y, z)`` of CPython 3.11, bit for bit (module docstring)."""
    entries = (abs(x), abs(y), abs(z))
    largest, nan = 0.0, False
    for value in entries:
        nan = nan or math.isnan(value)
        if value > largest:
            largest = value
    if math.isinf(largest):
        return largest
    if nan:
        return math.nan
    if largest == 0.0:
        return largest
    exponent = math.frexp(largest)[1]
    total, fraction1, fraction2, fraction3 = 1.0, 0.0, 0.0, 0.0
    if exponent < -1023:  # subnormal: divide by the largest entry instead of scaling
        for value in entries:
            ratio = value / largest
            square = ratio * ratio
            before = total
            total += square
            fraction1 += (before - total) + square
        return largest * math.sqrt(total - 1.0 + fraction1)
    scale = math.ldexp(1.0, -exponent)
    for value in entries:
        scaled = value * scale
        spread = scaled * _VELTKAMP
        high = spread - (spread - scaled)
        low = scaled - high
        square = high * high
        before = total
        total += square
        fraction1 += (before - total) + square
        square = 2.0 * high * low
        before = total
        total += square
        fraction2 += (before - total) + square
        fraction3 += low * low
    root = math.sqrt(total - 1.0 + (fraction1 + fraction2 + fraction3))
    spread = root * _VELTKAMP
    high = spread - (spread - root)
    low = root - high
    square = -high * high
    before = total
    total += square
    fraction1 += (before - total) + square
    square = -2.0 * high * low
    before = total
    total += square
    fraction2 += (before - total) + square
    square = -low * low
    before = total
    total += square
    fraction3 += (before - total) + square
    residual = total - 1.0 + (fraction1 + fraction2 + fraction3)
    return (root + residual / (2.0 * root)) / scale
