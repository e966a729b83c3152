"""Closed-loop simulation of the reduced-velocity dynamics.

State y = [q, v]; the ODE is q̇ = S(q) v and Sᵀ M S v̇ = Sᵀ B τ − Sᵀ (M Ṡ v + C q̇ + G) with τ from
the controller (wmm.dynamics.reduced, wmm.control.apf). Integrating q̇ = S v keeps the rolling
constraint A q̇ = 0 exactly; the record ``residual`` = |A(q) q̇| (A from Pinocchio's wheel
Jacobians) shows it.

The record ``detJ`` is det J for a square J (the paper's robot: its sign shows crossings of a
singularity); for a redundant robot (J wider than tall) it is the manipulability
√det(J Jᵀ) ≥ 0, which vanishes at the same singularities (rank J < 4).

Integrators: scipy's adaptive DOP853 or RK45 (rtol, atol), or classical fixed-step RK4. The run
stops, keeping every sample so far, on a non-finite or diverging state, on an integrator
failure, on Ctrl-C (KeyboardInterrupt), or when the ``stop`` callback asks (the CLI's Ctrl-C and
SIGTERM: status 'interrupted' or 'terminated'). A run too long to hold or to finish is refused
before it starts (wmm.simulation.budget).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import DOP853, RK45

from wmm.control.controller import Controller, Recorder, controller_recorders
from wmm.dynamics.kkt import lateral_force
from wmm.dynamics.reduced import reduced_acceleration
from wmm.errors import InputError, shown
from wmm.files.tomlfile import is_number
from wmm.model.robot import Robot, Terms
from wmm.simulation.budget import (
    check_adaptive_evaluations,
    check_memory,
    check_rk4_steps,
    sample_count,
    spectral_radius,
)

METHODS = ("DOP853", "RK45", "rk4")
STOPS = {"interrupted": "interrupted by the user (Ctrl-C)",
         "terminated": "terminated by a signal (SIGTERM)"}
"""The statuses a ``stop`` request may end a run with, and their messages."""


@dataclass(frozen=True)
class SimulationOptions:
    """How to integrate and what counts as reaching the goal."""

    t_final: float = 700.0
    """s; the paper's scenario (wmm simulate's default) runs 700 s."""
    method: str = "DOP853"
    rtol: float = 1e-9
    atol: float = 1e-11
    sample_dt: float = 0.05
    rk4_step: float = 0.005
    goal_tolerance: float = 0.01
    singularity_threshold: float = 0.05
    divergence_bound: float = 1e6

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError(f"unknown integration method {shown(self.method)}; use one of "
                             f"{METHODS}")
        for name in ("t_final", "rtol", "atol", "sample_dt", "rk4_step", "goal_tolerance",
                     "singularity_threshold", "divergence_bound"):
            value = getattr(self, name)
            if not (is_number(value) and np.isfinite(value) and value > 0):
                raise InputError(f"simulation.{name} must be a positive number, got "
                                 f"{shown(value)}")
        if self.sample_dt > self.t_final:
            raise InputError(f"simulation.sample_dt = {self.sample_dt:g} s is longer than "
                             f"t_final = {self.t_final:g} s: only the start would be recorded")
        samples = sample_count(self.t_final, self.sample_dt)
        if self.method == "rk4":
            per_sample = self.sample_dt / self.rk4_step
            if abs(per_sample - round(per_sample)) > 1e-9 * per_sample:
                raise InputError("simulation.sample_dt must be a whole multiple of "
                                 "simulation.rk4_step")
            check_rk4_steps(samples, round(per_sample))

    @property
    def sample_count(self) -> int:
        """How many samples a run records: len(sample_times()), counted without building it."""
        return sample_count(self.t_final, self.sample_dt)

    def sample_times(self) -> np.ndarray:
        """0, sample_dt, 2 sample_dt, ... up to t_final: where the run is recorded."""
        return np.arange(0.0, self.t_final + 0.5 * self.sample_dt, self.sample_dt)


def task_jacobian_measure(J: np.ndarray) -> float:
    """det J if J is square, else the manipulability √det(J Jᵀ) (the record ``detJ``)."""
    if J.shape[0] == J.shape[1]:
        return float(np.linalg.det(J))
    return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))


class ClosedLoop:
    """The closed-loop right-hand side y ↦ ẏ, counting its evaluations."""

    def __init__(self, robot: Robot, controller: Controller):
        self.robot, self.controller = robot, controller
        self.evaluations = 0
        self._nq = robot.nq

    def state_terms(self, t: float, y: np.ndarray) -> Terms:
        """Pinocchio's terms at the state y = [q, v] at time t."""
        terms = self.robot.terms(y[: self._nq], y[self._nq:])
        terms.t = t
        return terms

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        self.evaluations += 1
        terms = self.state_terms(t, y)
        tau = self.controller.torque(self.robot, terms)
        return np.concatenate((terms.qdot, reduced_acceleration(self.robot, terms, tau)))


@dataclass
class SimulationResult:
    """The sampled trajectory and how the run ended."""

    arrays: dict[str, np.ndarray]
    status: str
    """'completed', 'diverged', 'interrupted' or 'terminated' (STOPS)."""
    message: str
    rhs_evaluations: int
    wall_time: float
    options: SimulationOptions = field(default_factory=SimulationOptions)

    def __repr__(self) -> str:
        t = self.arrays.get("t", np.zeros(0))
        span = f"t = {t[0]:g} to {t[-1]:g} s" if len(t) else "no samples"
        return (f"SimulationResult(status={self.status!r}, {len(t)} samples, {span}, "
                f"{self.rhs_evaluations} RHS evaluations, {self.wall_time:.2f} s wall, "
                f"records: {', '.join(self.arrays)})")


class _Recorder:
    """Evaluates the records at sample times; each sample is one row of all of them, appended
    whole (an interrupt never leaves the arrays of different lengths)."""

    def __init__(self, loop: ClosedLoop, extra: Mapping[str, Recorder],
                 on_sample: Callable[[float, np.ndarray], None] | None):
        self.loop, self.extra, self.on_sample = loop, dict(extra), on_sample
        self.rows: list[np.ndarray] = []
        self.layout: list[tuple[str, tuple[int, ...]]] = []
        """(name, shape) of each record, in row order."""

    def sample(self, t: float, y: np.ndarray) -> None:
        robot, controller = self.loop.robot, self.loop.controller
        terms = self.loop.state_terms(t, y)
        tau = controller.torque(robot, terms)
        row: dict[str, np.ndarray | float] = {
            "t": t,
            "q": terms.q,
            "v": terms.v,
            "X": terms.X,
            "tau": tau,
            "V": controller.lyapunov(terms),
            "detJ": task_jacobian_measure(terms.J),
            "residual": float(np.abs(robot.constraint_matrix(terms.q) @ terms.qdot).max()),
            "wheel_speed": robot.wheel_speeds(terms.q, terms.v),
        }
        for name, record in self.extra.items():
            row[name] = record(robot, terms, tau, t)
        values = [np.asarray(value, dtype=float) for value in row.values()]
        if not self.layout:
            self.layout = [(name, value.shape) for name, value in zip(row, values, strict=True)]
        self.rows.append(np.concatenate([value.ravel() for value in values]))
        if self.on_sample:
            self.on_sample(t, terms.q)

    @property
    def floats(self) -> int:
        """Numbers per sample."""
        return len(self.rows[0]) if self.rows else 0

    @property
    def last_time(self) -> float:
        return float(self.rows[-1][0]) if self.rows else 0.0

    def arrays(self) -> dict[str, np.ndarray]:
        table = np.array(self.rows)
        arrays, start = {}, 0
        for name, shape in self.layout:
            size = math.prod(shape)
            arrays[name] = table[:, start:start + size].reshape(len(table), *shape).copy()
            start += size
        return arrays


def _check_state(y: np.ndarray, bound: float) -> str | None:
    if not np.all(np.isfinite(y)):
        return "the state became NaN or infinite"
    if np.abs(y).max() > bound:
        return f"the state diverged (|y| > {bound:g})"
    return None


def check_budget(robot: Robot, controller: Controller, q0: np.ndarray,
                 options: SimulationOptions) -> None:
    """Refuse (InputError, with the numbers) a run from rest at q0 that would not fit in memory
    or, with an adaptive method, not finish (wmm.simulation.budget), before any work: one
    sample is recorded to count its numbers (a run's recorders add a few more; simulate checks
    the memory again with them), ∂ẏ/∂y is taken by differences. Call it with a fresh
    controller: its torque is evaluated."""
    loop = ClosedLoop(robot, controller)
    recorder = _Recorder(loop, {}, None)
    y0 = np.concatenate((q0, np.zeros(robot.n_reduced)))
    recorder.sample(0.0, y0)
    check_memory(options.sample_count, recorder.floats)
    if options.method != "rk4":
        rho = spectral_radius(lambda y: loop(0.0, y), y0)
        check_adaptive_evaluations(options.method, options.t_final, rho)


def simulate(robot: Robot, controller: Controller, q0: np.ndarray, v0: np.ndarray | None = None,
             options: SimulationOptions | None = None,
             progress: Callable[[float, float], None] | None = None,
             recorders: Mapping[str, Recorder] | None = None,
             on_sample: Callable[[float, np.ndarray], None] | None = None,
             stop: Callable[[], str | None] | None = None) -> SimulationResult:
    """Integrate the closed loop from (q0, v0) over [0, t_final], sampled every sample_dt.

    ``progress(t, t_final)`` is called after each step, ``on_sample(t, q)`` after each sample
    (the live viewer streams with it). Besides the standard records, every run records ``lam``,
    the constraint forces λ of eq. (9) (wmm.dynamics.kkt), the controller's own records
    (``controller.recorders()``, e.g. ``clearance``) and any ``recorders`` given here.
    ``stop()`` is asked after each step: a status of STOPS ends the run there, with every
    sample so far. A run whose samples would not fit in memory is refused (InputError) after
    the first sample, before any step (wmm.simulation.budget).
    """
    options = options or SimulationOptions()
    q0 = np.asarray(q0, dtype=float)
    v0 = np.zeros(robot.n_reduced) if v0 is None else np.asarray(v0, dtype=float)
    if q0.shape != (robot.nq,) or v0.shape != (robot.n_reduced,):
        raise InputError(f"start state must have {robot.nq} + {robot.n_reduced} values")
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(v0))):
        raise InputError("start state has NaN or infinite values")
    loop = ClosedLoop(robot, controller)
    records = {"lam": lateral_force, **controller_recorders(controller), **(recorders or {})}
    recorder = _Recorder(loop, records, on_sample)
    y0 = np.concatenate((q0, v0))
    status, message = "completed", ""
    started = time.perf_counter()
    try:
        recorder.sample(0.0, y0)
        check_memory(options.sample_count, recorder.floats)
        samples = options.sample_times()
        message = f"reached t = {samples[-1]:g} s"
        stepper = _rk4_steps if options.method == "rk4" else _adaptive_steps
        for t, dense, y in stepper(loop, y0, samples, options):
            problem = _check_state(y, options.divergence_bound)
            if problem:
                status, message = "diverged", f"stopped at t = {t:.6g} s: {problem}"
                break
            for ts in dense:
                recorder.sample(*ts)
            if progress:
                progress(t, options.t_final)
            requested = stop() if stop else None
            if requested:
                status = requested
                message = f"{STOPS[requested]} at t = {recorder.last_time:.6g} s"
                break
    except _IntegratorFailure as failure:
        status, message = "diverged", str(failure)
    except np.linalg.LinAlgError as exc:
        status, message = "diverged", f"stopped: {exc}"
    except KeyboardInterrupt:
        status = "interrupted"
        message = f"{STOPS[status]} at t = {recorder.last_time:.6g} s"
    return SimulationResult(recorder.arrays(), status, message, loop.evaluations,
                            time.perf_counter() - started, options)


class _IntegratorFailure(RuntimeError):
    pass


def _adaptive_steps(loop: ClosedLoop, y0: np.ndarray, samples: np.ndarray,
                    options: SimulationOptions):
    """Yield (t, [(t_sample, y_sample), ...], y) after each accepted adaptive step."""
    solver_type = DOP853 if options.method == "DOP853" else RK45
    solver = solver_type(loop, 0.0, y0, samples[-1], rtol=options.rtol, atol=options.atol)
    next_sample = 1
    while solver.status == "running":
        message = solver.step()
        if solver.status == "failed":
            raise _IntegratorFailure(f"stopped at t = {solver.t:.6g} s: {message}")
        dense = solver.dense_output()
        stop = int(np.searchsorted(samples, solver.t, side="right"))
        batch = [(float(ts), dense(ts)) for ts in samples[next_sample:stop]]
        next_sample = stop
        yield solver.t, batch, solver.y


def _rk4_steps(loop: ClosedLoop, y0: np.ndarray, samples: np.ndarray,
               options: SimulationOptions):
    """Classical RK4 with step rk4_step; samples fall on steps (sample_dt a multiple of it)."""
    per_sample = round(options.sample_dt / options.rk4_step)
    h, y = options.rk4_step, y0.copy()
    for index in range(1, len(samples)):
        for step in range(per_sample):
            t = samples[index - 1] + step * h
            k1 = loop(t, y)
            k2 = loop(t + h / 2, y + h / 2 * k1)
            k3 = loop(t + h / 2, y + h / 2 * k2)
            k4 = loop(t + h, y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        yield samples[index], [(float(samples[index]), y)], y
