"""SymPy derivation of the two-link wheeled mobile manipulator (reference model).

This module is the ground truth that :mod:`wmm.verification.paper` is checked against.
SymPy is a development/test dependency only; it is imported here and nowhere
in the runtime package.

Model (paper, Appendix A, eqs. 20-24), ``q = [x, y, phi, theta1, theta2]``
with ``(x, y)`` the platform centre of mass C on the arm's vertical axis:

* centres of mass: link 1 at ``(x, y, r1)`` (eq. 20), link 2 at
  ``(x + r2 c2 cos a, y + r2 c2 sin a, l1 + r2 s2)`` with ``a = phi + theta1``,
  ``c2 = cos theta2``, ``s2 = sin theta2`` (eq. 21);
* kinetic energy (eq. 22) with the vertical term ``1/2 m2 z2_dot**2`` that
  the paper omits (``include_vertical_ke=False`` reproduces eq. 22 as printed):
  ``T = 1/2 (m0 + m1) (xd**2 + yd**2) + 1/2 J0 phid**2 + 1/2 J1 ad**2
  + 1/2 J2 (ad**2 + th2d**2) + 1/2 m2 |v2|**2``;
* potential energy (eq. 23): ``P = m1 g r1 + m2 g (l1 + r2 s2)``;
* ``M = d2T/dqd2``, ``C_kj = sum_i Gamma_kji qd_i`` with Christoffel symbols
  of the first kind ``Gamma_kji = 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k)``,
  ``G = dP/dq``, so that eq. (24) reads ``M qdd + C qd + G = Q + A^T lambda``;
* kinematics: rolling constraint ``A(q) qd = 0`` (eqs. 1-2), a null-space
  basis ``S(q)`` with ``qd = S v`` (eqs. 3-4), end effector A (eq. 5), task
  ``X = [xA, yA, zA, phi]`` and ``J = dX/dq S`` (eq. 7);
* input matrix ``B(q)`` (Appendix A) from virtual work: massless wheels of
  radius ``r`` on the axle through ``P = C - d h`` (heading ``h``), half
  track ``b = R/2`` (``R`` = distance between the wheels, right wheel on the
  ``-y_body`` side), each pushing with ``tau_w / r`` along ``h`` at its contact
  point; joint torques act directly on ``theta1``, ``theta2``.

Parameters are a mapping with keys :data:`PARAM_NAMES`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp

PARAM_NAMES: tuple[str, ...] = (
    "m0", "m1", "m2", "l1", "l2", "r1", "r2", "J0", "J1", "J2", "d", "r", "R", "g",
)

_Q = sp.symbols("x y phi theta1 theta2", real=True)
_QD = sp.symbols("xd yd phid theta1d theta2d", real=True)
_P = sp.symbols(" ".join(PARAM_NAMES), real=True)


@dataclass(frozen=True)
class SymbolicExpressions:
    """SymPy matrices of the model in the symbols ``q``, ``qd`` and ``params``."""

    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    kinetic: sp.Expr
    potential: sp.Expr
    M: sp.Matrix
    M_dot: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    A: sp.Matrix
    S: sp.Matrix
    X: sp.Matrix
    J: sp.Matrix
    B: sp.Matrix


def _derive(include_vertical_ke: bool) -> SymbolicExpressions:
    x, y, phi, th1, th2 = _Q
    m0, m1, m2, l1, l2, r1, r2, J0, J1, J2, d, r, R, g = _P
    t = sp.Symbol("t", real=True)
    sub_t = {qi: sp.Function(f"{qi}_t")(t) for qi in _Q}
    back = {sp.diff(f, t): qdi for f, qdi in zip(sub_t.values(), _QD, strict=True)}
    back.update({f: qi for qi, f in sub_t.items()})

    def rate(expr: sp.Expr) -> sp.Expr:
        """Time derivative along q(t) (q_dot replaced by the qd symbols)."""
        return sp.diff(expr.subs(sub_t), t).subs(back)

    a = phi + th1
    p1 = sp.Matrix([x, y, r1])  # eq. (20)
    p2 = sp.Matrix([x + r2 * sp.cos(th2) * sp.cos(a),
                    y + r2 * sp.cos(th2) * sp.sin(a),
                    l1 + r2 * sp.sin(th2)])  # eq. (21)
    v1 = p1.applyfunc(rate)
    v2 = p2.applyfunc(rate)
    phid, th1d, th2d = _QD[2], _QD[3], _QD[4]
    n_lin = 3 if include_vertical_ke else 2
    kinetic = (sp.Rational(1, 2) * m0 * (_QD[0] ** 2 + _QD[1] ** 2)
               + sp.Rational(1, 2) * J0 * phid ** 2
               + sp.Rational(1, 2) * m1 * sum(v1[i] ** 2 for i in range(n_lin))
               + sp.Rational(1, 2) * J1 * (phid + th1d) ** 2
               + sp.Rational(1, 2) * J2 * ((phid + th1d) ** 2 + th2d ** 2)
               + sp.Rational(1, 2) * m2 * sum(v2[i] ** 2 for i in range(n_lin)))  # eq. (22)
    potential = m1 * g * r1 + m2 * g * (l1 + r2 * sp.sin(th2))  # eq. (23)

    M = sp.hessian(kinetic, _QD).applyfunc(sp.simplify)
    n = len(_Q)
    C = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            C[k, j] = sp.simplify(sum(
                sp.Rational(1, 2) * (sp.diff(M[k, j], _Q[i]) + sp.diff(M[k, i], _Q[j])
                                     - sp.diff(M[i, j], _Q[k])) * _QD[i]
                for i in range(n)))
    M_dot = M.applyfunc(lambda e: sp.simplify(sum(sp.diff(e, qi) * qdi
                                                  for qi, qdi in zip(_Q, _QD, strict=True))))
    G = sp.Matrix([sp.diff(potential, qi) for qi in _Q])

    A = sp.Matrix([[-sp.sin(phi), sp.cos(phi), -d, 0, 0]])  # eqs. (1)-(2)
    S = sp.Matrix([[sp.cos(phi), -d * sp.sin(phi), 0, 0],
                   [sp.sin(phi), d * sp.cos(phi), 0, 0],
                   [0, 1, 0, 0],
                   [0, 0, 1, 0],
                   [0, 0, 0, 1]])  # eq. (3); A S = 0 is checked by the tests
    X = sp.Matrix([x + l2 * sp.cos(th2) * sp.cos(a),
                   y + l2 * sp.cos(th2) * sp.sin(a),
                   l1 + l2 * sp.sin(th2),
                   phi])  # eq. (5) and the heading
    J = (X.jacobian(sp.Matrix(_Q)) * S).applyfunc(sp.simplify)  # eq. (7)

    heading = sp.Matrix([sp.cos(phi), sp.sin(phi)])
    lateral = sp.Matrix([-sp.sin(phi), sp.cos(phi)])  # +y_body
    axle = sp.Matrix([x, y]) - d * heading
    B = sp.zeros(n, 4)
    for col, side in ((0, -1), (1, 1)):  # right wheel at -b y_body, left at +b y_body
        contact = axle + side * R / 2 * lateral
        B[:, col] = (contact.jacobian(sp.Matrix(_Q)).T * heading / r).applyfunc(sp.simplify)
    B[3, 2] = B[4, 3] = 1
    return SymbolicExpressions(_Q, _QD, _P, kinetic, potential, M, M_dot, C, G, A, S, X, J, B)


def _params(p: Mapping[str, float]) -> list[float]:
    return [float(p[k]) for k in PARAM_NAMES]


@dataclass(frozen=True)
class SymbolicModel:
    """Lambdified numpy callables of :class:`SymbolicExpressions`."""

    expr: SymbolicExpressions
    _M: Callable[..., object]
    _M_dot: Callable[..., object]
    _C: Callable[..., object]
    _G: Callable[..., object]
    _A: Callable[..., object]
    _S: Callable[..., object]
    _X: Callable[..., object]
    _J: Callable[..., object]
    _B: Callable[..., object]

    def mass_matrix(self, q: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
        return np.asarray(self._M(*q, *_params(p)), dtype=float)

    def mass_matrix_dot(self, q: np.ndarray, qd: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
        return np.asarray(self._M_dot(*q, *qd, *_params(p)), dtype=float)

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
        return np.asarray(self._C(*q, *qd, *_params(p)), dtype=float)

    def gravity(self, q: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
        return np.asarray(self._G(*q, *_params(p)), dtype=float).reshape(-1)

    def constraint_matrix(self, q: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
        return np.asarray(self._A(*q, *_params(p)), dtype=float)

    def selection_matrix(self, q: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
        return np.asarray(self._S(*q, *_params(p)), dtype=float)

    def task(self, q: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
        return np.asarray(self._X(*q, *_params(p)), dtype=float).reshape(-1)

    def task_jacobian(self, q: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
        return np.asarray(self._J(*q, *_params(p)), dtype=float)

    def input_matrix(self, q: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
        return np.asarray(self._B(*q, *_params(p)), dtype=float)


@lru_cache(maxsize=2)
def symbolic_model(include_vertical_ke: bool = True) -> SymbolicModel:
    """Derive (once per variant) and lambdify the model.

    ``include_vertical_ke=False`` drops ``1/2 m_i z_i_dot**2`` exactly as the
    paper's eq. (22) does; only link 2 has a non-zero vertical velocity.
    """
    e = _derive(include_vertical_ke)
    qp = (*e.q, *e.params)
    qqdp = (*e.q, *e.qd, *e.params)

    def f(args: tuple[sp.Symbol, ...], m: sp.Matrix) -> Callable[..., object]:
        return sp.lambdify(args, m, modules="numpy")

    return SymbolicModel(e, f(qp, e.M), f(qqdp, e.M_dot), f(qqdp, e.C), f(qp, e.G),
                         f(qp, e.A), f(qp, e.S), f(qp, e.X), f(qp, e.J), f(qp, e.B))
