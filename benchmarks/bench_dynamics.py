"""Cost of the closed-loop dynamics, as ratios to one ``pin.aba`` call on the same model.

Prints ``name=value`` lines:

* ``aba_us``: one pin.aba call (the baseline, microseconds, timed in this run, in batches
  alternating with those of the RHS it is compared with), and ``aba_us_wheels`` on the model
  with the wheels as joints;
* ``rhs_us`` and ``rhs_over_aba``: one closed-loop right-hand side (APF controller + reduced
  dynamics) on the compiled path (wmm.simulation.compiled), massless wheels;
  ``readable_rhs_over_aba``: the same on the readable ClosedLoop;
* ``rhs_over_aba_<wheels>_<option>``: wheels ``massless`` or ``joints`` (the paper robot from
  wmm.model.urdfgen.Wheels, TIAGo from robots/tiago_wheels.toml), option ``plain``,
  ``damping`` (joint damping D), ``posture`` (posture spring) or, for the paper robot,
  ``obstacles`` (FIRAS repulsion from two obstacles within ρ0, the distances included:
  compiled, wmm.world.convex_distance); each call at a new state;
* ``run_cpu_s`` (paper robot): CPU seconds inside ``simulate()`` for the whole paper run
  (700 s, default sampling: integration and records, no file writing; best of 3), and
  ``record_us_per_sample``: one sample's records (the simulator's recorder on the run's
  sampled states);
* ``kernel_load_s``: seconds to import numba and load the compiled kernel from numba's cache
  (or, the first time on a machine, to compile and cache it);
* ``rhs_evals_to_1e-8`` and ``wall_s_to_1e-8``: the fewest RHS evaluations (and their wall
  time) with which DOP853 simulates the robot's scenario (the paper's §5; TIAGo:
  robots/scenarios/tiago_reach.toml) to a final-state error ≤ 1e-8 against a reference run at
  rtol = 1e-13; ``wall_over_aba_to_1e-8``: that wall time in aba calls.

Usage: python benchmarks/bench_dynamics.py [--robot paper|tiago]
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
import time
import timeit
from dataclasses import replace
from pathlib import Path

import numpy as np
from baseline import aba_call, paired

import wmm
from wmm.control.apf import APFController
from wmm.control.controller import Controller
from wmm.control.obstacle_apf import ObstacleAPFController
from wmm.dynamics.kkt import lateral_force
from wmm.files.data import robots_dir
from wmm.model.params import load_parameters
from wmm.model.robot import paper_base
from wmm.model.urdfgen import Wheels, paper_urdf_string
from wmm.scenario.scenario import Scenario, load_scenario, parse_scenario
from wmm.simulation.compiled import compiled_loop
from wmm.simulation.simulate import ClosedLoop, _Recorder, simulate


def best_of(stmt, number: int, repeat: int = 7) -> float:
    """Best time per call (seconds) over ``repeat`` batches of ``number`` calls."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def jointed_paper_robot(folder: Path) -> wmm.Robot:
    params = load_parameters().values()
    path = folder / "paper_wheels.urdf"
    path.write_text(paper_urdf_string(wheels=Wheels(2.0, (0.012, 0.0225, 0.011), jointed=True)))
    base = replace(paper_base(params), wheel_joints=("right_wheel_joint", "left_wheel_joint"))
    return wmm.Robot.from_urdf(path, base, "ee", params)


def options_of(robot: wmm.Robot, law: APFController) -> dict[str, Controller]:
    """The law as the scenario gives it, with joint damping, with a posture spring."""
    n, arm = robot.n_reduced, robot.arm_indices
    return {
        "plain": law,
        "damping": APFController.create(law.goal, law.K, law.KD, joint_damping=np.ones(n)),
        "posture": APFController.create(law.goal, law.K, law.KD, posture_gain=np.ones(n - 2),
                                        posture_reference=np.zeros(n - 2), posture_joints=arm),
    }


def obstacle_controller(robot: wmm.Robot) -> ObstacleAPFController:
    raw = {"planner": {"eta": 1.0, "rho0": 3.0},
           "obstacles": [{"shape": "box", "size": [0.3, 3.0, 4.5], "position": [3.0, 0.0, 2.0]},
                         {"shape": "sphere", "size": 0.4, "position": [-2.6, 0.5, 1.0]}]}
    scenario = parse_scenario(raw, robot, "bench")
    return ObstacleAPFController.create(robot, scenario.world, scenario.planner, scenario.apf())


def rhs_ratios(label: str, robot: wmm.Robot, law: APFController, obstacles: bool) -> None:
    rng = np.random.default_rng(0)
    aba_call_, y = aba_call(robot, rng)
    controllers = options_of(robot, law)
    if obstacles:
        controllers["obstacles"] = obstacle_controller(robot)
        y[:2] *= 0.3  # near the obstacles
    # each call at another state (the obstacle distances keep their last state's answers)
    states = itertools.cycle([y + 1e-7 * k for k in range(16)])
    for option, controller in controllers.items():
        loop = compiled_loop(robot, controller)
        assert loop is not None
        aba, rhs = paired(aba_call_, lambda loop=loop: loop(0.0, next(states)), 2000)
        if option == "plain":
            print(f"aba_us{'' if label == 'massless' else '_wheels'}={aba * 1e6:.3f}")
        if label == "massless" and option == "plain":
            readable = ClosedLoop(robot, controller)
            aba_r, slow = paired(aba_call_, lambda readable=readable: readable(0.0, y), 500)
            print(f"rhs_us={rhs * 1e6:.3f}")
            print(f"rhs_over_aba={rhs / aba:.2f}")
            print(f"readable_rhs_over_aba={slow / aba_r:.2f}")
        print(f"rhs_over_aba_{label}_{option}={rhs / aba:.2f}")


def run_costs(robot: wmm.Robot, scenario: Scenario) -> None:
    """CPU of the paper run inside simulate(), and the per-sample cost of its records."""
    q0 = scenario.start_configuration(robot)
    runs = [simulate(robot, scenario.apf(), q0, options=scenario.options) for _ in range(3)]
    best = min(runs, key=lambda run: run.cpu_time)
    print(f"run_cpu_s={best.cpu_time:.3f}")
    print(f"run_samples={len(best.arrays['t'])}")
    print(f"run_rhs_evaluations={best.rhs_evaluations}")
    states = np.hstack((best.arrays["q"], best.arrays["v"]))
    loop = compiled_loop(robot, scenario.apf())
    assert loop is not None

    def record_all() -> None:
        _Recorder(loop, {"lam": lateral_force}, None).record(best.arrays["t"], states)

    print(f"record_us_per_sample={best_of(record_all, 1, 3) / len(states) * 1e6:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", choices=("paper", "tiago"), default="paper")
    args = parser.parse_args()
    if args.robot == "paper":
        robot = wmm.load_paper_robot()
        scenario = load_scenario(None, robot)
        with tempfile.TemporaryDirectory() as folder:
            jointed = jointed_paper_robot(Path(folder))
        jointed_law = load_scenario(None, jointed).apf()
    else:
        robot = wmm.Robot.from_config("tiago")
        scenario = load_scenario(robots_dir() / "scenarios" / "tiago_reach.toml", robot)
        jointed = wmm.Robot.from_config("tiago_wheels")
        jointed_law = load_scenario(robots_dir() / "scenarios" / "tiago_reach.toml",
                                    jointed).apf()
    print(f"robot={args.robot}")
    print(f"nq={robot.nq}")
    controller = scenario.apf()
    started = time.perf_counter()
    compiled_loop(robot, controller)
    print(f"kernel_load_s={time.perf_counter() - started:.2f}")
    rhs_ratios("massless", robot, controller, obstacles=args.robot == "paper")
    rhs_ratios("joints", jointed, jointed_law, obstacles=False)
    if args.robot == "paper":
        run_costs(robot, scenario)

    aba = best_of(aba_call(robot, np.random.default_rng(0))[0], 20000)
    q0 = scenario.start_configuration(robot)
    base = replace(scenario.options, sample_dt=scenario.options.t_final)

    def final_state(rtol: float):
        result = simulate(robot, controller, q0, options=replace(base, rtol=rtol, atol=rtol * 1e-2))
        return np.concatenate((result.arrays["q"][-1], result.arrays["v"][-1])), result

    reference, _ = final_state(1e-13)
    for rtol in (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12):
        state, result = final_state(rtol)
        if np.abs(state - reference).max() <= 1e-8:
            print(f"rtol_to_1e-8={rtol:g}")
            print(f"rhs_evals_to_1e-8={result.rhs_evaluations}")
            print(f"wall_s_to_1e-8={result.wall_time:.3f}")
            print(f"wall_over_aba_to_1e-8={result.wall_time / aba:.0f}")
            break
    else:
        print("rhs_evals_to_1e-8=not reached")


if __name__ == "__main__":
    main()
