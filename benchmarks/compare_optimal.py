"""APF against optimal control and MPC on a scenario's reach (docs/optimal_control.md).

Prints a Markdown table, one row per controller: the paper's APF law (eq. 19, no limits, the
scenario's t_final), optimal control over each horizon asked (wmm optimize: box-FDDP, replayed
in the simulator with the solver's gains) and the MPC controller (wmm.optimal.mpc, rk4 at
h = dt/2) over the longest horizon. Columns: time from which the end effector stays within
1 cm; the peak |τ| per input (and whether the torque bounds of [limits], else the robot's
defaults, held at every sample); the energy ∫τᵀτ dt up to that time (trapezoid on the samples,
sample_dt of the run: 0.05 s APF, dt OC and MPC; the whole run if never within 1 cm); the
base's path length Σ|Δ(x, y)| over the run; the singularity passages (|det J| < threshold) and
how many crossed; the wall time. ``--plot FILE`` draws the distance to the goal against time
and the base paths.

Usage: python benchmarks/compare_optimal.py [SCENARIO] [--robot NAME] [--horizons 20 10]
       [--mpc-time 30] [--plot docs/optimal_control.png]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, replace

import numpy as np

import wmm
from wmm.optimal.mpc import MPCController
from wmm.optimal.open_loop import optimize
from wmm.optimal.problem import Reach, scenario_reach
from wmm.output.results import time_to_goal
from wmm.scenario.scenario import Scenario, load_scenario
from wmm.simulation.simulate import SimulationOptions, simulate
from wmm.simulation.singularity import singularity_passages

TOLERANCE = 0.01


@dataclass
class Row:
    name: str
    arrays: dict[str, np.ndarray]
    wall: float


def _row_text(row: Row, robot: wmm.Robot, scenario: Scenario, bound: np.ndarray) -> str:
    a = row.arrays
    reached = time_to_goal(a["t"], a["X"], scenario.goal_X, TOLERANCE)
    until = len(a["t"]) if reached is None else int(np.searchsorted(a["t"], reached)) + 1
    power = np.einsum("ij,ij->i", a["tau"], a["tau"])[:until]
    energy = float(np.sum((power[1:] + power[:-1]) / 2 * np.diff(a["t"][:until])))
    path = float(np.linalg.norm(np.diff(a["q"][:, :2], axis=0), axis=1).sum())
    passages = singularity_passages(a["t"], a["detJ"], a["q"],
                                    scenario.options.singularity_threshold)
    peak = np.abs(a["tau"]).max(axis=0)
    held = "yes" if np.all(peak <= bound + 1e-9) else "no"
    reached_text = f"{reached:.1f}" if reached is not None else f"never ({a['t'][-1]:g} s run)"
    return (f"| {row.name} | {reached_text} | {', '.join(f'{p:.3g}' for p in peak)} | {held} | "
            f"{energy:.4g} | {path:.3f} | {len(passages)} ({sum(p.crossed for p in passages)}) "
            f"| {row.wall:.1f} |")


def _plot(rows: list[Row], scenario: Scenario, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (distance, base) = plt.subplots(1, 2, figsize=(11, 4))
    for row in rows:
        a = row.arrays
        error = np.linalg.norm(a["X"][:, :3] - scenario.goal_X[:3], axis=1)
        distance.loglog(np.maximum(a["t"], 1e-2), error, label=row.name)
        base.plot(a["q"][:, 0], a["q"][:, 1], label=row.name)
    distance.axhline(TOLERANCE, color="gray", linestyle=":", label="1 cm")
    distance.set(xlabel="t (s)", ylabel="|x_A − x_A,d| (m)", title="distance to the goal")
    base.set(xlabel="x (m)", ylabel="y (m)", title="base path (point C)", aspect="equal")
    distance.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _mpc_row(robot: wmm.Robot, reach: Reach, t_final: float) -> Row:
    options = reach.options
    mpc = MPCController(reach)
    started = time.perf_counter()
    run = simulate(robot, mpc, reach.x0[:robot.nq], reach.x0[robot.nq:],
                   options=replace(SimulationOptions(), t_final=t_final, method="rk4",
                                   sample_dt=options.dt, rk4_step=options.dt / 2))
    stats = mpc.report(robot, run.arrays)["mpc"]
    return Row(f"MPC {options.mpc_rate:g} Hz, H = {options.mpc_horizon:g} s, "
               f"{options.mpc_iterations} it. (mean solve {stats['mean_solve_time_s']:.2f} s"
               f"{'' if run.status == 'completed' else ', ' + run.status})",
               run.arrays, time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenario", nargs="?")
    parser.add_argument("--robot", help="a bundled robot or description TOML (default: paper)")
    parser.add_argument("--horizons", type=float, nargs="+", default=[20.0, 10.0])
    parser.add_argument("--mpc-time", type=float, default=30.0,
                        help="s of MPC simulated (0: no MPC row)")
    parser.add_argument("--plot", help="write the figure here (PNG)")
    args = parser.parse_args()
    robot = wmm.Robot.from_config(args.robot) if args.robot else wmm.load_paper_robot()
    scenario = load_scenario(args.scenario or robot.default_scenario, robot)
    rows = []

    started = time.perf_counter()
    apf = simulate(robot, scenario.apf(), scenario.start_configuration(robot),
                   options=scenario.options)
    rows.append(Row("APF (eq. 19)", apf.arrays, time.perf_counter() - started))
    for horizon in args.horizons:
        started = time.perf_counter()
        optimized = optimize(robot, scenario, horizon)
        report = optimized.solution.report
        name = (f"OC T = {horizon:g} s ({report['iterations']} it., "
                f"{'converged' if report['converged'] else 'not converged'})")
        rows.append(Row(name, optimized.result.arrays, time.perf_counter() - started))
    reach = scenario_reach(robot, scenario, max(args.horizons))
    if args.mpc_time > 0:
        rows.append(_mpc_row(robot, reach, args.mpc_time))

    print(f"{scenario.source} on {robot.name}; torque bounds {reach.bound.tolist()} N m\n")
    print("| controller | within 1 cm from (s) | peak abs τ (N m) | bounds held | ∫τᵀτ dt to 1 cm "
          "(N² m² s) | base path (m) | singularity passages (crossed) | wall (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for row in rows:
        print(_row_text(row, robot, scenario, reach.bound))
    if args.plot:
        _plot(rows, scenario, args.plot)


if __name__ == "__main__":
    main()
