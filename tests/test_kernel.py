"""The compiled closed loop (wmm.simulation.compiled, wmm.simulation.kernel) against the
readable one (wmm.simulation.simulate.ClosedLoop, the controllers, wmm.dynamics).

Truth: the readable formulation, which the other test files check against the paper, finite
differences and closed forms. Tolerances: 1e-12 relative to the largest entry of the quantity
over the seeded states (both sides are exact formulas evaluated in double precision; measured
agreement 1e-13 to 4e-13), and 1e-9 on the paper run's final state (the issue's bound; measured
~5e-12).
"""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import wmm
from wmm.control.apf import APFController
from wmm.control.controller import controller_recorders
from wmm.control.limits import LimitedController
from wmm.control.obstacle_apf import ObstacleAPFController
from wmm.dynamics.kkt import lateral_force
from wmm.files.data import robots_dir
from wmm.model.params import load_parameters
from wmm.model.robot import paper_base
from wmm.model.urdfgen import Wheels, paper_urdf_string
from wmm.scenario.scenario import load_scenario, parse_scenario
from wmm.simulation.compiled import CompiledLoop, compiled_loop
from wmm.simulation.simulate import ClosedLoop, simulate, task_jacobian_measure

REL = 1e-12
TIAGO_SCENARIO = robots_dir() / "scenarios" / "tiago_reach.toml"


@pytest.fixture(scope="module")
def robots(tmp_path_factory, robot: wmm.Robot) -> dict[str, wmm.Robot]:
    """Both robots, with massless wheels and with their wheels as joints."""
    params = load_parameters().values()
    path = Path(tmp_path_factory.mktemp("kernel")) / "paper_jointed.urdf"
    path.write_text(paper_urdf_string(wheels=Wheels(2.0, (0.012, 0.0225, 0.011), jointed=True)))
    base = replace(paper_base(params), wheel_joints=("right_wheel_joint", "left_wheel_joint"))
    return {"paper": robot, "paper_wheels": wmm.Robot.from_urdf(path, base, "ee", params),
            "tiago": wmm.Robot.from_config("tiago"),
            "tiago_wheels": wmm.Robot.from_config("tiago_wheels")}


def _apf(robot: wmm.Robot, option: str) -> APFController:
    """The robot's scenario law, with one of the APF options switched on."""
    scenario = (load_scenario(None, robot) if robot.nq - len(robot.wheel_indices) == 5
                else load_scenario(TIAGO_SCENARIO, robot))
    law = scenario.apf()
    rng = np.random.default_rng(5)
    n_arm = robot.n_reduced - 2
    if option == "damping":
        square = rng.normal(size=(robot.n_reduced, robot.n_reduced))
        law = APFController.create(law.goal, law.K, law.KD, joint_damping=square @ square.T)
    elif option == "posture":
        law = APFController.create(law.goal, law.K, law.KD,
                                   posture_gain=rng.uniform(0.5, 2.0, n_arm),
                                   posture_reference=rng.uniform(-1.0, 1.0, n_arm),
                                   posture_joints=robot.arm_indices)
    return law


def _obstacle_controller(robot: wmm.Robot, method: str) -> ObstacleAPFController:
    """The paper robot near a wall and a ball, within the influence distance at the states."""
    raw = {"goal": {"X": [6.0, 0.0, 3.0, 0.0]},
           "start": {"X": [1.0, 0.0, 3.732, 0.0], "fixed": {"theta1": 0.0}},
           "planner": {"method": method, "eta": 1.0, "rho0": 3.0, "vortex": 0.7},
           "obstacles": [{"shape": "box", "size": [0.3, 3.0, 4.5], "position": [3.0, 0.0, 2.0]},
                         {"shape": "sphere", "size": 0.4, "position": [-2.6, 0.5, 1.0]}]}
    scenario = parse_scenario(copy.deepcopy(raw), robot, "test")
    return ObstacleAPFController.create(robot, scenario.world, scenario.planner, scenario.apf())


def _states(robot: wmm.Robot, n: int = 20, spread: float = 1.0) -> list[np.ndarray]:
    rng = np.random.default_rng(11)
    out = []
    for _ in range(n):
        q = robot.random_configuration(rng)
        q[:2] *= spread
        out.append(np.concatenate((q, rng.normal(size=robot.n_reduced))))
    return out


def _readable_records(loop: ClosedLoop, t: float, y: np.ndarray) -> dict[str, np.ndarray]:
    robot, controller = loop.robot, loop.controller
    terms = loop.state_terms(t, y)
    tau = controller.torque(robot, terms)
    return {"X": terms.X, "tau": tau, "V": np.array(controller.lyapunov(terms)),
            "detJ": np.array(task_jacobian_measure(terms.J)),
            "residual": np.array(np.abs(robot.constraint_matrix(terms.q) @ terms.qdot).max()),
            "wheel_speed": robot.wheel_speeds(terms.q, terms.v),
            "lam": np.array(lateral_force(robot, terms, tau, t))}


def _compare(robot: wmm.Robot, controller, states: list[np.ndarray]) -> None:
    fast = compiled_loop(robot, controller)
    assert isinstance(fast, CompiledLoop)
    slow = ClosedLoop(robot, controller)
    rates = np.array([fast(0.5, y) for y in states])
    truth = np.array([slow(0.5, y) for y in states])
    assert np.abs(rates - truth).max() <= REL * np.abs(truth).max()
    table = np.zeros((len(states), fast.record_width))
    fast.record(np.full(len(states), 0.5), np.array(states), table, 0)
    records = fast.split(table)
    expected = [_readable_records(slow, 0.5, y) for y in states]
    for name, values in records.items():
        reference = np.array([e[name] for e in expected]).reshape(values.shape)
        if name == "residual":  # round-off of an identity (A S = 0): both at 1e-16 m/s
            assert values.max() < 1e-13 and reference.max() < 1e-13
        else:
            assert np.abs(values - reference).max() <= REL * np.abs(reference).max(), name
    assert fast.evaluations == len(states)


@pytest.mark.parametrize("name", ["paper", "paper_wheels", "tiago", "tiago_wheels"])
@pytest.mark.parametrize("option", ["plain", "damping", "posture"])
def test_kernel_equals_the_readable_loop(robots: dict[str, wmm.Robot], name: str,
                                         option: str) -> None:
    robot = robots[name]
    _compare(robot, _apf(robot, option), _states(robot))


@pytest.mark.parametrize("method", ["apf", "vortex"])
def test_kernel_with_obstacle_repulsion(robot: wmm.Robot, method: str) -> None:
    controller = _obstacle_controller(robot, method)
    states = _states(robot, spread=0.3)
    assert all(controller.proximities(ClosedLoop(robot, controller).state_terms(0.5, y))
               for y in states)  # every state feels the obstacles
    _compare(robot, controller, states)


def test_paper_run_is_the_same_on_both_paths(robot: wmm.Robot, paper_run) -> None:
    scenario = load_scenario(None, robot)
    readable = simulate(robot, scenario.apf(), scenario.start_configuration(robot),
                        options=scenario.options, compiled=False)
    assert paper_run.path == "compiled" and readable.path == "readable"
    # the compiled DOP853 took scipy's steps: the same number of evaluations
    assert paper_run.rhs_evaluations == readable.rhs_evaluations
    a, b = paper_run.arrays, readable.arrays
    assert a.keys() == b.keys() and len(a["t"]) == len(b["t"]) == 14001
    final = np.concatenate((a["q"][-1], a["v"][-1])) - np.concatenate((b["q"][-1], b["v"][-1]))
    assert np.abs(final).max() <= 1e-9
    for name in ("X", "tau", "V", "lam", "wheel_speed", "detJ"):
        assert np.abs(a[name] - b[name]).max() <= 1e-9 * max(1.0, np.abs(b[name]).max()), name


def test_other_controllers_run_on_the_readable_path(robot: wmm.Robot) -> None:
    scenario = parse_scenario({"limits": {}}, robot)
    options = replace(scenario.options, t_final=2.0, sample_dt=0.5)
    limited = LimitedController(scenario.apf(), robot, scenario.limits)
    assert compiled_loop(robot, limited) is None
    result = simulate(robot, limited, scenario.start_configuration(robot), options=options)
    assert result.path == "readable" and "qp_slack" in result.arrays
    assert "readable" in repr(result)


def test_an_apf_option_the_kernel_lacks_runs_readable(robot: wmm.Robot, monkeypatch) -> None:
    """A law option outside KERNEL_OPTIONS (here: damping, taken out) falls back when set."""
    import wmm.simulation.compiled as compiled

    damped = _apf(robot, "damping")
    assert compiled_loop(robot, damped) is not None
    monkeypatch.setattr(compiled, "KERNEL_OPTIONS", compiled.KERNEL_OPTIONS - {"joint_damping"})
    assert compiled_loop(robot, damped) is None
    assert compiled_loop(robot, _apf(robot, "plain")) is not None  # unset: still compiled
    options = replace(load_scenario(None, robot).options, t_final=1.0, sample_dt=0.5)
    run = simulate(robot, damped, load_scenario(None, robot).start_configuration(robot),
                   options=options)
    assert run.path == "readable"


def test_the_compiled_loops_terms_are_robot_terms(robot: wmm.Robot) -> None:
    """CompiledLoop.state_terms at 5 random states: t, q, v as given, and every computed field
    (S, q̇, M, h, G, X, J, Sᵀ M S) bit for bit Robot.terms' at (q, v), whichever is read first;
    an unknown attribute is an AttributeError."""
    loop = compiled_loop(robot, _apf(robot, "none"))
    assert loop is not None
    computed = ("S", "qdot", "M", "h", "G", "X", "J", "reduced_mass")
    for i, y in enumerate(_states(robot, 5)):
        terms = loop.state_terms(0.25 * i, y)
        expected = robot.terms(y[:robot.nq], y[robot.nq:])
        assert terms.t == 0.25 * i
        np.testing.assert_array_equal(terms.q, y[:robot.nq])
        np.testing.assert_array_equal(terms.v, y[robot.nq:])
        for name in computed[i:] + computed[:i]:
            np.testing.assert_array_equal(getattr(terms, name), getattr(expected, name))
        with pytest.raises(AttributeError):
            _ = terms.speed  # type: ignore[attr-defined]


def test_extra_recorders_see_the_kernel_torque(robot: wmm.Robot) -> None:
    """Records other than the kernel's get the readable Terms and the sampled τ — at the
    samples, then at the integrator's steps between them (SimulationResult.extremes)."""
    scenario = load_scenario(None, robot)
    law = scenario.apf()
    seen = []
    options = replace(scenario.options, t_final=3.0, sample_dt=1.0)
    result = simulate(robot, law, scenario.start_configuration(robot), options=options,
                      recorders={"tau_again": lambda r, terms, tau, t: seen.append(t) or tau,
                                 "V_again": lambda r, terms, tau, t: law.lyapunov(terms)})
    a = result.arrays
    assert result.path == "compiled" and seen[:4] == [0.0, 1.0, 2.0, 3.0]
    steps = seen[4:]
    assert 0 < len(steps) <= result.steps and all(0.0 < t < 3.0 for t in steps)
    assert np.array_equal(a["tau_again"], a["tau"])
    assert np.abs(a["V_again"] - a["V"]).max() <= REL * a["V"].max()
    assert not controller_recorders(law)


def test_compiled_loop_checks_its_input(robot: wmm.Robot) -> None:
    loop = compiled_loop(robot, load_scenario(None, robot).apf())
    assert loop is not None
    y = _states(robot, 1)[0]
    assert np.array_equal(loop(0.0, list(y)), loop(0.0, y))
    strided = np.zeros(2 * len(y))
    strided[::2] = y
    assert np.array_equal(loop(0.0, strided[::2]), loop(0.0, y))
    with pytest.raises(ValueError, match="the state must have 9 values"):
        loop(0.0, y[:-1])
    states = np.array([y, y])
    with pytest.raises(ValueError, match="the table must be"):
        loop.record(np.zeros(1), states, np.zeros((2, 3)), 0)
    with pytest.raises(ValueError, match="the states must be"):
        loop.record(np.zeros(1), np.array([strided, strided])[:, ::2],
                    np.zeros((2, loop.record_width)), 0)
    with pytest.raises(IndexError, match="out of the 2 rows"):
        loop.record(np.zeros(1), states, np.zeros((2, loop.record_width)), 2)
