"""The constraint records' arithmetic in numba: λ (wmm.dynamics.kkt.multiplier) and |A q̇|.

The math is in wmm.dynamics.kkt's module docstring: v̇ from Sᵀ M S v̇ = Sᵀ B τ − Sᵀ h, the
generalized force f = B τ − M S v̇ − h and λ = (A Aᵀ)⁻¹ A f. The operations are those of the
readable formulation in the same order, so the results are the same numbers (the readable
formulation is the reference in tests/test_multiplier_kernel.py, bit for bit):

* the matrix products by np.dot (BLAS gemv/gemm, as numpy's ``@``), except a product of a
  one-row matrix by a vector, which numpy takes as a dot product (BLAS ddot): ``_product``
  (numpy's and scipy's OpenBLAS give the same numbers, as wmm.control.tracking_kernel finds);
* the symmetric positive definite solves by LAPACK's dposv (scipy's, as
  wmm.dynamics.reduced.solve_spd calls it: the upper triangle of a column-major copy).
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import get_cython_function_address, intrinsic

DPOSV = get_cython_function_address("scipy.linalg.cython_lapack", "dposv")
"""The address of LAPACK's dposv(uplo, n, nrhs, a, lda, b, ldb, info) (every argument by
pointer), passed to the kernels as an argument: an address frozen into cached machine code
would be another process's."""


@intrinsic
def _call_lapack(typingctx, function, uplo, n, nrhs, a, lda, b, ldb, info):
    """Call the routine at the address ``function`` with the eight addresses as pointers."""
    signature = types.void(function, uplo, n, nrhs, a, lda, b, ldb, info)

    def codegen(context, builder, signature, args):
        pointer = ir.IntType(8).as_pointer()
        routine = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(),
                                                            [pointer] * 8).as_pointer())
        builder.call(routine, [builder.inttoptr(arg, pointer) for arg in args[1:]])
        return context.get_dummy_value()

    return signature, codegen


@njit(cache=True)
def lapack_solve_spd(dposv, matrix, rhs):
    """(factor, x, info) as scipy's lapack.dposv(matrix, rhs): x with matrix @ x = rhs from
    the upper triangle, its Cholesky factor (column-major), info ≠ 0 if not positive definite.
    Every buffer dposv writes or reads is used after the call (alive through it)."""
    n = matrix.shape[0]
    factor = np.empty(n * n)  # column-major, as scipy's wrapper copies it
    for j in range(n):
        for i in range(n):
            factor[j * n + i] = matrix[i, j]
    x = rhs.copy()
    # n, nrhs, lda, ldb, info, uplo ('U' in the first byte of a little-endian int32)
    arguments = np.array([n, 1, n, n, 0, ord("U")], dtype=np.int32)
    _call_lapack(dposv, arguments[5:].ctypes.data, arguments[0:].ctypes.data,
                 arguments[1:].ctypes.data, factor.ctypes.data, arguments[2:].ctypes.data,
                 x.ctypes.data, arguments[3:].ctypes.data, arguments[4:].ctypes.data)
    return factor, x, arguments[4]


@njit(cache=True)
def _product(matrix, vector):
    """matrix @ vector as numpy computes it (a one-row matrix: a dot product)."""
    if matrix.shape[0] == 1:
        return np.array([np.dot(matrix[0], vector)])
    return np.dot(matrix, vector)


@njit(cache=True)
def multiplier_values(dposv, A, B, tau, S, M, h, reduced_mass, reduced_bias, reduced_input):
    """(λ, info): λ = (A Aᵀ)⁻¹ A (B τ − M S v̇ − h) for m ≥ 1 rows of A; info ≠ 0 if Sᵀ M S
    or A Aᵀ is not positive definite. ``dposv``: DPOSV."""
    _, vdot, info = lapack_solve_spd(dposv, reduced_mass,
                                     _product(reduced_input, tau) - reduced_bias)
    if info != 0:
        return vdot, info
    force = _product(B, tau) - _product(M, _product(S, vdot)) - h
    _, lam, info = lapack_solve_spd(dposv, np.dot(A, A.T), _product(A, force))
    return lam, info


@njit(cache=True)
def residual_value(A, qdot):
    """The largest |A q̇| (0 with no rows; NaN if any is)."""
    largest = 0.0
    if A.shape[0] == 0:
        return largest
    for value in _product(A, qdot):
        if np.isnan(value):
            return np.nan
        largest = max(largest, abs(value))
    return largest
