"""Constrained dynamics with the multiplier: eq. (9) solved as one KKT system.

Eq. (9), M q̈ + C q̇ + G = B τ − Aᵀ λ, together with the rolling constraint differentiated once,
A q̈ + Ȧ q̇ = 0 (eqs. 1–2), is linear in (q̈, λ)::

    [ M  Aᵀ ] [ q̈ ]   [ B τ − (C q̇ + G) ]
    [ A  0  ] [ λ  ] = [ −Ȧ q̇            ]

M from CRBA, C q̇ + G from Pinocchio's nonLinearEffects (RNEA at q̈ = 0), A and Ȧ from the wheel
Jacobians (wmm.model.robot). The matrix is invertible whenever A has full row rank and M is positive
definite on its null space (Sᵀ M S > 0; M itself may be singular, e.g. massless wheels on joints).
The q̈ it gives equals the reduced form S v̇ + Ṡ v (wmm.dynamics.reduced), which never sees λ.

Meaning of λ. A is the lateral velocity of the axle midpoint P along e_l = (−sin φ, cos φ)
(A = e_lᵀ J_P), so a ground force F e_l at P has the generalized force J_Pᵀ e_l F = Aᵀ F. The
constraint force in (9) is −Aᵀ λ: λ (N) is the lateral force the tyres take from the ground,
counted along −e_l, i.e. the ground pushes the platform with −λ e_l. It is the force the tyres
must transmit without slipping. By Newton's law for the whole robot (the wheel forces act along
e_f only), −λ = m_total e_l · a_com.

Wheels as joints (m = 3, wmm.model.base): λ = [λ_lat, λ_r, λ_l]. λ_lat is the lateral force above; a
wheel's rolling row is e_fᵀ J_c, J_c the Jacobian of its contact point, so λ_w (N) is the
traction on wheel w counted along −e_f (the ground pushes the wheel with −λ_w e_f at its
contact point). Newton: −λ_lat = m_total e_l · a_com and −(λ_r + λ_l) = m_total e_f · a_com.
With massless wheels on their joints, the wheel's own equation gives λ_w = −τ_w / r.

λ without the KKT system (``multiplier``, the recorder's). The reduced form gives q̈ = S v̇ + Ṡ v
with Sᵀ M S v̇ = Sᵀ B τ − Sᵀ h, h = M Ṡ v + C q̇ + G (wmm.dynamics.reduced; M, h, S in Terms), so
eq. (9) leaves the generalized force

    Aᵀ λ = B τ − M q̈ − (C q̇ + G) = B τ − M S v̇ − h =: f.

Sᵀ f = 0 by the reduced equation, and the null space of Sᵀ is the range of Aᵀ (S spans the null
space of A), so f lies in that range; Aᵀ has full column rank (A full row rank), hence exactly

    λ = (A Aᵀ)⁻¹ A f,

an m × m solve (m ≤ 3) instead of the (n + m)-square KKT solve, and no CRBA or RNEA call beyond
the Terms'; its arithmetic is one compiled call (wmm.dynamics.multiplier_kernel: the numpy
formulation's numbers). It equals ``constrained_dynamics``'s λ to rounding (tests/test_kkt.py).
With no constraint (m = 0, an omnidirectional base) λ is empty.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from types import ModuleType

import numpy as np
import pinocchio as pin

from wmm.model.robot import Robot, Terms


@dataclass(frozen=True)
class ConstrainedMotion:
    """The solution of the KKT system: q̈ and the multipliers λ (N).

    ``lam`` is a float (the lateral force) for m = 1, the array [λ_lat, λ_r, λ_l] for m = 3.
    """

    qddot: np.ndarray
    lam: float | np.ndarray


def constrained_dynamics(robot: Robot, q: np.ndarray, qdot: np.ndarray,
                         tau: np.ndarray) -> ConstrainedMotion:
    """Solve eq. (9) with A q̈ = −Ȧ q̇ for (q̈, λ) at (q, q̇) under the input τ."""
    M = robot.mass_matrix(q)
    bias = pin.nonLinearEffects(robot.model, robot.data, q, qdot)  # C q̇ + G
    A = robot.constraint_matrix(q)
    m = len(A)
    kkt = np.block([[M, A.T], [A, np.zeros((m, m))]])
    rhs = np.concatenate((robot.input_matrix(q) @ tau - bias,
                          -robot.constraint_matrix_rate(q, qdot) @ qdot))
    solution = np.linalg.solve(kkt, rhs)
    lam = solution[robot.nv:]
    return ConstrainedMotion(solution[:robot.nv], float(lam[0]) if m == 1 else lam)


@cache
def multiplier_kernel() -> ModuleType:
    """wmm.dynamics.multiplier_kernel (numba), imported where λ or the residual is first
    recorded (an import statement per call would cost more than the kernel)."""
    from wmm.dynamics import multiplier_kernel

    return multiplier_kernel


def multiplier(robot: Robot, terms: Terms, tau: np.ndarray) -> float | np.ndarray:
    """λ = (A Aᵀ)⁻¹ A (B τ − M S v̇ − h) at the Terms' state, v̇ the reduced dynamics' (module
    docstring); a float for m = 1, else an array (empty for m = 0), as ConstrainedMotion.lam.
    A and B are read where the robot keeps them (no copies: a step's residual computed A)."""
    m = robot.n_constraints
    if m == 0:
        return np.zeros(0)
    q, kernel = terms.q, multiplier_kernel()
    lam, info = kernel.multiplier_values(kernel.DPOSV, *robot.constraint_and_input(q),
                                         np.asarray(tau, dtype=float), terms.S, terms.M, terms.h,
                                         terms.reduced_mass, terms.reduced_bias,
                                         robot.reduced_input)
    if info != 0:
        raise np.linalg.LinAlgError(f"matrix not positive definite (dposv info={info})")
    return float(lam[0]) if m == 1 else lam


def lateral_force(robot: Robot, terms: Terms, tau: np.ndarray, t: float) -> float | np.ndarray:
    """Recorder for wmm.simulation.simulate: λ at the sampled state (``recorders={"lam": ...}``);
    the recorded ``lam`` is N values for m = 1, N × 3 with wheel joints (``multiplier``)."""
    return multiplier(robot, terms, tau)
