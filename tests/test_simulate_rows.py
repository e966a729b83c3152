"""The readable loop's recorded rows (wmm.simulation.simulate._Recorder: the standard records at
fixed offsets, on an axle from one compiled call, wmm.simulation.row_kernel) against the records
made one by one, bit for bit: X, τ, V (the controller's), detJ (task_jacobian_measure), residual
(constraint_residual), wheel_speed (Robot.wheel_speeds), λ (kkt.multiplier) and the other
recorders, on the paper's robot (m = 1), wheels as joints (TIAGo, m = 3), a skid steer and an
omnidirectional base (TIAGo Pro: m = 0, no axle, each record from its function)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pytest

import wmm
from wmm.control.controller import Recorder
from wmm.dynamics.kkt import lateral_force, multiplier
from wmm.dynamics.multiplier_kernel import DPOSV
from wmm.model.robot import Terms
from wmm.simulation.row_kernel import axle_row
from wmm.simulation.simulate import (
    ClosedLoop,
    _Recorder,
    constraint_residual,
    task_jacobian_measure,
)


@pytest.fixture(scope="module", params=["paper", "tiago_wheels", "skid_ur5", "tiago_pro"])
def robot(request) -> wmm.Robot:
    if request.param == "paper":
        return wmm.load_paper_robot()
    return wmm.Robot.from_config(request.param)


class _StateController:
    """Any controller: τ and V smooth functions of the state, not the paper's law."""

    def torque(self, robot: wmm.Robot, terms: Terms) -> np.ndarray:
        return 5.0 * np.sin(np.arange(robot.n_inputs) + terms.q.sum()) + terms.v.sum()

    def lyapunov(self, terms: Terms) -> float:
        return float(0.5 * terms.v @ terms.v + terms.q[0])

    def error(self, X: np.ndarray) -> np.ndarray:
        return -X


EXTRA: dict[str, Recorder] = {
    "lam": lateral_force,
    "grid": lambda robot, terms, tau, t: np.array([[t, terms.q[0]], [tau[0], -t]]),
    "height": lambda robot, terms, tau, t: float(terms.X[2]),
}


def _states(robot: wmm.Robot, n: int = 30) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(5)
    states = np.array([np.concatenate((robot.random_configuration(rng),
                                       3 * rng.normal(size=robot.n_reduced))) for _ in range(n)])
    return np.linspace(0.0, 2.9, n), states


def _one_by_one(robot: wmm.Robot, controller: _StateController, terms: Terms,
                extra: Mapping[str, Recorder]) -> np.ndarray:
    """A row as the records make it, each by its own function, in the row's order."""
    tau = controller.torque(robot, terms)
    values = [terms.X, tau, controller.lyapunov(terms), task_jacobian_measure(terms.J),
              constraint_residual(robot, terms), robot.wheel_speeds(terms.q, terms.v),
              *(record(robot, terms, tau, terms.t) for record in extra.values())]
    return np.concatenate([np.ravel(value) for value in values])


@pytest.mark.parametrize("extra", [EXTRA, {"height": EXTRA["height"], "lam": lateral_force},
                                   {"lam": EXTRA["height"]}],
                         ids=["lam_first", "lam_later", "lam_replaced"])
def test_rows_are_the_records_one_by_one_bit_for_bit(robot: wmm.Robot,
                                                     extra: dict[str, Recorder]) -> None:
    """Samples (``record``) and step rows (``flat_row``) alike; λ wherever the caller puts it,
    and a caller's own ``lam``."""
    controller = _StateController()
    times, states = _states(robot)
    recorder = _Recorder(ClosedLoop(robot, controller), extra, None)
    recorder.record(times, states)
    steps = _Recorder(ClosedLoop(robot, controller), extra, None)
    lam = () if robot.n_constraints == 1 else (robot.n_constraints,)
    shapes = {"lam": lam if extra["lam"] is lateral_force else (), "grid": (2, 2), "height": ()}
    assert recorder.layout == [
        ("X", (4,)), ("tau", (robot.n_inputs,)), ("V", ()), ("detJ", ()), ("residual", ()),
        ("wheel_speed", robot.wheel_speeds(states[0, :robot.nq], states[0, robot.nq:]).shape),
        *((name, shapes[name]) for name in extra)]
    loop = ClosedLoop(robot, controller)
    for k, (t, y) in enumerate(zip(times.tolist(), states, strict=True)):
        expected = _one_by_one(robot, controller, loop.state_terms(t, y), extra)
        np.testing.assert_array_equal(recorder.records[k], expected)
        np.testing.assert_array_equal(steps.flat_row(t, y), np.concatenate(([t], y, expected)))
    arrays = recorder.arrays()
    np.testing.assert_array_equal(arrays["tau"], recorder.records[:, 4:4 + robot.n_inputs])
    if extra["lam"] is lateral_force:
        assert arrays["lam"].shape == (len(times), *lam)


def test_the_axle_row_without_lam_and_where_lam_has_no_solution() -> None:
    """Without λ the kernel leaves λ's places alone and returns 0; with Sᵀ M S not positive
    definite it returns dposv's info and leaves them too (the row's other records written)."""
    robot = wmm.load_paper_robot()
    rng = np.random.default_rng(9)
    terms = robot.terms(robot.random_configuration(rng), rng.normal(size=robot.n_reduced))
    tau = rng.normal(size=robot.n_inputs)
    A, B = robot.constraint_and_input(terms.q)
    tau_end = 4 + len(tau)
    axle = (robot.axle.wheel_radius, robot.axle.half_track)
    for with_lam, reduced_mass, info in ((False, terms.reduced_mass, 0),
                                         (True, -terms.reduced_mass, 1),
                                         (True, terms.reduced_mass, 0)):
        row = np.full(tau_end + 6, np.nan)
        got = axle_row(row, tau_end, with_lam, terms.X, tau, A, B, terms.qdot, terms.v, *axle,
                       DPOSV, terms.S, terms.M, terms.h, reduced_mass, terms.reduced_bias,
                       robot.reduced_input)
        assert got == info
        np.testing.assert_array_equal(row[:tau_end], np.concatenate((terms.X, tau)))
        assert np.isnan(row[tau_end:tau_end + 2]).all()  # V and det J: the caller's
        assert row[tau_end + 2] == constraint_residual(robot, terms)
        np.testing.assert_array_equal(row[tau_end + 3:tau_end + 5],
                                      robot.wheel_speeds(terms.q, terms.v))
        lam = multiplier(robot, terms, tau) if info == 0 and with_lam else np.nan
        np.testing.assert_array_equal(row[tau_end + 5], lam)
