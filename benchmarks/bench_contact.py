"""Cost of the ground-contact outputs and QP rows, as ratios to one ``pin.aba`` call.

Prints ``name=value`` lines, per robot (paper, tiago, skid_ur5, tiago_pro):

* ``aba_us_<robot>``: one pin.aba call (the baseline, microseconds, timed in this run);
* ``zmp_rows_over_aba_<robot>``, ``friction_rows_over_aba_<robot>``: one call of the QP rows
  (wmm.control.zmp_barrier, friction_barrier) at a state over one aba call;
* ``contact_s_paper_run``: seconds of wmm.dynamics.contact.contact_history over the paper
  scenario's 14001 samples (what `wmm simulate` adds before writing its files), and
  ``contact_sample_over_aba``: that per sample over one aba call on the paper robot.

Usage: python benchmarks/bench_contact.py
"""

from __future__ import annotations

import time
import timeit
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from wmm.control.friction_barrier import FrictionBarrier
from wmm.control.zmp_barrier import ZMPBarrier
from wmm.dynamics.contact import contact_history
from wmm.model.robot import Robot
from wmm.scenario.scenario import load_scenario
from wmm.simulation.simulate import simulate


def best_of(stmt: Callable[[], object], number: int, repeat: int = 7) -> float:
    """Best time per call (seconds) over ``repeat`` batches of ``number`` calls."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def aba_time(robot: Robot, q: np.ndarray, v: np.ndarray) -> float:
    """One pin.aba call at (q, S v), seconds."""
    qdot, generalized = robot.null_space(q) @ v, np.zeros(robot.nv)
    return best_of(lambda: pin.aba(robot.model, robot.data, q, qdot, generalized), 2000)


def robot_lines(name: str) -> list[str]:
    """The per-robot ratios, at one seeded state."""
    robot = Robot.from_config(name)
    rng = np.random.default_rng(1)
    q, v = robot.random_configuration(rng), rng.uniform(-1, 1, robot.n_reduced)
    aba = aba_time(robot, q, v)
    terms = robot.terms(q, v)
    zmp, friction = ZMPBarrier.of(robot, 0.02), FrictionBarrier.of(robot, 0.6)
    zmp_rows = best_of(lambda: zmp.rows(robot, terms), 500)
    friction_rows = best_of(lambda: friction.rows(robot, terms), 500)
    return [f"aba_us_{name}={aba * 1e6:.2f}",
            f"zmp_rows_over_aba_{name}={zmp_rows / aba:.1f}",
            f"friction_rows_over_aba_{name}={friction_rows / aba:.1f}"]


def main() -> None:
    for name in ("paper", "tiago", "skid_ur5", "tiago_pro"):
        print("\n".join(robot_lines(name)), flush=True)
    robot = Robot.from_config("paper")
    scenario = load_scenario(None, robot)
    run = simulate(robot, scenario.apf(), scenario.start_configuration(robot),
                   options=scenario.options).arrays
    started = time.perf_counter()
    contact_history(robot, run, 0.6)
    elapsed = time.perf_counter() - started
    aba = aba_time(robot, run["q"][-1], run["v"][-1])
    print(f"contact_s_paper_run={elapsed:.2f}")
    print(f"contact_sample_over_aba={elapsed / len(run['t']) / aba:.1f}")


if __name__ == "__main__":
    main()
