"""Obstacle benchmark: every planner on every world in benchmarks/scenarios/.

For each scenario file and each planner ("apf", "vortex"; the file's [planner] gains, the method
overridden) one closed-loop run, plus a reference "blind": the paper's APF ignoring the obstacles
(clearance still measured against them: what the obstacles cost, and whether the straight path
collides). Per run: the outcome (wmm.world.outcome), the minimum clearance, the time to goal, the
final position error, the peak |τ| of the wheels and of the arm, and the wall time. Prints
``name=value`` lines per run and per planner (success rate over all worlds, over the random worlds
and over the traps), then a Markdown table (the one in docs/obstacles.md). Runs on two processes.

Usage: python benchmarks/bench_obstacles.py [--only PATTERN]
"""

from __future__ import annotations

import argparse
import tomllib
from multiprocessing import Pool
from pathlib import Path

import numpy as np

import wmm
from wmm.control.obstacle_apf import METHODS, ObstacleAPFController
from wmm.output.results import summarize
from wmm.scenario.scenario import parse_scenario
from wmm.simulation.simulate import simulate
from wmm.world.proximity import ObstacleDistances

SCENARIOS = Path(__file__).parent / "scenarios"
PLANNERS = ("blind", *METHODS)


def run(job: tuple[str, str]) -> dict:
    """One (scenario file, method) run → its row."""
    path, method = Path(job[0]), job[1]
    robot = wmm.load_paper_robot()
    raw = tomllib.loads(path.read_text())
    raw.setdefault("planner", {})["method"] = "apf" if method == "blind" else method
    scenario = parse_scenario(raw, robot, path.name)
    q0 = scenario.start_configuration(robot)
    if method == "blind":
        distances = ObstacleDistances(robot, scenario.world)
        result = simulate(robot, scenario.apf(), q0, options=scenario.options,
                          recorders={"clearance": lambda robot, terms, tau, t:
                                     distances.clearance(terms.q, t)})
    else:
        controller = ObstacleAPFController.create(robot, scenario.world, scenario.planner,
                                                  scenario.apf())
        result = simulate(robot, controller, q0, options=scenario.options,
                          recorders=controller.recorders())
    summary = summarize(robot, result, scenario.goal_X)
    tau = np.abs(result.arrays["tau"]).max(axis=0)
    return {"scenario": path.stem, "method": method, "outcome": summary["outcome"],
            "clearance": summary["min_clearance_m"], "time_to_goal": summary["time_to_goal_s"],
            "error": summary["final_position_error_m"], "tau_wheels": float(tau[:2].max()),
            "tau_arm": float(tau[2:].max()), "wall": result.wall_time}


def _table(rows: list[dict]) -> str:
    by = {(r["scenario"], r["method"]): r for r in rows}
    head = ("| world | planner | outcome | min clearance (m) | t goal (s) | final error (m) "
            "| peak τ wheels / arm (N m) | wall (s) |")
    lines = [head, "|" + "---|" * 8]
    for name in sorted({r["scenario"] for r in rows}):
        for m in PLANNERS:
            r = by[name, m]
            t = "—" if r["time_to_goal"] is None else f"{r['time_to_goal']:.1f}"
            lines.append(f"| {name} | {m} | {r['outcome']} | {r['clearance']:.3f} | {t} | "
                         f"{r['error']:.3f} | {r['tau_wheels']:.0f} / {r['tau_arm']:.0f} | "
                         f"{r['wall']:.1f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--only", default="*", help="glob of scenario names (default: all)")
    args = parser.parse_args()
    files = sorted(SCENARIOS.glob(f"{args.only}.toml"))
    with Pool(2) as pool:
        rows = pool.map(run, [(str(f), m) for f in files for m in PLANNERS], chunksize=1)
    for r in rows:
        prefix = f"{r['scenario']}.{r['method']}"
        print(f"{prefix}.outcome={r['outcome']}")
        print(f"{prefix}.min_clearance_m={r['clearance']:.4f}")
        print(f"{prefix}.time_to_goal_s={r['time_to_goal']}")
        print(f"{prefix}.wall_s={r['wall']:.2f}")
    for m in PLANNERS:
        for group, prefix in (("all", ""), ("random", "random_"), ("traps", "trap_")):
            mine = [r for r in rows if r["method"] == m and r["scenario"].startswith(prefix)]
            if mine:
                wins = sum(r["outcome"] == "succeeded" for r in mine)
                print(f"{m}.success_rate.{group}={wins}/{len(mine)}")
        print(f"{m}.collisions={sum(r['outcome'] == 'collided' for r in rows if r['method'] == m)}")
    print()
    print(_table(rows))


if __name__ == "__main__":
    main()
