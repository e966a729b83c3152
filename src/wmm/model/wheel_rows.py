"""A(q)'s rows and B(q)'s wheel columns from the wheel frames' Jacobians, in numba.

The math is Robot.constraint_matrix's and Robot.input_matrix's (wmm.model.robot; wmm.model.base):
with e_f = (cos φ, sin φ, 0), e_l = (−sin φ, cos φ, 0) and the wheel frames' Jacobians J_r, J_l
(world axes, linear rows then angular), the lateral row e_lᵀ (J_r + J_l)_lin / 2, with wheel
joints each wheel's rolling row e_fᵀ J_lin − (r e_l)ᵀ J_ang, and for massless wheels the wheel
columns of B, e_fᵀ J_lin / r. The operations are those of the numpy formulation in the same
order (the products by np.dot, as numpy's ``@``), so the results are the same numbers
(tests/test_wheel_rows.py, bit for bit).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def constraint_rows(right, left, c, s, radius, jointed, A):
    """Fill A: the lateral row, then (``jointed``) the right and left wheels' rolling rows."""
    forward, lateral = np.array([c, s, 0.0]), np.array([-s, c, 0.0])
    A[0] = np.dot(lateral, right[:3] + left[:3]) / 2
    if jointed:
        A[1] = np.dot(forward, right[:3]) - np.dot(radius * lateral, right[3:])
        A[2] = np.dot(forward, left[:3]) - np.dot(radius * lateral, left[3:])


@njit(cache=True)
def wheel_columns(right, left, c, s, radius, B):
    """Fill B's first two columns, the right and left wheel forces' e_fᵀ J_lin / r."""
    heading = np.array([c, s, 0.0])
    B[:, 0] = np.dot(heading, right[:3]) / radius
    B[:, 1] = np.dot(heading, left[:3]) / radius


@njit(cache=True)
def constraint_and_input(right, left, c, s, radius, jointed, A, B):
    """Fill A (constraint_rows) and, for massless wheels (not ``jointed``), B's wheel columns
    (wheel_columns; with wheel joints they are constant): both in one call at one q."""
    constraint_rows(right, left, c, s, radius, jointed, A)
    if not jointed:
        wheel_columns(right, left, c, s, radius, B)
