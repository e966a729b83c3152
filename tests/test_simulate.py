"""The simulator on the paper's scenario, its integrators, and how runs end.

Tolerances: V may rise between samples only by integration error, bounded here by 1e-9 J (V starts
at 8.40 J with K = I; DOP853 at rtol 1e-9); the constraint residual |A q̇| by 1e-13 m/s (it is
round-off: q̇ = S v satisfies A q̇ = 0 identically).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import wmm
from wmm.control.apf import APFController
from wmm.model.robot import Terms
from wmm.output.results import time_to_goal
from wmm.scenario.scenario import load_scenario
from wmm.simulation.simulate import SimulationOptions, simulate, task_jacobian_measure
from wmm.simulation.singularity import singularity_passages

ARRAYS = {"t", "q", "v", "X", "tau", "V", "detJ", "residual", "wheel_speed"}


def test_paper_run_reaches_the_goal(paper_run) -> None:
    a = paper_run.arrays
    assert paper_run.status == "completed" and ARRAYS <= set(a)
    goal = np.array([3.0, 3.463, 3.0, math.radians(30)])
    reached = time_to_goal(a["t"], a["X"], goal, 0.01)
    assert reached is not None and reached < 700
    assert np.linalg.norm(a["X"][-1, :3] - goal[:3]) < 0.01


def test_lyapunov_never_increases(paper_run) -> None:
    V = paper_run.arrays["V"]
    start_error = np.array([3 - 1, 3.463 - 0, 3 - 3.732, math.radians(30)])
    assert V[0] == pytest.approx(0.5 * start_error @ start_error, rel=1e-12)  # ½ eᵀKe, K = I
    assert np.diff(V).max() <= 1e-9
    assert V[-1] < 1e-3 * V[0]


def test_rolling_constraint_holds(paper_run) -> None:
    assert paper_run.arrays["residual"].max() < 1e-13


def test_wheel_speeds_command_the_base(robot: wmm.Robot, paper_run) -> None:
    a = paper_run.arrays
    r, b = robot.params["r"], robot.params["R"] / 2
    # forward speed and yaw rate back from the two wheel rates
    assert np.abs(r * a["wheel_speed"].mean(axis=1) - a["v"][:, 0]).max() < 1e-12
    assert np.abs(r * np.diff(a["wheel_speed"][:, ::-1], axis=1)[:, 0] / (2 * b)
                  - a["v"][:, 1]).max() < 1e-12


def test_singularity_is_crossed_and_theta1_is_path_dependent(robot: wmm.Robot, paper_run) -> None:
    """θ1 passes 90°, where det J = l2² cos²θ2 cos θ1 = 0, and ends far from the paper's 60°."""
    a = paper_run.arrays
    passages = singularity_passages(a["t"], a["detJ"], a["q"], 0.05)
    crossed = [p for p in passages if p.crossed]
    assert crossed
    for p in crossed:
        assert abs(abs(p.q_at_min[3]) - math.pi / 2) < 0.02
    assert np.any(np.sign(a["detJ"]) < 0)
    final_theta1 = math.degrees(a["q"][-1, 3])
    assert abs(final_theta1 - 60.0) > 10.0  # goal reached with another θ1: path dependence


def test_rk4_agrees_with_dop853(robot: wmm.Robot) -> None:
    scenario = load_scenario(None, robot)
    q0 = scenario.start_configuration(robot)
    short = replace(scenario.options, t_final=20.0, sample_dt=0.5)
    adaptive = simulate(robot, scenario.apf(), q0, options=short)
    fixed = simulate(robot, scenario.apf(), q0,
                     options=replace(short, method="rk4", rk4_step=0.01))
    assert adaptive.status == fixed.status == "completed"
    # RK4's global error ~ h⁴: at h = 0.01 s below 1e-7 on this smooth, slow motion
    assert np.abs(adaptive.arrays["q"] - fixed.arrays["q"]).max() < 1e-7


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "readable"])
def test_extremes_are_taken_over_every_step(robot: wmm.Robot, compiled: bool) -> None:
    """RK4 sampled every 25 steps: SimulationResult.extremes equal the minima and maxima of the
    same run sampled at every step (the same steps, so to 1e-12), and they exceed the sparse
    samples' peak torque (the samples miss the peak). Two records of the caller's, one with
    two axes and one a list, are laid out in the rows as they are returned (closed form of t)."""
    scenario = load_scenario(None, robot)
    q0 = scenario.start_configuration(robot)
    dense = replace(scenario.options, t_final=4.0, method="rk4", rk4_step=0.004,
                    sample_dt=0.004)
    recorders = {"grid": lambda robot, terms, tau, t: np.array([[t, 2 * t], [3 * t, -t]]),
                 "pair": lambda robot, terms, tau, t: [t, -t]}
    every = simulate(robot, scenario.apf(), q0, options=dense, compiled=compiled,
                     recorders=recorders)
    sparse = simulate(robot, scenario.apf(), q0, options=replace(dense, sample_dt=0.1),
                      compiled=compiled, recorders=recorders)
    assert sparse.steps == every.steps == 1000
    t = every.arrays["t"]
    grid = np.stack(([t, 2 * t], [3 * t, -t])).transpose(2, 0, 1)
    assert np.array_equal(every.arrays["grid"], grid)
    assert np.array_equal(every.arrays["pair"], np.stack((t, -t), axis=1))
    for name, values in every.arrays.items():
        truth = np.stack((values.min(axis=0), values.max(axis=0)))
        np.testing.assert_allclose(sparse.extremes[name], truth, atol=1e-12, rtol=0,
                                   err_msg=name)
    peak = np.abs(sparse.extremes["tau"]).max(axis=0)
    assert np.any(peak > np.abs(sparse.arrays["tau"]).max(axis=0) + 1e-6)


class _ExplodingController:
    """Wraps a controller; returns NaN torques (or raises Ctrl-C) after ``calls`` calls."""

    def __init__(self, inner, calls: int, failure: str):
        self.inner, self.calls, self.failure = inner, calls, failure

    def torque(self, robot, terms):
        tau = self.inner.torque(robot, terms)
        self.calls -= 1
        if self.calls < 0:
            if self.failure == "interrupt":
                raise KeyboardInterrupt
            return tau * np.nan
        return tau

    def lyapunov(self, terms):
        return self.inner.lyapunov(terms)

    def error(self, X):
        return self.inner.error(X)


@pytest.mark.parametrize(("failure", "status"), [("nan", "diverged"), ("interrupt", "interrupted")])
def test_a_failing_run_keeps_its_samples(robot: wmm.Robot, failure: str, status: str) -> None:
    scenario = load_scenario(None, robot)
    controller = _ExplodingController(scenario.apf(), 300, failure)
    result = simulate(robot, controller, scenario.start_configuration(robot),
                      options=SimulationOptions(t_final=50.0, sample_dt=0.1))
    assert result.status == status
    a = result.arrays
    assert 1 < len(a["t"]) < 501 and all(len(a[k]) == len(a["t"]) for k in ARRAYS)
    assert np.all(np.isfinite(a["q"]))


def test_bad_options_are_input_errors() -> None:
    with pytest.raises(wmm.InputError, match="unknown integration method 'euler'"):
        SimulationOptions(method="euler")
    with pytest.raises(wmm.InputError, match="rtol must be a positive number"):
        SimulationOptions(rtol=float("nan"))
    with pytest.raises(wmm.InputError, match="whole multiple"):
        SimulationOptions(method="rk4", sample_dt=0.05, rk4_step=0.03)


def test_an_empty_batch_records_nothing(robot: wmm.Robot) -> None:
    """A step ending between samples (no sample times) leaves the recorder as it was and asks
    the compiled loop for no records: the recorded rows are the same numbers, bit for bit."""
    from wmm.simulation.compiled import compiled_loop
    from wmm.simulation.simulate import _Recorder

    scenario = load_scenario(None, robot)
    loop = compiled_loop(robot, scenario.apf())
    assert loop is not None
    recorder = _Recorder(loop, {"clearance": lambda robot, terms, tau, t: terms.q[0]}, None)
    y0 = np.concatenate((scenario.start_configuration(robot), np.zeros(robot.n_reduced)))
    recorder.record(np.zeros(1), y0[None])
    before = recorder.flat().copy()
    calls = []
    loop.record = lambda *args: calls.append(args)  # type: ignore[method-assign]
    recorder.record(np.zeros(0), np.zeros((0, len(y0))))
    assert calls == [] and recorder.count == 1
    np.testing.assert_array_equal(recorder.flat(), before)


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "readable"])
def test_a_run_ends_at_its_first_tipped_sample(robot: wmm.Robot, compiled: bool) -> None:
    """With stop_on_tip the paper's scenario (whose APF tips the robot at t = 2 s) ends at the
    first sample the run's own contact arrays call tipped: the truth is the full run's margins,
    computed after it (record_contact), ≥ 0 before that sample and < 0 at it; the samples up to
    it are the full run's, bit for bit (RK4: one sample per step at most)."""
    from wmm.run import record_contact
    from wmm.world.outcome import outcome

    scenario = load_scenario(None, robot)
    options = SimulationOptions(t_final=3.0, method="rk4", rk4_step=0.01, sample_dt=0.05)
    q0 = scenario.start_configuration(robot)
    full = simulate(robot, scenario.apf(), q0, options=options, compiled=compiled)
    stopped = simulate(robot, scenario.apf(), q0, options=replace(options, stop_on_tip=True),
                       compiled=compiled)
    record_contact(robot, scenario, full)
    margins = full.arrays["tip_margin"]
    first = int(np.argmax(margins < 0))
    assert full.status == "completed" and 0 < first < len(margins) - 1
    assert margins[:first].min() >= 0
    a = stopped.arrays
    assert stopped.status == "tipped" and len(a["t"]) == first + 1
    assert stopped.message.startswith(f"stopped at t = {a['t'][-1]:.6g} s: the zero-moment")
    for name, values in a.items():
        np.testing.assert_array_equal(values, full.arrays[name][:first + 1], err_msg=name)
    record_contact(robot, scenario, stopped)
    assert outcome(stopped.status, stopped.arrays, scenario.goal_X, 0.01, False) == "tipped"


def test_stop_on_tip_is_checked(robot: wmm.Robot) -> None:
    with pytest.raises(wmm.InputError, match="stop_on_tip must be true or false, got 1"):
        SimulationOptions(stop_on_tip=1)  # type: ignore[arg-type]


def test_the_manipulability_is_numpys_square_root() -> None:
    """√max(det(J Jᵀ), 0) with math's sqrt: numpy's np.sqrt's number exactly (both IEEE
    correctly rounded), over random wide Jacobians and a rank-deficient one."""
    rng = np.random.default_rng(3)
    for J in [*rng.standard_normal((500, 6, 9)), np.zeros((6, 9))]:
        want = float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))
        assert task_jacobian_measure(J) == want


class _SteppedAPF:
    """The paper's APF law plus an offset that every step's ``after_step`` raises by 1 N m: a
    controller with a discrete state (as a tracking law's held clock)."""

    def __init__(self, law: APFController) -> None:
        self.law, self.offset = law, 0.0

    def torque(self, robot: wmm.Robot, terms: Terms) -> np.ndarray:
        return self.law.torque(robot, terms) + self.offset

    def lyapunov(self, terms: Terms) -> float:
        return self.law.lyapunov(terms)

    def after_step(self, robot: wmm.Robot, t: float, q: np.ndarray, v: np.ndarray) -> None:
        self.offset += 1.0


def test_a_step_ends_record_is_the_law_the_next_step_applies(robot: wmm.Robot) -> None:
    """``after_step`` is told a step's end state before it is recorded: the torque recorded at
    a step's end (every sample here, sample_dt = rk4_step) is the one the next step's first
    stage applies there — the law after its change — bit for bit."""
    scenario = load_scenario(None, robot)
    controller = _SteppedAPF(scenario.apf())
    options = SimulationOptions(t_final=0.05, sample_dt=0.01, method="rk4", rk4_step=0.01)
    result = simulate(robot, controller, scenario.start_configuration(robot), options=options)
    a = result.arrays
    assert len(a["t"]) == 6 and controller.offset == 5.0
    for k in range(6):
        terms = robot.terms(a["q"][k], a["v"][k])
        terms.t = a["t"][k]
        assert np.array_equal(a["tau"][k], controller.law.torque(robot, terms) + float(k))
