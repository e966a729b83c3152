"""The terms of one closed-loop step at (t, q, v), computed once (Robot.terms) and shared.

The controller and the reduced dynamics (wmm.dynamics.reduced) both read them: S(q), q̇ = S v,
M (CRBA), h = M Ṡ v + C q̇ + G (one RNEA at q̈ = Ṡ v, the drift Ṡ v kept), G, the task X
(eq. 5) and J = J_full S (eq. 7), the reduced mass matrix Sᵀ M S and the reduced bias Sᵀ h
(of the reduced dynamics Sᵀ M S v̇ = Sᵀ B τ − Sᵀ h: the tracking law, the limit QP and the
dynamics read it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Callable

    from wmm.model.robot import Robot


@dataclass(slots=True)
class Terms:
    """Everything one closed-loop step needs at (t, q, v), computed once (see Robot.terms).

    ``t`` is the time of the state; the simulator sets it (moving obstacles depend on it).
    ``G`` is computed at its first read, by ``gravity_at(q)`` (Robot.terms: the generalized
    gravity on a Data of its own, the same bits as on the robot's Data): only the APF law reads
    it, so a run's tracking RHS makes no gravity pass.
    """

    q: np.ndarray
    v: np.ndarray
    S: np.ndarray
    qdot: np.ndarray
    M: np.ndarray
    h: np.ndarray
    """M Ṡ v + C q̇ + G: RNEA at q̈ = Ṡ v."""
    gravity_at: Callable[[np.ndarray], np.ndarray]
    """q ↦ G(q), a new array at each call (G's first read calls it)."""
    X: np.ndarray
    J: np.ndarray
    drift: np.ndarray
    """Ṡ v, the drift of q̈ = S v̇ + Ṡ v (the RNEA's q̈ in h)."""
    reduced_mass: np.ndarray
    """Sᵀ M S."""
    reduced_bias: np.ndarray
    """Sᵀ h."""
    t: float = 0.0
    _gravity: np.ndarray | None = None
    """G once read (None before)."""

    @property
    def G(self) -> np.ndarray:
        """G(q), the generalized gravity: gravity_at(q) at the first read, the same array after."""
        if self._gravity is None:
            self._gravity = self.gravity_at(self.q)
        return self._gravity


_COMPUTED = ("S", "qdot", "M", "h", "gravity_at", "X", "J", "drift", "reduced_mass",
             "reduced_bias")
"""The fields Robot.terms computes (Pinocchio's calls)."""


class LazyTerms(Terms):
    """The terms at (t, q, v) whose computed fields are Robot.terms(q, v)'s, made at the first
    read of any of them: a reader of q, v and t only (a recorder of the clearance) costs no
    Pinocchio call. The values are those of Robot.terms, the same calls at the same (q, v)."""

    __slots__ = ("_robot",)

    def __init__(self, robot: Robot, q: np.ndarray, v: np.ndarray, t: float):
        self._robot = robot
        self.q, self.v, self.t, self._gravity = q, v, t, None

    def __getattr__(self, name: str) -> Any:
        """Called for an unset field only: computes every one of them, then answers."""
        if name not in _COMPUTED:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        terms = self._robot.terms(self.q, self.v)
        for computed in _COMPUTED:
            setattr(self, computed, getattr(terms, computed))
        return getattr(terms, name)
