"""Optimal control of the reach: the solve, its replays in wmm's simulator, MPC, wmm optimize.

Truth from outside the code under test: the goal and the torque bounds themselves (the paper's
§5 goal within 1 cm, |τ| ≤ τ̄ of wmm.scenario.limits), wmm's own simulator (DOP853 at
rtol 1e-12) replaying the torques, whose difference from the RK4 node step must fall as dt⁴
(each halving of dt divides it by 13 to 19, the theory's 16), and the CLI's exit code and
one-line errors. The paper's reach (20 s, 200 nodes) is solved once for the module (~30 s);
the other checks use a short reach (20 cm, 3 s) so that they stay quick.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import wmm
from wmm.cli import main
from wmm.dynamics.contact import CONTACT_ARRAYS
from wmm.optimal.mpc import MPCController
from wmm.optimal.open_loop import Optimized, ReplayController, optimize, replay_error
from wmm.optimal.problem import scenario_reach, solve
from wmm.output.results import CORE_ARRAYS
from wmm.run import output_files
from wmm.scenario.scenario import load_scenario, parse_scenario
from wmm.simulation.simulate import SimulationOptions, simulate

GOAL_TOLERANCE = 0.01
"""m: the issue's 1 cm."""
BOUND_TOLERANCE = 1e-9
"""N m: box-FDDP projects τ on the box, so only round-off may exceed it."""
SHORT = {"goal": {"X": [1.2, 0.1, 3.6, 5.0]}, "optimal_control": {"horizon": 3.0}}
"""20 cm from the paper's start, 5° of heading: solved in a few iterations."""
SHORT_TOML = """[goal]
X = [1.2, 0.1, 3.6, 5.0]
[optimal_control]
horizon = 3.0
"""


@pytest.fixture(scope="module")
def paper() -> wmm.Robot:
    return wmm.load_paper_robot()


@pytest.fixture(scope="module")
def paper_reach(paper: wmm.Robot) -> Optimized:
    return optimize(paper, load_scenario(None, paper))


def _position_error(robot: wmm.Robot, x: np.ndarray, goal: np.ndarray) -> float:
    return float(np.linalg.norm(robot.task(x[:robot.nq])[:3] - goal[:3]))


def test_the_paper_goal_is_reached_within_1_cm_at_the_horizon(paper: wmm.Robot,
                                                               paper_reach: Optimized) -> None:
    solution, goal = paper_reach.solution, load_scenario(None, paper).goal_X
    report = solution.report
    assert report["converged"] and report["feasible"] and report["horizon_s"] == 20.0
    assert solution.t[-1] == pytest.approx(20.0, abs=1e-12)
    assert _position_error(paper, solution.xs[-1], goal) < GOAL_TOLERANCE
    bound = np.array([2.0, 2.0, 3.0, 105.0])  # PAPER_LIMITS torque
    assert np.all(np.abs(solution.us) <= bound + BOUND_TOLERANCE)
    assert np.abs(solution.us).max(axis=0) == pytest.approx(bound, abs=1e-6)  # the box binds


def test_the_replay_with_the_solvers_gains_follows_the_optimized_path(
        paper: wmm.Robot, paper_reach: Optimized) -> None:
    goal = load_scenario(None, paper).goal_X
    replay, a = paper_reach.report["feedback_replay"], paper_reach.result.arrays
    assert paper_reach.result.status == "completed" and replay["compared"]
    assert replay["max_ee_position_error_m"] < 0.005  # measured 1.2 mm
    assert np.linalg.norm(a["X"][-1, :3] - goal[:3]) < GOAL_TOLERANCE
    assert np.all(np.abs(a["tau"]) <= np.array([2.0, 2.0, 3.0, 105.0]) + BOUND_TOLERANCE)
    # open loop, the inverted elbow (λ = +2.6 1/s) takes the replay off the path
    assert paper_reach.report["open_loop_replay"]["first_time_state_error_above_1mm_s"] < 20.0


def test_open_loop_replay_matches_the_node_step_to_fourth_order(paper: wmm.Robot) -> None:
    """The same piecewise-constant torques, the RK4 nodes at dt = 0.1, 0.05, 0.025 s against
    DOP853: the difference falls by ~16 per halving and is 1.4e-4 at 0.025 s."""
    scenario = parse_scenario(SHORT, paper)
    reach = scenario_reach(paper, scenario)
    solution = solve(reach)
    assert solution.report["converged"]
    errors = []
    for split in (1, 2, 4):
        dt = reach.options.dt / split
        finer = dataclasses.replace(reach, options=dataclasses.replace(reach.options, dt=dt))
        us = np.repeat(solution.us, split, axis=0)
        xs = np.array(finer.problem(reach.options.horizon).rollout(list(us)))
        replay = simulate(paper, ReplayController(us, dt, finer.terminal_cost()),
                          reach.x0[:paper.nq], reach.x0[paper.nq:],
                          options=SimulationOptions(t_final=reach.options.horizon, sample_dt=dt,
                                                    rtol=1e-12, atol=1e-14))
        error = replay_error(paper, replay.arrays, np.arange(len(xs)) * dt, xs)
        errors.append(max(error["max_q_error"], error["max_v_error"]))
    assert 13 < errors[0] / errors[1] < 19 and 13 < errors[1] / errors[2] < 19
    assert errors[2] < 2e-4


def test_mpc_reaches_the_goal_after_a_push(paper: wmm.Robot) -> None:
    raw = {**SHORT, "optimal_control": {"horizon": 3.0, "mpc_horizon": 1.0, "mpc_rate": 5.0,
                                        "mpc_iterations": 3}}
    scenario = parse_scenario(raw, paper)
    reach = scenario_reach(paper, scenario)
    mpc = MPCController(reach)
    before = simulate(paper, mpc, reach.x0[:paper.nq], reach.x0[paper.nq:],
                      options=SimulationOptions(t_final=2.0, method="rk4", sample_dt=0.1,
                                                rk4_step=0.05))
    v = before.arrays["v"][-1].copy()
    v[0] += 0.2  # a kick of 0.2 m/s forward
    mpc.time_offset = 2.0
    after = simulate(paper, mpc, before.arrays["q"][-1], v,
                     options=SimulationOptions(t_final=4.0, method="rk4", sample_dt=0.1,
                                               rk4_step=0.05))
    error = np.linalg.norm(after.arrays["X"][:, :3] - scenario.goal_X[:3], axis=1)
    assert error.max() > 0.03  # the push did take it off the goal
    assert error[-1] < GOAL_TOLERANCE
    assert np.all(np.abs(after.arrays["tau"]) <= reach.bound + BOUND_TOLERANCE)
    report = mpc.report(paper, after.arrays)["mpc"]
    assert report["solves"] == 2 * 5 + 4 * 5 + 1 and report["rate_hz"] == 5.0


def test_wmm_optimize_writes_the_files_of_wmm_simulate(tmp_path: Path) -> None:
    scenario, out = tmp_path / "short.toml", tmp_path / "out"
    scenario.write_text(SHORT_TOML)
    assert main(["optimize", str(scenario), "--out", str(out), "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(output_files())
    with np.load(out / "results.npz") as results:
        assert set(results.files) == {*CORE_ARRAYS, "lam", *CONTACT_ARRAYS}
        assert results["t"][-1] == pytest.approx(3.0, abs=1e-12)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["optimal_control"]["converged"] and summary["optimal_control"]["nodes"] == 30
    assert summary["feedback_replay"]["compared"] and summary["final_position_error_m"] < 0.01
    assert {"time_to_goal_s", "max_abs_tau", "singularity_passages", "open_loop_replay"
            } <= set(summary)


@pytest.mark.parametrize(("arguments", "section", "message"), [
    (["--horizon", "0"], "", "optimal_control.horizon must be a positive number"),
    (["--horizon", "-2"], "", "optimal_control.horizon must be a positive number"),
    (["--horizon", "1.05"], "", "is not a whole number of intervals dt = 0.1 s"),
    (["--horizon", "1e6"], "", "is 10000000 intervals of dt = 0.1 s; at most 10000"),
    (["--horizon", "nan"], "", "optimal_control.horizon must be a positive number"),
    ([], "[optimal_control]\ntorque_weight = 1.0\n", "unknown key optimal_control.torque_weight"),
    ([], "[optimal_control]\ntask = [1, 2]\n", "optimal_control.task must be one or 4 numbers"),
    ([], "[limits]\ntorque = [2.0, 2.0, 3.0, 10.0]\n",
     "the torque bounds are infeasible: holding the start against gravity needs |tau_theta2|"),
])
def test_bad_input_is_a_one_line_error(tmp_path: Path, capsys, arguments: list[str],
                                       section: str, message: str) -> None:
    scenario, out = tmp_path / "bad.toml", tmp_path / "out"
    scenario.write_text(section)
    assert main(["optimize", str(scenario), "--out", str(out), *arguments]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("wmm: error: ") and message in err
    assert not out.exists() or not any(out.iterdir())
