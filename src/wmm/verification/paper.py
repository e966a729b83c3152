"""Closed-form model of the paper's two-link wheeled mobile manipulator.

Every matrix comes in two versions selected by ``printed``:

* ``printed=True`` reproduces the paper's expressions exactly as printed,
  typos included (each deviating entry is commented with its name, e.g. M34);
* ``printed=False`` is the corrected expression, equal to the SymPy
  derivation in :mod:`wmm.verification.symbolic` (checked by ``tests/test_paper_symbolic.py``).

The discrepancies are listed in :data:`ERRATA` (also rendered in
``docs/errata.md``). Entry names are 1-based, ``M34`` = row 3, column 4; one
erratum is an equation of the controller, ``eq18`` (the sign of K_D Xd in eq. 18).

Notation: ``q = [x, y, phi, theta1, theta2]``, ``(x, y)`` is C, the platform
centre of mass on the arm's vertical axis; ``a = phi + theta1``;
``c2 = cos theta2``; ``s2 = sin theta2``; ``K = m2 r2``.

* Constraint (eqs. 1-2): ``A(q) qd = 0``, ``A = [-sin phi, cos phi, -d, 0, 0]``.
* Kinematics (eqs. 3-4): ``qd = S(q) v``, ``v = [v1, v2, theta1d, theta2d]``,
  ``v1`` the forward speed of C (and of the axle midpoint P), ``v2 = phid``.
* Task (eqs. 5-7): ``X = [xA, yA, zA, phi]``, ``Xd = J(q) v``.
* Dynamics (eq. 9, Appendix A): ``M qdd + V_m qd + G = B tau - A^T lambda``,
  ``tau = [tau_r, tau_l, tau_1, tau_2]``. The corrected ``V_m`` is the
  Christoffel-symbol Coriolis matrix of the corrected ``M`` (so that
  ``Mdot - 2 V_m`` is skew-symmetric).

Parameters are a mapping with keys ``m0 m1 m2 l1 l2 r1 r2 J0 J1 J2 d r R g``;
``R`` is the distance between the two wheels (track), ``r`` the wheel radius.
The functions accept complex ``q``/``qd`` (complex-step differentiation).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

Params = Mapping[str, float]


@dataclass(frozen=True)
class Erratum:
    """One entry of the paper that differs from the derivation.

    ``numeric`` is False when the paper leaves the entry blank and its only
    consistent reading (used by the ``printed=True`` functions) equals the
    corrected value.
    """

    matrix: str
    """One of :data:`MATRICES`, or ``"eq"`` for an equation of the controller (entry ``eq18``)."""
    entry: str
    printed: str
    corrected: str
    reason: str
    numeric: bool = True

    @property
    def index(self) -> tuple[int, int]:
        """0-based (row, column) of a matrix ``entry``."""
        if self.matrix not in MATRICES:
            raise ValueError(f"{self.entry} is an equation, not a matrix entry")
        return int(self.entry[-2]) - 1, int(self.entry[-1]) - 1


MATRICES: tuple[str, ...] = ("S", "J", "M", "V", "G", "B")
"""The matrices of this module, by the letter used in entry names."""


ERRATA: tuple[Erratum, ...] = (
    Erratum("M", "M34", "J2 + m2 r2^2 cos^2(th2)", "J1 + J2 + m2 r2^2 cos^2(th2)",
            "dL/dphid is printed with J1*phid; 1/2 J1 (phid + th1d)^2 in eq. (22) "
            "gives J1*(phid + th1d), so the phi row also couples to th1dd through J1."),
    Erratum("M", "M43", "J2 + m2 r2^2 cos^2(th2)", "J1 + J2 + m2 r2^2 cos^2(th2)",
            "dL/dth1d is printed as (J1 + J2) th1d + J2 phid + ...; the J1 phid term "
            "of 1/2 J1 (phid + th1d)^2 is missing (M must stay symmetric)."),
    Erratum("M", "M55", "J2 + m2 r2^2 sin^2(th2)", "J2 + m2 r2^2",
            "eq. (22) keeps only 1/2 m2 (x2d^2 + y2d^2); the vertical term "
            "1/2 m2 z2d^2 with z2d = r2 cos(th2) th2d adds m2 r2^2 cos^2(th2)."),
    Erratum("V", "V15", "-K c2 cos(a) th2d + K s2 sin(a) (phid + th2d)",
            "-K c2 cos(a) th2d + K s2 sin(a) (phid + th1d)",
            "index typo: the Christoffel sum gives (1/2)(dM15/dphi phid + dM15/dth1 th1d) "
            "+ ... with dM15/dphi = dM15/dth1, i.e. the angular rate of link 2's yaw a."),
    Erratum("V", "V35", "+m2 r2^2 c2 s2 (phid + th1d)", "-m2 r2^2 c2 s2 (phid + th1d)",
            "sign: Gamma = (1/2) dM33/dth2 phid + (1/2) dM34/dth2 th1d; with the printed "
            "sign V33 phid + V34 th1d + V35 th2d = 0 instead of the -2 m2 r2^2 c2 s2 th2d "
            "(phid + th1d) of d/dt(dL/dphid) that the paper itself derives."),
    Erratum("V", "V45", "+m2 r2^2 c2 s2 (phid + th1d)", "-m2 r2^2 c2 s2 (phid + th1d)",
            "same sign error as V35 in the th1 row (printed as V35 = V45)."),
    Erratum("V", "V55", "m2 r2^2 c2 s2 th2d", "0",
            "(1/2) dM55/dth2 th2d of the printed M55; the true M55 = J2 + m2 r2^2 is "
            "constant (consequence of the omitted 1/2 m2 z2d^2)."),
    Erratum("J", "J24", "-l2 s2 sin(phi + th2)", "-l2 s2 sin(phi + th1)",
            "index typo: eq. (6) itself has -l2 sin(th2) sin(phi + th1) th2d in yAd."),
    Erratum("J", "J31", "(not printed)", "0",
            "J31 appears in the matrix of eq. (7) but is not defined; eq. (6) "
            "(zAd = l2 c2 th2d) gives 0.", numeric=False),
    Erratum("B", "B31", "R/r", "R/(2 r)",
            "virtual work of the wheel forces tau/r along the heading at P -/+ (R/2) y_body: "
            "the yaw moment arm is the half track when R is the distance of the two wheels."),
    Erratum("B", "B32", "-R/r", "-R/(2 r)", "as B31 (left wheel)."),
    Erratum("B", "B43", "1/r", "1",
            "the common factor 1/r is also applied to the joint rows; tau_1 acts directly "
            "on th1 (virtual work tau_1 dth1)."),
    Erratum("B", "B54", "1/r", "1", "as B43 (tau_2 on th2)."),
    Erratum("eq", "eq18", "tau = Bhat^-1 [Ghat + F_art + K_D Xd]",
            "tau = Bbar^-1 [Gbar + F_art - K_D Xd]",
            "eq. (17) has K_D ed = -K_D Xd (ed = -Xd for a fixed X_d) and eq. (19) -K_D Xd; "
            "with +K_D Xd, dV/dt = +Xd^T K_D Xd >= 0 instead of -Xd^T K_D Xd. The hatted "
            "Bhat, Ghat are never defined; (17) and (19) use Bbar, Gbar of eq. (12).",
            numeric=False),
)


def _dtype(*arrays: np.ndarray) -> np.dtype:
    return np.result_type(*arrays, float)


def constraint_matrix(q: np.ndarray, p: Params, printed: bool = False) -> np.ndarray:
    """A(q) of eqs. (1)-(2), 1 x 5: A qd = 0 is the rolling constraint. Printed = corrected."""
    q = np.asarray(q)
    phi = q[2]
    A = np.zeros((1, 5), dtype=_dtype(q))
    A[0, 0], A[0, 1], A[0, 2] = -np.sin(phi), np.cos(phi), -p["d"]
    return A


def selection_matrix(q: np.ndarray, p: Params, printed: bool = False) -> np.ndarray:
    """S(q) of eq. (3): columns span the null space of A(q). Printed = corrected."""
    q = np.asarray(q)
    phi = q[2]
    d = p["d"]
    S = np.zeros((5, 4), dtype=_dtype(q))
    S[0, 0], S[0, 1] = np.cos(phi), -d * np.sin(phi)
    S[1, 0], S[1, 1] = np.sin(phi), d * np.cos(phi)
    S[2, 1] = S[3, 2] = S[4, 3] = 1.0
    return S


def task_jacobian(q: np.ndarray, p: Params, printed: bool = False) -> np.ndarray:
    """J(q) of eq. (7), Xd = J v with X = [xA, yA, zA, phi]."""
    q = np.asarray(q)
    phi, th1, th2 = q[2], q[3], q[4]
    a = phi + th1
    d, l2 = p["d"], p["l2"]
    c2, s2 = np.cos(th2), np.sin(th2)
    J = np.zeros((4, 4), dtype=_dtype(q))
    J[0, 0] = np.cos(phi)                                   # J11
    J[0, 1] = -d * np.sin(phi) - l2 * c2 * np.sin(a)        # J12
    J[0, 2] = -l2 * c2 * np.sin(a)                          # J13
    J[0, 3] = -l2 * s2 * np.cos(a)                          # J14
    J[1, 0] = np.sin(phi)                                   # J21
    J[1, 1] = d * np.cos(phi) + l2 * c2 * np.cos(a)         # J22
    J[1, 2] = l2 * c2 * np.cos(a)                           # J23
    J[1, 3] = -l2 * s2 * np.sin(phi + th2 if printed else a)  # J24 (printed: sin(phi + th2))
    # J31 is not printed; 0 in both versions. J32 = J33 = 0.
    J[2, 3] = l2 * c2                                       # J34
    J[3, 1] = 1.0                                           # row 4 = [0 1 0 0]
    return J


def mass_matrix(q: np.ndarray, p: Params, printed: bool = False) -> np.ndarray:
    """M(q) of Appendix A."""
    q = np.asarray(q)
    a, th2 = q[2] + q[3], q[4]
    m2, r2, J0, J1, J2 = p["m2"], p["r2"], p["J0"], p["J1"], p["J2"]
    K = m2 * r2
    c2, s2 = np.cos(th2), np.sin(th2)
    M = np.zeros((5, 5), dtype=_dtype(q))
    M[0, 0] = M[1, 1] = p["m0"] + p["m1"] + m2             # M11 = M22
    M[0, 2] = M[2, 0] = M[0, 3] = M[3, 0] = -K * c2 * np.sin(a)  # M13 = M31 = M14 = M41
    M[0, 4] = M[4, 0] = -K * s2 * np.cos(a)                 # M15 = M51
    M[1, 2] = M[2, 1] = M[1, 3] = M[3, 1] = K * c2 * np.cos(a)   # M23 = M32 = M24 = M42
    M[1, 4] = M[4, 1] = -K * s2 * np.sin(a)                 # M25 = M52
    rot = J2 + m2 * r2**2 * c2**2
    M[2, 2] = J0 + J1 + rot                                 # M33
    M[2, 3] = M[3, 2] = rot if printed else J1 + rot        # M34 = M43 (printed: no J1)
    M[3, 3] = J1 + rot                                      # M44
    M[4, 4] = J2 + m2 * r2**2 * (s2**2 if printed else 1.0)  # M55 (printed: sin^2 only)
    return M


def coriolis_matrix(q: np.ndarray, qd: np.ndarray, p: Params, printed: bool = False) -> np.ndarray:
    """V_m(q, qd) of Appendix A; corrected = Christoffel matrix of the corrected M."""
    q, qd = np.asarray(q), np.asarray(qd)
    a, th2 = q[2] + q[3], q[4]
    ad, th2d = qd[2] + qd[3], qd[4]
    m2, r2 = p["m2"], p["r2"]
    K, Kr = m2 * r2, m2 * r2**2
    c2, s2 = np.cos(th2), np.sin(th2)
    ca, sa = np.cos(a), np.sin(a)
    V = np.zeros((5, 5), dtype=_dtype(q, qd))
    V[0, 2] = V[0, 3] = -K * c2 * ca * ad + K * s2 * sa * th2d      # V13 = V14
    V[0, 4] = -K * c2 * ca * th2d + K * s2 * sa * (qd[2] + qd[4] if printed else ad)  # V15
    V[1, 2] = V[1, 3] = -K * c2 * sa * ad - K * s2 * ca * th2d      # V23 = V24
    V[1, 4] = -K * s2 * ca * ad - K * c2 * sa * th2d                # V25
    V[2, 4] = V[3, 4] = (1.0 if printed else -1.0) * Kr * c2 * s2 * ad  # V35 = V45 (printed: +)
    V[2, 2] = V[2, 3] = V[3, 2] = V[3, 3] = -Kr * c2 * s2 * th2d    # V33 = V34 = V43 = V44
    V[4, 2] = V[4, 3] = Kr * c2 * s2 * ad                           # V53 = V54
    V[4, 4] = Kr * c2 * s2 * th2d if printed else 0.0               # V55 (printed: nonzero)
    return V


def gravity(q: np.ndarray, p: Params, printed: bool = False) -> np.ndarray:
    """G(q) = dP/dq of eq. (23). Printed = corrected."""
    q = np.asarray(q)
    G = np.zeros(5, dtype=_dtype(q))
    G[4] = p["m2"] * p["g"] * p["r2"] * np.cos(q[4])  # G5
    return G


def input_matrix(q: np.ndarray, p: Params, printed: bool = False) -> np.ndarray:
    """B(q) of Appendix A, tau = [tau_r, tau_l, tau_1, tau_2]."""
    q = np.asarray(q)
    phi = q[2]
    r, R = p["r"], p["R"]
    arm = R if printed else R / 2.0                   # B31, B32 (printed: whole track)
    joint = 1.0 / r if printed else 1.0               # B43, B54 (printed: 1/r)
    B = np.zeros((5, 4), dtype=_dtype(q))
    B[0, 0] = B[0, 1] = np.cos(phi) / r               # B11 = B12
    B[1, 0] = B[1, 1] = np.sin(phi) / r               # B21 = B22
    B[2, 0], B[2, 1] = arm / r, -arm / r              # B31, B32
    B[3, 2] = B[4, 3] = joint                         # B43, B54
    return B
