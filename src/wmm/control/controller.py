"""What every controller gives the simulator: a torque, a monitored Lyapunov function, an error.

A controller maps the state's terms (wmm.model.robot.Terms: q, v, S, M, h, G, X, J, t) to the input
τ; the simulator (wmm.simulation.simulate) integrates the reduced dynamics under it and records the
Lyapunov (energy) function V along the motion. Filters such as the limit QP (wmm.control.limits) are
controllers wrapping a nominal one.

Two optional methods let a controller carry its own bookkeeping: ``recorders()`` returns extra
per-sample records (``Recorder`` functions f(robot, terms, τ, t), e.g. the obstacle clearance),
which ``simulate`` adds to the result; ``report(robot, arrays, extremes)`` returns entries for
summary.json (e.g. the limit QP's statistics) from the sampled arrays and the extremes over every
integrator step (SimulationResult.extremes: rows [min, max] per record); ``after_step(robot,
t, q, v)`` is told each accepted step's end state, between steps (a controller may update a
discrete state there, e.g. a reference clock: within a step the torque stays a function of
(t, q, v)). A wrapping controller passes its nominal's on.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol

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


def controller_recorders(controller: Controller) -> dict[str, Recorder]:
    """The extra per-sample records the controller offers (its optional ``recorders()``)."""
    offer = getattr(controller, "recorders", None)
    return dict(offer()) if offer is not None else {}


def controller_after_step(controller: Controller) -> Callable[[Robot, float, np.ndarray,
                                                                np.ndarray], None] | None:
    """The controller's optional ``after_step``, else None."""
    return getattr(controller, "after_step", None)


def controller_report(controller: Controller, robot: Robot, arrays: Mapping[str, np.ndarray],
                      extremes: Mapping[str, np.ndarray] | None = None) -> dict[str, Any]:
    """The controller's entries for summary.json (its optional ``report()``), else none.
    Without ``extremes`` the samples stand for them."""
    report = getattr(controller, "report", None)
    if report is None:
        return {}
    return dict(report(robot, arrays, arrays if extremes is None else extremes))
