"""The ``[optimal_control]`` scenario section: the horizon, the node spacing, the cost weights.

Keys (all optional; seconds, Hz, weights on dimensionless residuals, docs/optimal_control.md)::

    [optimal_control]
    horizon = 20.0            # s, T: the reach must be done by then (wmm optimize --horizon)
    dt = 0.1                  # s, node spacing; τ is held over each interval
    iterations = 300          # the solver's most iterations (box-FDDP)
    task = 1.0                # running weight on |X − X_d|² (one number or 4: x_A, y_A, z_A, φ;
                              # m and radians: weights, not angles)
    torque = 0.01             # running weight on |τ / τ_max|²
    velocity = 0.01           # running weight on |v|²
    terminal_task = 1.0e4     # weight on |X(T) − X_d|² (one number or 4)
    terminal_velocity = 100.0 # weight on |v(T)|²
    mpc_rate = 10.0           # Hz: how often the MPC controller re-solves
    mpc_horizon = 3.0         # s: its receding horizon
    mpc_iterations = 5        # its iterations per solve (warm-started)

The torque bounds are the scenario's [limits] torque (else the robot's defaults,
wmm.scenario.limits); the optimal-control code (wmm.optimal) reads this section through
:class:`OptimalControlOptions`. An unknown key, a non-positive number or a horizon that is not a
whole number of intervals (at most MAX_NODES) is an :class:`~wmm.errors.InputError` naming
the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from wmm.errors import InputError, shown
from wmm.files.tomlfile import check_positive, check_sections, float_array, is_number

MAX_NODES = 10_000
"""The most intervals a horizon may have (each node holds its own scratch; ~1 ms a pass)."""
_TASK_WEIGHTS = ("task", "terminal_task")
_COUNTS = ("iterations", "mpc_iterations")


def _weights(value: float) -> np.ndarray:
    return np.full(4, value)


@dataclass(frozen=True)
class OptimalControlOptions:
    """The validated section (SI units; weights as 4-vectors for the task)."""

    horizon: float = 20.0
    dt: float = 0.1
    iterations: int = 300
    task: np.ndarray = field(default_factory=lambda: _weights(1.0))
    torque: float = 0.01
    velocity: float = 0.01
    terminal_task: np.ndarray = field(default_factory=lambda: _weights(1.0e4))
    terminal_velocity: float = 100.0
    mpc_rate: float = 10.0
    mpc_horizon: float = 3.0
    mpc_iterations: int = 5

    def __post_init__(self) -> None:
        check_positive("optimal_control", self, ("horizon", "dt", "mpc_rate", "mpc_horizon"))
        for name in _COUNTS:
            value = getattr(self, name)
            if not (is_number(value) and value == int(value) and value >= 1):
                raise InputError(f"optimal_control.{name} must be a whole number ≥ 1, got "
                                 f"{shown(value)}")
        for name in ("torque", "velocity", "terminal_velocity"):
            value = getattr(self, name)
            if not (is_number(value) and np.isfinite(value) and value >= 0):
                raise InputError(f"optimal_control.{name} must be a number ≥ 0, got "
                                 f"{shown(value)}")
        for name in _TASK_WEIGHTS:
            weights = getattr(self, name)
            if weights.shape != (4,) or not np.all(np.isfinite(weights)) or weights.min() < 0:
                raise InputError(f"optimal_control.{name} must be one or 4 numbers ≥ 0")
        if self.terminal_task[:3].max() <= 0:
            raise InputError("optimal_control.terminal_task must weigh the position (x_A, y_A, "
                             "z_A): the reach is its goal")
        self.nodes_in(self.horizon, "horizon")
        self.nodes_in(self.mpc_horizon, "mpc_horizon")
        self.nodes_in(1.0 / self.mpc_rate, "1 / mpc_rate")

    def nodes_in(self, duration: float, name: str = "horizon") -> int:
        """How many intervals of dt make ``duration`` (a whole number, else InputError)."""
        if not (is_number(duration) and np.isfinite(duration) and duration > 0):
            raise InputError(f"optimal_control.{name} must be a positive number of seconds, "
                             f"got {shown(duration)}")
        count = duration / self.dt
        if abs(count - round(count)) > 1e-9 * count or round(count) < 1:
            raise InputError(f"optimal_control.{name} = {duration:g} s is not a whole number of "
                             f"intervals dt = {self.dt:g} s")
        if round(count) > MAX_NODES:
            raise InputError(f"optimal_control.{name} = {duration:g} s is {round(count)} "
                             f"intervals of dt = {self.dt:g} s; at most {MAX_NODES}")
        return round(count)

    def with_horizon(self, horizon: float | None) -> OptimalControlOptions:
        """These options with another horizon T (the CLI's --horizon); None: unchanged."""
        return self if horizon is None else replace(self, horizon=horizon)


OPTIMAL_CONTROL_KEYS = {f.name for f in fields(OptimalControlOptions)}


def parse_optimal_control(raw: Any, origin: str) -> OptimalControlOptions:
    """The ``[optimal_control]`` table as options (one-line InputError naming a bad key)."""
    check_sections({"optimal_control": raw}, {"optimal_control": OPTIMAL_CONTROL_KEYS}, origin)
    values = dict(raw)
    for name in _TASK_WEIGHTS:
        if name in values:
            weights = np.atleast_1d(float_array(f"{origin}: optimal_control.{name}", values[name]))
            if weights.shape not in ((1,), (4,)):
                raise InputError(f"{origin}: optimal_control.{name} must be one or 4 numbers")
            values[name] = np.broadcast_to(weights, (4,)).copy()
    try:
        return OptimalControlOptions(**values)
    except InputError as exc:
        raise InputError(f"{origin}: {exc}") from None
