"""scipy's DOP853, with its per-step arithmetic compiled (numba).

Once the right-hand side is cheap (wmm.simulation.compiled: about 2–3 pin.aba calls), scipy's
own per-step work — a dozen small numpy operations per stage, the error norm, the dense-output
polynomial — costs as much as the RHS evaluations. :class:`CompiledDOP853` is scipy's
``DOP853`` (same coefficients, step-size control, error norm, initial step and dense output,
Hairer, Nørsett & Wanner, "Solving ODEs I", §II.10) with those operations done by the functions
below; only the order of floating-point sums differs, so trajectories agree with scipy's to
round-off (tests/test_kernel.py). The right-hand side is called directly, without scipy's
wrappers.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit
from scipy.integrate import DOP853
from scipy.integrate._ivp import dop853_coefficients as coefficients
from scipy.integrate._ivp.base import DenseOutput

from wmm.compiled_call import entry_point

_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
"""scipy's step-size controller constants (scipy.integrate._ivp.rk)."""


@njit(cache=True)
def _combine(K, weights, stages, y, h, out):
    """out = y + h Σ_{j < stages} weights[j] K[j]."""
    for i in range(len(y)):
        total = 0.0
        for j in range(stages):
            total += K[j, i] * weights[j]
        out[i] = y[i] + total * h


@njit(cache=True)
def _error_norm(K, E3, E5, y, y_new, h, rtol, atol):
    """DOP853's error norm |h| ‖e₅‖² / √((‖e₅‖² + 0.01 ‖e₃‖²) n), errors scaled by
    atol + max(|y|, |y_new|) rtol."""
    n = len(y)
    err5, err3 = 0.0, 0.0
    for i in range(n):
        scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        total5, total3 = 0.0, 0.0
        for j in range(K.shape[0]):
            total5 += K[j, i] * E5[j]
            total3 += K[j, i] * E3[j]
        err5 += (total5 / scale) ** 2
        err3 += (total3 / scale) ** 2
    if err5 == 0.0 and err3 == 0.0:
        return 0.0
    return abs(h) * err5 / np.sqrt((err5 + 0.01 * err3) * n)


@njit(cache=True)
def _interpolant(K, D, y_old, y, f_old, f, h, F):
    """The coefficients F of DOP853's dense-output polynomial (scipy's _dense_output_impl)."""
    for i in range(len(y)):
        delta = y[i] - y_old[i]
        F[0, i] = delta
        F[1, i] = h * f_old[i] - delta
        F[2, i] = 2 * delta - h * (f[i] + f_old[i])
        for r in range(D.shape[0]):
            total = 0.0
            for j in range(D.shape[1]):
                total += D[r, j] * K[j, i]
            F[3 + r, i] = h * total


@njit(cache=True)
def _evaluate(F, y_old, x, out):
    """out[k] = the dense output at the step fraction x[k] (scipy's Dop853DenseOutput)."""
    powers = F.shape[0]
    for k in range(len(x)):
        for i in range(len(y_old)):
            value = 0.0
            for r in range(powers):
                value += F[powers - 1 - r, i]
                value *= x[k] if r % 2 == 0 else 1.0 - x[k]
            out[k, i] = value + y_old[i]


class _DenseOutput(DenseOutput):
    def __init__(self, t_old: float, t: float, y_old: np.ndarray, F: np.ndarray):
        super().__init__(t_old, t)
        self.h, self.F, self.y_old = t - t_old, F, y_old

    def _call_impl(self, t: np.ndarray) -> np.ndarray:
        x = np.atleast_1d((t - self.t_old) / self.h)
        out = np.empty((len(x), len(self.y_old)))
        _evaluate(self.F, self.y_old, x, out)
        return out.T if np.ndim(t) else out[0]


class CompiledDOP853(DOP853):
    """scipy's DOP853 (the same constructor) with compiled step arithmetic."""

    t: float
    y: np.ndarray
    f: np.ndarray
    h_abs: float

    def __init__(self, fun: Callable[[float, np.ndarray], np.ndarray], t0: float,
                 y0: np.ndarray, t_bound: float, **options: float):
        super().__init__(fun, t0, y0, t_bound, **options)
        self._rhs = fun
        self._weights = np.ascontiguousarray(self.A)
        self._extra = np.ascontiguousarray(self.A_EXTRA)
        self.y = np.ascontiguousarray(self.y, dtype=float)
        # every argument of _combine below is a C-contiguous float64 array made here, an int
        # or a float: its compiled entry point applies
        self._combine = entry_point(_combine, self.K, self.B, 1, self.y, 0.0, np.empty(self.n))

    def _step_impl(self) -> tuple[bool, str | None]:
        t, y, K, fun, combine = self.t, self.y, self.K, self._rhs, self._combine
        min_step = 10 * np.abs(np.nextafter(t, self.direction * np.inf) - t)
        h_abs = min(max(self.h_abs, min_step), self.max_step)
        step_rejected = False
        while True:
            if h_abs < min_step:
                return False, self.TOO_SMALL_STEP
            h = h_abs * self.direction
            t_new = t + h
            if self.direction * (t_new - self.t_bound) > 0:
                t_new = self.t_bound
            h = t_new - t
            h_abs = np.abs(h)
            K[0] = self.f
            for s in range(1, self.n_stages):
                stage = np.empty(self.n)
                combine(K, self._weights[s], s, y, h, stage)
                K[s] = fun(t + self.C[s] * h, stage)
            y_new = np.empty(self.n)
            combine(K, self.B, self.n_stages, y, h, y_new)
            f_new = np.asarray(fun(t + h, y_new), dtype=float)
            K[-1] = f_new
            error_norm = _error_norm(K, self.E3, self.E5, y, y_new, h, self.rtol, self.atol)
            if error_norm < 1:
                factor = (_MAX_FACTOR if error_norm == 0 else
                          min(_MAX_FACTOR, _SAFETY * error_norm ** self.error_exponent))
                if step_rejected:
                    factor = min(1, factor)
                h_abs *= factor
                break
            h_abs *= max(_MIN_FACTOR, _SAFETY * error_norm ** self.error_exponent)
            step_rejected = True
        self.h_previous, self.y_old = h, y
        self.t, self.y, self.h_abs, self.f = t_new, y_new, h_abs, f_new
        return True, None

    def _dense_output_impl(self) -> _DenseOutput:
        K, h, fun = self.K_extended, float(self.h_previous), self._rhs
        for s in range(self.n_stages + 1, coefficients.N_STAGES_EXTENDED):
            stage = np.empty(self.n)
            _combine(K, self._extra[s - self.n_stages - 1], s, self.y_old, h, stage)  # K_extended
            K[s] = fun(self.t_old + self.C_EXTRA[s - self.n_stages - 1] * h, stage)
        F = np.empty((coefficients.INTERPOLATOR_POWER, self.n))
        _interpolant(K, self.D, self.y_old, self.y, K[0], self.f, h, F)
        return _DenseOutput(self.t_old, self.t, self.y_old, F)
