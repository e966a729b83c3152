"""The terms of one closed-loop step at (t, q, v), computed once (Robot.terms) and shared.

The controller and the reduced dynamics (wmm.dynamics.reduced) both read them: S(q), q̇ = S v,
M (CRBA), h = M Ṡ v + C q̇ + G (one RNEA at q̈ = Ṡ v), G, the task X (eq. 5) and J = J_full S
(eq. 7), and the reduced mass matrix Sᵀ M S.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(slots=True)
class Terms:
    """Everything one closed-loop step needs at (t, q, v), computed once (see Robot.terms).

    ``t`` is the time of the state; the simulator sets it (moving obstacles depend on it).
    """

    q: np.ndarray
    v: np.ndarray
    S: np.ndarray
    qdot: np.ndarray
    M: np.ndarray
    h: np.ndarray
    """M Ṡ v + C q̇ + G: RNEA at q̈ = Ṡ v."""
    G: np.ndarray
    X: np.ndarray
    J: np.ndarray
    reduced_mass: np.ndarray = field(init=False)
    t: float = 0.0

    def __post_init__(self) -> None:
        self.reduced_mass = self.S.T @ self.M @ self.S
