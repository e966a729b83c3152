"""What every controller gives the simulator: a torque, a monitored Lyapunov function, an error.

A controller maps the state's terms (wmm.model.robot.Terms: q, v, S, M, h, G, X, J, t) to the input
τ; the simulator (wmm.simulation.simulate) integrates the reduced dynamics under it and records the
Lyapunov (energy) function V along the motion. Filters such as the limit QP (wmm.control.limits) are
controllers wrapping a nominal one. Extra per-sample records are ``Recorder`` functions f(robot,
terms, τ, t).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from wmm.model.robot import Robot, Terms

Recorder = Callable[[Robot, Terms, np.ndarray, float], np.ndarray | float]
"""An extra per-sample record: f(robot, terms, tau, t)."""


class Controller(Protocol):
    """What the simulator needs of a controller."""

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        """The input τ at the state described by ``terms``."""
        ...

    def lyapunov(self, terms: Terms) -> float:
        """The monitored Lyapunov (energy) function at this state."""
        ...

    def error(self, X: np.ndarray) -> np.ndarray:
        """The task error X_d − X."""
        ...
