"""Cost of the closed-loop dynamics, as ratios to one ``pin.aba`` call on the same model.

Prints ``name=value`` lines:

* ``aba_us``: one pin.aba call (the baseline, microseconds, timed in this run);
* ``rhs_us`` and ``rhs_over_aba``: one closed-loop right-hand side (APF controller + reduced
  dynamics, wmm.simulation.simulate.ClosedLoop);
* ``rhs_evals_to_1e-8`` and ``wall_s_to_1e-8``: the fewest RHS evaluations (and their wall
  time) with which DOP853 simulates the robot's scenario (the paper's §5; TIAGo:
  robots/scenarios/tiago_reach.toml) to a final-state error ≤ 1e-8 against a reference run at
  rtol = 1e-13;
* ``wall_over_aba_to_1e-8``: that wall time in aba calls.

Usage: python benchmarks/bench_dynamics.py [--robot paper|tiago]
"""

from __future__ import annotations

import argparse
import timeit
from dataclasses import replace

import numpy as np
import pinocchio as pin

import wmm
from wmm.files.data import robots_dir
from wmm.scenario.scenario import load_scenario
from wmm.simulation.simulate import ClosedLoop, simulate


def best_of(stmt, number: int, repeat: int = 7) -> float:
    """Best time per call (seconds) over ``repeat`` batches of ``number`` calls."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", choices=("paper", "tiago"), default="paper")
    args = parser.parse_args()
    if args.robot == "paper":
        robot = wmm.load_paper_robot()
        scenario = load_scenario(None, robot)
    else:
        robot = wmm.Robot.from_config("tiago")
        scenario = load_scenario(robots_dir() / "scenarios" / "tiago_reach.toml", robot)
    print(f"robot={args.robot}")
    print(f"nq={robot.nq}")
    controller = scenario.apf()
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = rng.normal(size=robot.n_reduced)
    qdot, tau_full = robot.null_space(q) @ v, rng.normal(size=robot.nv)
    model, data = robot.model, robot.model.createData()
    aba = best_of(lambda: pin.aba(model, data, q, qdot, tau_full), 20000)
    loop = ClosedLoop(robot, controller)
    y = np.concatenate((q, v))
    rhs = best_of(lambda: loop(0.0, y), 5000)
    print(f"aba_us={aba * 1e6:.3f}")
    print(f"rhs_us={rhs * 1e6:.3f}")
    print(f"rhs_over_aba={rhs / aba:.2f}")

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
