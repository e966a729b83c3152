"""The compiled ``math.hypot(x, y, z)`` (wmm.control.python_hypot) against Python's own.

Truth: ``math.hypot`` itself, compared bit for bit (==, no tolerance) over magnitudes from
subnormal to near overflow, zeros, signs, and the non-finite cases. hypot3 ports CPython 3.11's
algorithm; later CPythons compute ``math.hypot`` differently, and there the comparison is to one
ulp (both are then faithful norms, not the same rounding).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from wmm.control.python_hypot import PORTED, hypot3


def _same(mine: float, python: float) -> bool:
    if math.isnan(mine) or math.isnan(python):
        return math.isnan(mine) and math.isnan(python)
    if sys.version_info[:2] == PORTED:
        close = mine == python
    else:
        close = abs(mine - python) <= math.ulp(python)
    return close and math.copysign(1.0, mine) == math.copysign(1.0, python)


def test_hypot3_is_pythons_math_hypot_bit_for_bit():
    rng = np.random.default_rng(3)
    count = 100_000
    entries = rng.uniform(-1.0, 1.0, (count, 3)) * 10.0 ** rng.uniform(-320, 305, (count, 3))
    entries[::5] = rng.normal(size=(len(entries[::5]), 3))  # the speeds' scale, one decade
    entries[::7, 1] = 0.0
    entries[::13, 2] = entries[::13, 0]  # ties between the largest entries
    for x, y, z in entries.tolist():
        assert _same(hypot3(x, y, z), math.hypot(x, y, z)), (x, y, z)


def test_hypot3_on_zeros_subnormals_and_non_finite_entries_is_pythons():
    cases = [(0.0, 0.0, 0.0), (-0.0, -0.0, 0.0), (5e-324, 5e-324, 0.0),
             (1e-310, -3e-310, 2e-309), (1e-300, 1e-310, 0.0), (1e308, -1e308, 1e308),
             (math.inf, math.nan, 1.0), (1.0, -math.inf, 2.0), (math.nan, 1.0, 2.0),
             (3.0, 4.0, 12.0)]
    for case in cases:
        assert _same(hypot3(*case), math.hypot(*case)), case
