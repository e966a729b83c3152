"""Closed-loop simulation of the reduced-velocity dynamics.

State y = [q, v]; the ODE is q̇ = S(q) v and Sᵀ M S v̇ = Sᵀ B τ − Sᵀ (M Ṡ v + C q̇ + G) with τ from
the controller (wmm.dynamics.reduced, wmm.control.apf). Integrating q̇ = S v keeps the rolling
constraint A q̇ = 0 exactly; the record ``residual`` = |A(q) q̇| (A from Pinocchio's wheel
Jacobians) shows it.

The record ``detJ`` is det J for a square J (the paper's robot: its sign shows crossings of a
singularity); for a redundant robot (J wider than tall) it is the manipulability
√det(J Jᵀ) ≥ 0, which vanishes at the same singularities (rank J < 4).

Tip-over. With ``stop_on_tip`` the run ends after the step in which a sample first tipped (the
zero-moment point outside the support polygon, tip margin < 0: wmm.dynamics.contact.tipping_test,
from the sample's Terms and τ, the recorded contact arrays' margin to rounding): the outcome is
decided there (wmm.world.outcome: never a success after it), and past it the model, its wheels
on the floor, no longer describes the robot. Its status is 'tipped', every sample so far kept.

Integrators: scipy's adaptive DOP853 (its step arithmetic compiled, wmm.simulation.dop853) or
RK45 (rtol, atol), or classical fixed-step RK4. The run stops, keeping every sample so far, on a
non-finite or diverging state, on an integrator failure, on Ctrl-C (KeyboardInterrupt), or when
the ``stop`` callback asks (the CLI's Ctrl-C and SIGTERM: status 'interrupted' or
'terminated'). A run too long to hold or to finish is refused before it starts
(wmm.simulation.budget).

Extremes over every step. The records are kept at the samples, but a peak torque, speed or
constraint force, or a closest approach, can fall between two samples. So every integrator
step's end state (RK4: every step; DOP853/RK45: every accepted step) is recorded too, in
chunks, and folded into ``SimulationResult.extremes``: per record, its smallest and largest
value over every step and every sample. Between two steps (RK4's h, or an adaptive step) a
record is not seen; those steps are what the integrator's own error control resolves.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, cast

import numpy as np

from wmm.control.controller import (
    Controller,
    Recorder,
    controller_after_step,
    controller_recorders,
)
from wmm.dynamics.kkt import lateral_force, multiplier, multiplier_kernel
from wmm.dynamics.reduced import state_derivative
from wmm.errors import InputError, shown
from wmm.files.tomlfile import check_positive
from wmm.model.base import AxleGeometry
from wmm.model.robot import Robot, Terms
from wmm.simulation.budget import (
    check_adaptive_evaluations,
    check_memory,
    check_rk4_steps,
    sample_count,
    spectral_radius,
)

if TYPE_CHECKING:
    from wmm.simulation.compiled import CompiledLoop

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
    stop_on_tip: bool = False
    """End the run at its first tipped sample (status 'tipped'; the module docstring)."""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError(f"unknown integration method {shown(self.method)}; use one of "
                             f"{METHODS}")
        check_positive("simulation", self, ("t_final", "rtol", "atol", "sample_dt", "rk4_step",
                                            "goal_tolerance", "singularity_threshold",
                                            "divergence_bound"))
        if not isinstance(self.stop_on_tip, bool):
            raise InputError(f"simulation.stop_on_tip must be true or false, got "
                             f"{shown(self.stop_on_tip)}")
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
    """det J if J is square, else the manipulability √det(J Jᵀ) (the record ``detJ``; math's
    sqrt, correctly rounded as numpy's, without a ufunc call on a scalar)."""
    if J.shape[0] == J.shape[1]:
        return float(np.linalg.det(J))
    return math.sqrt(max(float(np.linalg.det(J @ J.T)), 0.0))


def constraint_residual(robot: Robot, terms: Terms) -> float:
    """|A(q) q̇|, its largest entry (the record ``residual``; 0 with no constraint), compiled
    (wmm.dynamics.multiplier_kernel), A read where the robot keeps it (no copy: the step's λ
    reads it too)."""
    if robot.n_constraints == 0:
        return 0.0
    return float(multiplier_kernel().residual_value(robot.constraint_and_input(terms.q)[0],
                                                    terms.qdot))


class _StandardRow:
    """The readable loop's standard records of a row, in their order: X, τ, V, detJ, residual,
    wheel_speed, then λ (``lam``) where the run records it by wmm.dynamics.kkt.lateral_force
    (``with_lam``), at offsets fixed by the first row (X: 4, τ, V, detJ, residual: one each,
    the wheel speeds, λ: one for m = 1, else m). On an axle (wmm.model.base.AxleGeometry) all
    but V and detJ come from one compiled call on the robot's A, B and the Terms
    (wmm.simulation.row_kernel: their numbers), else each from its function."""

    def __init__(self, loop: ClosedLoop, with_lam: bool):
        robot = loop.robot
        self.robot, self.with_lam = robot, with_lam
        self.lyapunov = loop.controller.lyapunov
        self._offsets = (0, 0, 0)
        """Where τ ends, the wheel speeds end and the row's standard records end."""
        self._axle_row: Callable[..., int] | None = None
        if type(robot.axle) is AxleGeometry:
            from wmm.dynamics.multiplier_kernel import DPOSV
            from wmm.simulation.row_kernel import axle_row

            self._axle_row, self._dposv = axle_row, DPOSV
            self._axle = (float(robot.axle.wheel_radius), float(robot.axle.half_track))

    def lay_out(self, terms: Terms, tau: np.ndarray) -> list[tuple[str, tuple[int, ...]]]:
        """(name, shape) of each record, in row order, at the first row; sets the offsets."""
        robot = self.robot
        wheels = np.shape(robot.wheel_speeds(terms.q, terms.v))
        m = robot.n_constraints
        layout = [("X", np.shape(terms.X)), ("tau", np.shape(tau)), ("V", ()), ("detJ", ()),
                  ("residual", ()), ("wheel_speed", wheels)]
        if self.with_lam:
            layout.append(("lam", () if m == 1 else (m,)))
        tau_end = len(terms.X) + len(tau)
        wheels_end = tau_end + 3 + math.prod(wheels)
        self._offsets = (tau_end, wheels_end, wheels_end + (m if self.with_lam else 0))
        return layout

    @property
    def width(self) -> int:
        """The standard records' numbers in a row (laid out)."""
        return self._offsets[2]

    def fill(self, row: np.ndarray, terms: Terms, tau: np.ndarray) -> None:
        """The standard records at this state into row[:width] (laid out); LinAlgError where λ
        has no solution (kkt.multiplier's)."""
        robot, (tau_end, wheels_end, end) = self.robot, self._offsets
        row[tau_end] = self.lyapunov(terms)
        row[tau_end + 1] = task_jacobian_measure(terms.J)
        if self._axle_row is not None:
            info = self._axle_row(row, tau_end, self.with_lam, terms.X,
                                  np.asarray(tau, dtype=float),
                                  *robot.constraint_and_input(terms.q), terms.qdot, terms.v,
                                  *self._axle, self._dposv, terms.S, terms.M, terms.h,
                                  terms.reduced_mass, terms.reduced_bias, robot.reduced_input)
            if info != 0:
                raise np.linalg.LinAlgError(f"matrix not positive definite (dposv info={info})")
            return
        x_end = len(terms.X)
        row[:x_end] = terms.X
        row[x_end:tau_end] = tau
        row[tau_end + 2] = constraint_residual(robot, terms)
        row[tau_end + 3:wheels_end] = robot.wheel_speeds(terms.q, terms.v)
        if self.with_lam:
            row[wheels_end:end] = multiplier(robot, terms, tau)


class ClosedLoop:
    """The closed-loop right-hand side y ↦ ẏ, counting its evaluations: the readable path,
    for any controller (the compiled one, wmm.simulation.compiled, is tested against it).
    A controller with a ``state_derivative(robot, terms)`` (the limit QP's,
    wmm.control.limits.LimitedController) gives ẏ itself, else it is
    wmm.dynamics.reduced.state_derivative under its torque."""

    path = "readable"

    def __init__(self, robot: Robot, controller: Controller):
        self.robot, self.controller = robot, controller
        self.evaluations = 0
        self._derivative: Callable[[Robot, Terms], np.ndarray] | None = getattr(
            controller, "state_derivative", None)
        self._nq = robot.nq
        self._last: tuple[float, bytes, Terms] | None = None

    def state_terms(self, t: float, y: np.ndarray) -> Terms:
        """Pinocchio's terms at the state y = [q, v] at time t; the same object when asked
        again at the same (t, y) (a step's end state: its records, then the next step's first
        stage). Terms are never written to; a controller that keeps state between steps must
        not take the same object for the same answer after ``after_step``."""
        last, key = self._last, y.tobytes()
        if last is not None and last[0] == t and last[1] == key:
            return last[2]
        terms = self.robot.terms(y[: self._nq], y[self._nq:])
        terms.t = t
        self._last = (t, key, terms)
        return terms

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        self.evaluations += 1
        terms = self.state_terms(t, y)
        derivative = self._derivative
        if derivative is not None:
            return derivative(self.robot, terms)
        return state_derivative(self.robot, terms, self.controller.torque(self.robot, terms))


@dataclass
class SimulationResult:
    """The sampled trajectory and how the run ended."""

    arrays: dict[str, np.ndarray]
    status: str
    """'completed', 'diverged', 'tipped' (SimulationOptions.stop_on_tip), 'interrupted' or
    'terminated' (STOPS)."""
    message: str
    rhs_evaluations: int
    wall_time: float
    options: SimulationOptions = field(default_factory=SimulationOptions)
    path: str = "readable"
    """Which closed loop ran: 'compiled' (wmm.simulation.compiled: the APF law with its
    options, obstacle repulsion) or 'readable' (ClosedLoop: any other controller)."""
    cpu_time: float = 0.0
    """CPU seconds of the process spent in simulate() (integration and records)."""
    extremes: dict[str, np.ndarray] = field(default_factory=dict)
    """Per record, rows [minimum, maximum] over every integrator step and every sample (the
    module docstring); the same names and trailing shapes as ``arrays``."""
    steps: int = 0
    """Integrator steps taken."""

    def __repr__(self) -> str:
        t = self.arrays.get("t", np.zeros(0))
        span = f"t = {t[0]:g} to {t[-1]:g} s" if len(t) else "no samples"
        return (f"SimulationResult(status={self.status!r}, {len(t)} samples, {span}, "
                f"{self.rhs_evaluations} RHS evaluations ({self.path}), "
                f"{self.wall_time:.2f} s wall, "
                f"records: {', '.join(self.arrays)})")


class _Recorder:
    """Evaluates the records at sample times; each sample is recorded whole (an interrupt never
    leaves the arrays of different lengths).

    t and y = [q, v] go into arrays grown as needed. On the compiled loop one kernel call per
    sample gives the standard records and λ, as one row of a table (CompiledLoop.record); only
    other recorders (a controller's ``clearance``, the caller's) get the readable Terms. On the
    readable loop the standard records (X, τ, V, detJ, residual, wheel_speed, and λ: _StandardRow)
    head each row of ``records``, the other Recorders' values after them, laid out by the first
    sample (``layout``)."""

    def __init__(self, loop: ClosedLoop | CompiledLoop, extra: Mapping[str, Recorder],
                 on_sample: Callable[[float, np.ndarray], None] | None):
        self.loop, self.on_sample = loop, on_sample
        self.extra = dict(extra)
        self.fast = cast("CompiledLoop", loop) if loop.path == "compiled" else None
        self.readable = cast(ClosedLoop, loop)
        standard_lam = self.extra.get("lam") is lateral_force and (
            self.fast is not None or next(iter(self.extra)) == "lam")
        if standard_lam:  # λ made with the standard records (the compiled loop's kernel's)
            del self.extra["lam"]
        self.standard = None if self.fast else _StandardRow(self.readable, standard_lam)
        """The readable loop's standard records (λ with them where kkt.lateral_force records
        it as the first of ``extra``: its place in the row)."""
        self.count = 0
        self.n_reduced = loop.robot.n_reduced
        size = loop.robot.nq + self.n_reduced
        self.t, self.y = np.zeros(0), np.zeros((0, size))
        self.table = np.zeros((0, self.fast.record_width if self.fast else 0))
        self.records = np.zeros((0, 0))
        """The records' rows (``layout``)."""
        self.layout: list[tuple[str, tuple[int, ...]]] = []
        """(name, shape) of each record of ``records``' rows, in row order."""
        self._slots: list[tuple[Recorder, int, int, bool]] | None = None
        """Each extra Recorder, where its values go in a row: [start, stop), stop −1 a scalar, and
        whether they are raveled first (more than one axis) (None: not laid out yet)."""
        self._row = np.zeros(0)
        """flat_row's row (t, y, the records)."""

    def _reserve(self, n: int) -> None:
        """Room for n more samples (capacity doubled as needed)."""
        needed = self.count + n
        if needed <= len(self.t):
            return
        capacity = max(needed, 2 * len(self.t))
        for name in ("t", "y", "table", "records"):
            old = getattr(self, name)
            grown = np.empty((capacity, *old.shape[1:]))
            grown[:self.count] = old[:self.count]
            setattr(self, name, grown)

    def record(self, times: np.ndarray, states: np.ndarray) -> None:
        """Record the samples y = states[j] at times[j] (none: nothing to do, as most RK4
        steps end between samples)."""
        loop, start, n = self.loop, self.count, len(times)
        if n == 0:
            return
        self._reserve(n)
        self.t[start:start + n], self.y[start:start + n] = times, states
        if self.fast:
            self.fast.record(times, self.y, self.table, start)
            if not (self.extra or self.on_sample):
                self.count += n
                return
        for j, t in enumerate(times.tolist()):
            y = self.y[start + j]
            if not self.fast:
                terms = self.readable.state_terms(t, y)
                self._write(terms, self.readable.controller.torque(loop.robot, terms), t,
                            start + j)
            elif self.extra:
                tau = self.table[start + j, 4:4 + self.n_reduced].copy()
                self._write(self.fast.state_terms(t, y), tau, t, start + j)
            self.count += 1
            if self.on_sample:
                self.on_sample(t, y[:loop.robot.nq])

    def _write(self, terms: Terms, tau: np.ndarray, t: float, sample: int) -> None:
        """The records' values at this state into records[sample]; the first sample's lay the
        row out."""
        if self._slots is not None:
            self._fill(self.records[sample], terms, tau, t)
            return
        standard = self.standard
        if standard is not None:
            self.layout = standard.lay_out(terms, tau)
            head = np.empty(standard.width)
            standard.fill(head, terms, tau)
        else:
            head = np.zeros(0)
        robot = self.loop.robot
        values = [np.asarray(record(robot, terms, tau, t), dtype=float)
                  for record in self.extra.values()]
        self._lay_out(len(head), values)
        self.records[sample] = np.concatenate([head, *(value.ravel() for value in values)])

    def _lay_out(self, start: int, values: list[np.ndarray]) -> None:
        """The extra records' ``layout`` and slots from the first sample's values, after the
        standard ones' ``start`` numbers; ``records`` as wide."""
        self._slots = []
        for (name, record), value in zip(self.extra.items(), values, strict=True):
            self.layout.append((name, value.shape))
            self._slots.append((record, start, start + value.size if value.shape else -1,
                                value.ndim > 1))
            start += value.size
        self.records = np.empty((len(self.t), start))

    def _fill(self, row: np.ndarray, terms: Terms, tau: np.ndarray, t: float) -> None:
        """The records' values at this state into ``row``, laid out."""
        if self.standard is not None:
            self.standard.fill(row, terms, tau)
        robot = self.loop.robot
        for record, start, stop, ravel in cast(list[tuple[Recorder, int, int, bool]],
                                               self._slots):
            if stop < 0:
                row[start] = record(robot, terms, tau, t)
            elif ravel:
                row[start:stop] = np.ravel(record(robot, terms, tau, t))
            else:
                row[start:stop] = record(robot, terms, tau, t)

    def flat_row(self, t: float, y: np.ndarray) -> np.ndarray:
        """The row ``flat`` would hold for the state y at t, recorded on the readable loop
        without the buffers (the same array each call, overwritten by the next)."""
        loop = self.readable
        terms = loop.state_terms(t, y)
        tau = loop.controller.torque(loop.robot, terms)
        size = 1 + len(y)
        if self._slots is None:
            self._reserve(1)
            self._write(terms, tau, t, self.count)
            self._row = np.concatenate((np.zeros(size), self.records[self.count]))
        else:
            self._fill(self._row[size:], terms, tau, t)
        row = self._row
        row[0], row[1:size] = t, y
        return row

    def torque(self, sample: int) -> np.ndarray:
        """τ recorded at a sample (the compiled loop's table, or the readable ``tau`` record)."""
        if self.fast:
            return self.table[sample, 4:4 + self.n_reduced]
        return self.records[sample, self._tau_columns]

    @cached_property
    def _tau_columns(self) -> slice:
        """Where the readable ``tau`` record lies in ``records``' rows (laid out by then)."""
        start = 0
        for name, shape in self.layout:
            if name == "tau":
                return slice(start, start + math.prod(shape))
            start += math.prod(shape)
        raise KeyError("tau")

    @property
    def floats(self) -> int:
        """Numbers per sample."""
        return 1 + self.y.shape[1] + self.table.shape[1] + self.records.shape[1]

    @property
    def last_time(self) -> float:
        return float(self.t[self.count - 1]) if self.count else 0.0

    def flat(self) -> np.ndarray:
        """The samples so far, one row each: t, y, the compiled loop's table, the records."""
        n = self.count
        return np.hstack((self.t[:n, None], self.y[:n], self.table[:n], self.records[:n]))

    def split(self, flat: np.ndarray) -> dict[str, np.ndarray]:
        """Rows laid out as ``flat``'s, as the named records (copies)."""
        n, nq, size = len(flat), self.loop.robot.nq, self.y.shape[1]
        out = {"t": flat[:, 0].copy(), "q": flat[:, 1:1 + nq].copy(),
               "v": flat[:, 1 + nq:1 + size].copy()}
        start = 1 + size
        if self.fast:
            width = self.table.shape[1]
            out.update({name: values.copy() for name, values in
                        self.fast.split(flat[:, start:start + width]).items()})
            start += width
        for name, shape in self.layout:
            size = math.prod(shape)
            out[name] = flat[:, start:start + size].reshape(n, *shape).copy()
            start += size
        return out

    def arrays(self) -> dict[str, np.ndarray]:
        return self.split(self.flat())


class _StepExtremes:
    """Every step's end state recorded by a second _Recorder (the same records as the
    samples), folded into per-record minima and maxima. On the compiled loop in chunks (its
    controller is a function of the state); on the readable loop at once, in time order, as the
    controller may keep state (a warm start, an MPC's schedule, a hand-over)."""

    CHUNK = 256

    def __init__(self, loop: ClosedLoop | CompiledLoop, extra: Mapping[str, Recorder]):
        self.chunk = self.CHUNK if loop.path == "compiled" else 1
        self.scratch = _Recorder(loop, extra, None)
        self.times: list[float] = []
        self.states: list[np.ndarray] = []
        self.low: dict[str, np.ndarray] = {}
        self.high: dict[str, np.ndarray] = {}
        self.flat_low: np.ndarray | None = None
        self.flat_high: np.ndarray | None = None
        """The steps' extremes so far, laid out as the scratch recorder's ``flat`` rows."""
        if self.chunk == 1:
            from wmm.simulation.step_arithmetic import fold_extremes

            self.fold_row = fold_extremes
            """A row folded into flat_low and flat_high in place (np.minimum, np.maximum)."""

    def add(self, t: float, y: np.ndarray) -> None:
        if self.chunk == 1:  # the readable loop: this step's row, folded at once
            row = self.scratch.flat_row(t, y)
            if self.flat_low is None or self.flat_high is None:
                self._fold_flat(row, row)
            else:
                self.fold_row(self.flat_low, self.flat_high, row)
            return
        self.times.append(t)
        self.states.append(np.array(y))
        if len(self.times) >= self.chunk:
            self.flush()

    def fold(self, arrays: Mapping[str, np.ndarray]) -> None:
        """Fold these recorded arrays (rows: samples or steps) into the extremes."""
        for name, values in arrays.items():
            if len(values) == 0:
                continue
            low, high = values.min(axis=0), values.max(axis=0)
            self.low[name] = np.minimum(self.low.get(name, low), low)
            self.high[name] = np.maximum(self.high.get(name, high), high)

    def flush(self) -> None:
        if not self.times:
            return
        scratch = self.scratch
        scratch.count = 0
        scratch.record(np.array(self.times), np.array(self.states))
        flat = scratch.flat()
        self._fold_flat(flat.min(axis=0), flat.max(axis=0))
        self.times.clear()
        self.states.clear()

    def _fold_flat(self, low: np.ndarray, high: np.ndarray) -> None:
        if self.flat_low is None or self.flat_high is None:
            self.flat_low, self.flat_high = low.copy(), high.copy()
        else:
            np.minimum(self.flat_low, low, out=self.flat_low)
            np.maximum(self.flat_high, high, out=self.flat_high)

    def result(self) -> dict[str, np.ndarray]:
        if self.flat_low is not None and self.flat_high is not None:
            self.fold(self.scratch.split(np.stack((self.flat_low, self.flat_high))))
            self.flat_low = self.flat_high = None
        return {name: np.stack((self.low[name], self.high[name])) for name in self.low}


def _state_problem(y: np.ndarray, bound: float) -> str:
    """Why a state outside the divergence bound stops the run (wmm.simulation.step_arithmetic's
    ``within_bound`` is False: some |y_i| > bound, or a NaN)."""
    if not np.all(np.isfinite(y)):
        return "the state became NaN or infinite"
    return f"the state diverged (|y| > {bound:g})"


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
    recorder.record(np.zeros(1), y0[None])
    check_memory(options.sample_count, recorder.floats)
    if options.method != "rk4":
        rho = spectral_radius(lambda y: loop(0.0, y), y0)
        check_adaptive_evaluations(options.method, options.t_final, rho)


def simulate(robot: Robot, controller: Controller, q0: np.ndarray, v0: np.ndarray | None = None,
             options: SimulationOptions | None = None,
             progress: Callable[[float, float], None] | None = None,
             recorders: Mapping[str, Recorder] | None = None,
             on_sample: Callable[[float, np.ndarray], None] | None = None,
             stop: Callable[[], str | None] | None = None,
             compiled: bool = True) -> SimulationResult:
    """Integrate the closed loop from (q0, v0) over [0, t_final], sampled every sample_dt.

    ``progress(t, t_final)`` is called after each step, ``on_sample(t, q)`` after each sample
    (the live viewer streams with it). Besides the standard records, every run records ``lam``,
    the constraint forces λ of eq. (9) (wmm.dynamics.kkt), the controller's own records
    (``controller.recorders()``, e.g. ``clearance``) and any ``recorders`` given here.
    ``stop()`` is asked after each step: a status of STOPS ends the run there, with every
    sample so far (as does a tipped sample with ``options.stop_on_tip``, a robot with a support
    polygon only); the controller's optional ``after_step`` is told each step's end state
    before it is recorded, so that a step end's records (τ, V, the controller's) are those of
    the law the next step applies from there (its first stage evaluates that state again). A
    run whose samples would not fit in memory is refused (InputError) after the first sample,
    before any step (wmm.simulation.budget).

    The closed loop runs compiled (wmm.simulation.compiled) where the kernel knows the
    controller, else on the readable ClosedLoop, and DOP853 has its step arithmetic compiled
    (wmm.simulation.dop853); ``compiled=False`` runs the readable loop under scipy's DOP853.
    ``SimulationResult.path`` says which loop ran.
    """
    options = options or SimulationOptions()
    q0 = np.asarray(q0, dtype=float)
    v0 = np.zeros(robot.n_reduced) if v0 is None else np.asarray(v0, dtype=float)
    if q0.shape != (robot.nq,) or v0.shape != (robot.n_reduced,):
        raise InputError(f"start state must have {robot.nq} + {robot.n_reduced} values")
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(v0))):
        raise InputError("start state has NaN or infinite values")
    tip_margin = _tipping_test(robot) if options.stop_on_tip else None
    started, cpu_started = time.perf_counter(), time.process_time()
    loop: ClosedLoop | CompiledLoop | None = None
    if compiled:
        from wmm.simulation.compiled import compiled_loop

        loop = compiled_loop(robot, controller)
    if loop is None:
        loop = ClosedLoop(robot, controller)
    records = {"lam": lateral_force, **controller_recorders(controller), **(recorders or {})}
    recorder = _Recorder(loop, records, on_sample)
    extremes = _StepExtremes(loop, records)
    after_step = controller_after_step(controller)
    y0 = np.concatenate((q0, v0))
    status, message, tipped = "completed", "", ""
    steps_taken = 0
    try:
        recorder.record(np.zeros(1), y0[None])
        check_memory(options.sample_count, recorder.floats)
        samples = options.sample_times()
        message = f"reached t = {samples[-1]:g} s"
        tipped = _tipped(recorder, 0, tip_margin) if tip_margin else ""
        steps = (_rk4_steps(loop, y0, samples, options) if options.method == "rk4"
                 else _adaptive_steps(loop, y0, samples, options, compiled))
        from wmm.simulation.step_arithmetic import within_bound

        bound = options.divergence_bound
        for t, times, states, y in () if tipped else steps:
            if not within_bound(y, bound):
                problem = _state_problem(y, bound)
                status, message = "diverged", f"stopped at t = {t:.6g} s: {problem}"
                break
            steps_taken += 1
            if after_step is not None:
                after_step(robot, float(t), y[:robot.nq], y[robot.nq:])
            first = recorder.count
            recorder.record(times, states)
            if tip_margin and len(times):
                tipped = _tipped(recorder, first, tip_margin)
                if tipped:
                    break
            if not (len(times) and times[-1] == t):  # a step between samples
                extremes.add(t, y)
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
    if tipped and status == "completed":
        status, message = "tipped", tipped
    arrays = recorder.arrays()
    try:
        extremes.flush()
    except (KeyboardInterrupt, np.linalg.LinAlgError):
        pass  # the steps not yet folded are lost to the extremes, never the samples
    extremes.fold(arrays)
    return SimulationResult(arrays, status, message, loop.evaluations,
                            time.perf_counter() - started, options, loop.path,
                            time.process_time() - cpu_started, extremes.result(), steps_taken)


class _IntegratorFailure(RuntimeError):
    pass


def _tipping_test(robot: Robot) -> Callable[[Terms, np.ndarray], float]:
    """wmm.dynamics.contact.tipping_test, or an InputError for a robot without a support."""
    if robot.support is None:
        raise InputError("simulation.stop_on_tip needs a robot with a support polygon (its "
                         "ground contact); this robot has none")
    from wmm.dynamics.contact import tipping_test

    return tipping_test(robot)


def _tipped(recorder: _Recorder, first: int, margin: Callable[[Terms, np.ndarray], float]
            ) -> str:
    """Why the run ends if a sample from ``first`` on tipped ('' if none did)."""
    loop = recorder.loop
    for sample in range(first, recorder.count):
        t = float(recorder.t[sample])
        value = margin(loop.state_terms(t, recorder.y[sample]), recorder.torque(sample))
        if value < 0:
            return (f"stopped at t = {t:.6g} s: the zero-moment point left the support "
                    f"polygon (tip margin {value:.3g} m)")
    return ""


def _adaptive_steps(loop: ClosedLoop | CompiledLoop, y0: np.ndarray, samples: np.ndarray,
                    options: SimulationOptions, compiled: bool):
    """Yield (t, sample times, their states (rows), y) after each accepted adaptive step
    (DOP853: scipy's, its step arithmetic compiled unless ``compiled`` is False). scipy.integrate
    is imported here: an RK4 run (a sweep's worker, a planned run) does without it."""
    from scipy.integrate import DOP853, RK45, OdeSolver

    solver_type: type[OdeSolver] = RK45
    if options.method == "DOP853":
        solver_type = DOP853
        if compiled:
            from wmm.simulation.dop853 import CompiledDOP853

            solver_type = CompiledDOP853
    solver = solver_type(loop, 0.0, y0, samples[-1], rtol=options.rtol, atol=options.atol)
    next_sample = 1
    while solver.status == "running":
        message = solver.step()
        if solver.status == "failed":
            raise _IntegratorFailure(f"stopped at t = {solver.t:.6g} s: {message}")
        stop = int(np.searchsorted(samples, solver.t, side="right"))
        times = samples[next_sample:stop]
        states = solver.dense_output()(times).T if len(times) else np.zeros((0, len(y0)))
        next_sample = stop
        yield solver.t, times, states, solver.y


def _rk4_steps(loop: ClosedLoop | CompiledLoop, y0: np.ndarray, samples: np.ndarray,
               options: SimulationOptions):
    """Classical RK4 with step rk4_step; samples fall on steps (sample_dt a multiple of it).
    Yields after every step, with the sample when the step ends on one. A step ends at the time
    the next one starts from, computed as that one computes it (t + h may differ from it by an
    ulp): its end state is then evaluated at one (t, y), by the records and the next stage.
    The stage states and the step's combination are compiled (wmm.simulation.step_arithmetic),
    numpy's arithmetic bit for bit."""
    from wmm.simulation.step_arithmetic import rk4_combine, rk4_stage

    per_sample = round(options.sample_dt / options.rk4_step)
    h, y = options.rk4_step, y0.copy()
    half, sixth = h / 2, h / 6
    no_time, no_state = np.zeros(0), np.zeros((0, len(y0)))
    for index in range(1, len(samples)):
        for step in range(per_sample):
            t = samples[index - 1] + step * h
            k1 = loop(t, y)
            k2 = loop(t + half, rk4_stage(y, half, k1))
            k3 = loop(t + half, rk4_stage(y, half, k2))
            k4 = loop(t + h, rk4_stage(y, h, k3))
            y = rk4_combine(y, sixth, k1, k2, k3, k4)
            if step < per_sample - 1:
                yield samples[index - 1] + (step + 1) * h, no_time, no_state, y
        yield samples[index], samples[index:index + 1], y[None], y
