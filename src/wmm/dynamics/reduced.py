"""Reduced-velocity dynamics: the constrained equations of motion without multipliers.

Substituting q̇ = S v, q̈ = S v̇ + Ṡ v into eq. (9) and multiplying by Sᵀ removes Aᵀλ
(Sᵀ Aᵀ = 0, eq. 3)::

    Sᵀ M S v̇ + Sᵀ (M Ṡ v + C S v) + Sᵀ G = Sᵀ B τ

The bracket plus gravity, h = M Ṡ v + C q̇ + G, is one RNEA call at q̈ = Ṡ v (Robot.terms); Sᵀ M S
is symmetric positive definite, so v̇ is one Cholesky solve. This form never inverts J, so it holds
through kinematic singularities, unlike the task-space form (10)–(12) (wmm.dynamics.task_space).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import cast

import numpy as np
from scipy.linalg import lapack

from wmm.model.robot import Robot, Terms


def solve_spd(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x with matrix @ x = rhs, matrix symmetric positive definite (LAPACK dposv)."""
    _, x, info = lapack.dposv(matrix, rhs)
    check_definite(info)
    return np.asarray(x)


def check_definite(info: int) -> None:
    """dposv's failure (info ≠ 0) as numpy's error."""
    if info != 0:
        raise np.linalg.LinAlgError(f"matrix not positive definite (dposv info={info})")


def reduced_force(robot: Robot, tau: np.ndarray) -> np.ndarray:
    """Sᵀ B τ: the input's generalized force on v (Sᵀ B is constant, see wmm.model.base)."""
    return robot.reduced_input @ tau


def reduced_acceleration(robot: Robot, terms: Terms, tau: np.ndarray) -> np.ndarray:
    """v̇ from Sᵀ M S v̇ = Sᵀ B τ − Sᵀ h."""
    return solve_spd(terms.reduced_mass, reduced_force(robot, tau) - terms.reduced_bias)


def state_derivative(robot: Robot, terms: Terms, tau: np.ndarray) -> np.ndarray:
    """ẏ = [q̇, v̇] at the Terms' state under τ: [terms.qdot, reduced_acceleration(robot, terms,
    tau)] bit for bit, in one compiled call (wmm.dynamics.reduced_kernel.state_rate: q̇, then
    LAPACK's dposv, the routine scipy calls, for v̇)."""
    rate = np.empty(len(terms.qdot) + len(terms.v))  # without Robot's size properties' calls
    write_state_derivative(robot, terms, np.ascontiguousarray(tau, dtype=float), rate)
    return rate


def write_state_derivative(robot: Robot, terms: Terms, tau: np.ndarray,
                           rate: np.ndarray) -> None:
    """``state_derivative`` written into ``rate`` (n + (n − m) entries), τ float64 and
    contiguous."""
    kernel, dposv = state_rate_kernel()
    check_definite(kernel(dposv, terms.qdot, robot.reduced_input, tau, terms.reduced_bias,
                          terms.reduced_mass, rate))


@cache
def state_rate_kernel() -> tuple[Callable[..., int], int]:
    """wmm.dynamics.reduced_kernel.state_rate and the address of dposv it takes, imported (with
    numba) at the first call."""
    from wmm.dynamics.multiplier_kernel import DPOSV
    from wmm.dynamics.reduced_kernel import state_rate

    return cast(Callable[..., int], state_rate), DPOSV


def configuration_acceleration(robot: Robot, terms: Terms, vdot: np.ndarray) -> np.ndarray:
    """q̈ = S v̇ + Ṡ v."""
    return terms.S @ vdot + terms.drift


def spin_projector(robot: Robot) -> np.ndarray | None:
    """Π = I − (SᵀB)⁺ SᵀB, the projector onto the torques that give no reduced force (None if
    there are none: SᵀB invertible; an omnidirectional base's wheel spin mode otherwise)."""
    if robot.n_inputs == robot.n_reduced:
        return None
    return np.eye(robot.n_inputs) - robot.reduced_input_inverse @ robot.reduced_input
