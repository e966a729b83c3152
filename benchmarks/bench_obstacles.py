"""Obstacle benchmark: every planner on every world in benchmarks/scenarios/ (and rooms/).

Suites: ``classic`` — the 20 seeded random worlds and the 5 traps (random_*.toml, trap_*.toml);
``rooms`` — the 200 room worlds (rooms/room_*.toml: doorways, corridors, shelves, clutter,
pedestrians; generate.py). Planners: "blind" (the paper's APF ignoring the obstacles, clearance
still measured: what the obstacles cost), "apf", "vortex" (wmm.control.obstacle_apf) and "plan"
(the global plan tracked inside the limit QP, wmm.scenario.controller); each run is the
scenario's own controller, ``Scenario.controller``.

Every run lasts at least T_FINAL = 150 s, but a planned run ("plan") ends SETTLE = 30 s after
its timed reference ends (if that is sooner): success is the goal held within tolerance then,
as the last 30 s of a longer run would show it. Every run ends at its first tipped sample
(``simulation.stop_on_tip``, wmm.simulation.simulate): its outcome is decided there — tipped,
never a success — and past it the model, wheels on the floor, no longer describes the robot, so
its figures are taken over the steps until then (the unlimited apf and vortex laws tip the
paper's robot at t = 0 in every classic world). Honest accounting: the minimum clearance, the peak
torques and speeds are taken over every integrator step (SimulationResult.extremes); a run
counts as a limit violation when any input, speed or joint position exceeds the robot's default
limits (wmm.scenario.limits, the paper's PAPER_LIMITS) by more than 1e-6 at any step —
whichever planner ran. Success is the outcome "succeeded" (wmm.world.outcome: never after a
collision, nor when the robot tipped — its ground contact is recorded, wmm.dynamics.contact)
without a limit violation.

Runs go to a Dask LocalCluster of ``--workers`` processes through the sweep layer (wmm.sweep.runner:
open_client, Tasks), the longest first (LONGEST_FIRST; within a planner the traps before the
other worlds, ``_longest_first``). Prints ``name=value`` lines per run
(outcome, limits, min clearance, time to goal, ``horizon_s`` and ``end_s``, the time of its last
sample) and per planner (success over each suite and kind; ``<planner>.runs_wall_s``, the runs' own
wall times added up, and for "plan" ``plan.planning_s``, their planning), ``suite_wall_s`` (the wall
time of all runs, the cluster's start included), ``aba_us`` and ``aba_us_after`` (one pin.aba call
on the paper's robot in this process, best of batches, timed before and after the runs: the
machine's speed, which moves this shared machine's wall times by ±20 %) and ``suite_wall_over_aba``
(suite_wall_s over their mean), then a Markdown table, then the last lines ``plan_success=``,
``plan_collisions=`` and ``plan_limit_violations=`` (over every world run).

Usage: python benchmarks/bench_obstacles.py [--suite classic|rooms|all] [--only GLOB]
       [--planners blind,apf,vortex,plan] [--every N] [--workers N]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import timeit
import tomllib
from pathlib import Path

import numpy as np
from baseline import aba_call

import wmm
from wmm.control.controller import Controller, Recorder, controller_recorders
from wmm.control.limits import violations
from wmm.output.results import summarize
from wmm.planning.roadmap import NoPath
from wmm.run import record_contact
from wmm.scenario.controller import scenario_controller
from wmm.scenario.limits import parse_limits
from wmm.scenario.scenario import parse_scenario
from wmm.simulation.simulate import simulate
from wmm.sweep.runner import Tasks, open_client
from wmm.world.proximity import ObstacleDistances

SCENARIOS = Path(__file__).parent / "scenarios"
SUITES = {"classic": ["random_*.toml", "trap_*.toml"], "rooms": ["rooms/room_*.toml"]}
PLANNERS = ("blind", "apf", "vortex", "plan")
LONGEST_FIRST = ("plan", "vortex", "apf", "blind")
"""The planners by their runs' usual cost, the order the runs are submitted in."""


def _longest_first(path: Path) -> bool:
    """The sort key of a planner's worlds: the traps (built to force detours: the longest plans
    and runs of the classic suite) first, so the last runs to end are short ones and no worker
    idles long at the end; the others in file order (a stable sort)."""
    return not path.stem.startswith("trap_")
T_FINAL = 150.0
"""s at least, for every planner: within the speed limits (V_max = 0.25 m/s) the classic worlds'
60 s do not cover their paths."""
SETTLE = 30.0
"""s a planned run lasts after its timed reference (waits included) ends, within T_FINAL: the
hand-over to the APF law and its settling happen in the first seconds after the reference."""
EXCESS = 1e-6
"""Above this excess (N m, m/s, rad/s) a run counts as a limit violation."""


def run(job: tuple[str, str], stop_on_tip: bool = True) -> dict:
    """One (scenario file, planner) run → its row (``stop_on_tip`` False: on past a tip-over, to
    T_FINAL, as bench_obstacle_run.py times the loop)."""
    path, method = Path(job[0]), job[1]
    robot = wmm.load_paper_robot()
    raw = tomllib.loads(path.read_text())
    raw.setdefault("planner", {})["method"] = "apf" if method == "blind" else method
    scenario = parse_scenario(raw, robot, path.name)
    scenario = dataclasses.replace(scenario, options=dataclasses.replace(
        scenario.options, t_final=max(scenario.options.t_final, T_FINAL), stop_on_tip=stop_on_tip))
    q0 = scenario.start_configuration(robot)
    row = {"scenario": path.stem, "kind": _kind(path), "method": method, "planning": None}
    started = time.perf_counter()
    distances = ObstacleDistances(robot, scenario.world)
    try:
        controller = scenario.apf() if method == "blind" else scenario_controller(robot, scenario)
    except NoPath:
        return {**row, "outcome": "no_path", "clearance": None, "time_to_goal": None,
                "error": None, "tau_wheels": None, "tau_arm": None, "speed": None,
                "violation": False, "wall": time.perf_counter() - started}
    tracking = getattr(controller, "nominal", None)
    plan = getattr(tracking, "plan", None)
    options = scenario.options
    if plan is not None:  # judged SETTLE s after its timed reference ends
        options = dataclasses.replace(options, t_final=min(
            options.t_final, tracking.reference.duration + SETTLE))  # type: ignore[union-attr]
    result = simulate(robot, controller, q0, options=options,
                      recorders=clearance_record(controller, distances))
    record_contact(robot, scenario, result)  # the outcome reads the tip margin: tipped
    summary = summarize(robot, result, scenario.goal_X)
    extremes = result.extremes
    excess = violations(robot, parse_limits({}, robot), extremes)
    worst = max((v for k, v in excess.items() if k != "distance_margin"), default=0.0)
    tau = np.abs(extremes["tau"]).max(axis=0)
    return {**row, "outcome": summary["outcome"], "clearance": summary["min_clearance_m"],
            "time_to_goal": summary["time_to_goal_s"], "error": summary["final_position_error_m"],
            "tau_wheels": float(tau[:2].max()), "tau_arm": float(tau[2:].max()),
            "speed": float(np.abs(extremes["v"][:, 0]).max()), "violation": worst > EXCESS,
            "planning": None if plan is None else plan["planning_time_s"],
            "horizon": options.t_final, "end": float(result.arrays["t"][-1]),
            "wall": time.perf_counter() - started}


def clearance_record(controller: Controller, distances: ObstacleDistances
                     ) -> dict[str, Recorder]:
    """The ``clearance`` record of a run: none where the controller records its own (the planned
    and the obstacle controllers, from the distances their barrier rows or forces measure at the
    same states, as the CLI records it), else one from ``distances`` (the blind APF)."""
    if "clearance" in controller_recorders(controller):
        return {}
    return {"clearance": lambda robot, terms, tau, t: distances.clearance(terms.q, t)}


def _kind(path: Path) -> str:
    first = path.read_text().splitlines()[0]
    return first.split(": ")[-1].split(" ")[0] if path.stem.startswith("room_") else \
        path.stem.split("_")[0]


def _aba_us() -> float:
    """One pin.aba call on the paper's robot in µs, best of batches: the machine's speed."""
    aba, _ = aba_call(wmm.load_paper_robot(), np.random.default_rng(0))
    return 1e6 * min(timeit.repeat(aba, number=2000, repeat=5)) / 2000


def success(row: dict) -> bool:
    return row["outcome"] == "succeeded" and not row["violation"]


def _cell(value: float | None, digits: int) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def _table(rows: list[dict], planners: list[str]) -> str:
    by = {(r["scenario"], r["method"]): r for r in rows}
    lines = ["| world | planner | outcome | limits | min clearance (m) | t goal (s) | "
             "final error (m) | peak τ wheels / arm (N m) | peak v1 (m/s) | plan (s) | wall (s) |",
             "|" + "---|" * 11]
    for name in sorted({r["scenario"] for r in rows}):
        for m in planners:
            r = by[name, m]
            lines.append(
                f"| {name} | {m} | {r['outcome']} | {'EXCEEDED' if r['violation'] else 'held'} "
                f"| {_cell(r['clearance'], 3)} | {_cell(r['time_to_goal'], 1)} | "
                f"{_cell(r['error'], 3)} | {_cell(r['tau_wheels'], 1)} / "
                f"{_cell(r['tau_arm'], 1)} | {_cell(r['speed'], 2)} | "
                f"{_cell(r['planning'], 2)} | {r['wall']:.0f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", choices=[*SUITES, "all"], default="all")
    parser.add_argument("--only", default="*", help="glob of world names (default: all)")
    parser.add_argument("--planners", default=",".join(PLANNERS))
    parser.add_argument("--every", type=int, default=1, help="every N-th world of the suite")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    planners = args.planners.split(",")
    unknown = sorted(set(planners) - set(PLANNERS))
    if unknown:
        parser.error(f"unknown planner(s) {', '.join(unknown)}; known: {', '.join(PLANNERS)}")
    patterns = [p for s in (SUITES if args.suite == "all" else [args.suite]) for p in SUITES[s]]
    files = [f for p in patterns for f in sorted(SCENARIOS.glob(p)) if f.match(f"{args.only}.toml")]
    files = files[::args.every]
    rows = []
    aba_before = _aba_us()
    started = time.perf_counter()
    # longest first (the planned runs, then vortex, apf, blind; the traps first within each):
    # no worker idles long at the end
    jobs = [(str(f), m) for m in sorted(planners, key=LONGEST_FIRST.index)
            for f in sorted(files, key=_longest_first)]
    with open_client(args.workers) as client, Tasks(  # the sweep layer's Dask cluster
            client, run, jobs) as tasks:
        for _, r in tasks.results():  # each run's lines as soon as it ends
            rows.append(r)
            prefix = f"{r['scenario']}.{r['method']}"
            print(f"{prefix}.outcome={r['outcome']}")
            print(f"{prefix}.limits={'exceeded' if r['violation'] else 'held'}")
            print(f"{prefix}.min_clearance_m={r['clearance']}")
            print(f"{prefix}.time_to_goal_s={r['time_to_goal']}")
            print(f"{prefix}.horizon_s={r.get('horizon')}")
            print(f"{prefix}.end_s={r.get('end')}", flush=True)
    for m in planners:
        mine = [r for r in rows if r["method"] == m]
        for kind in sorted({r["kind"] for r in mine}):
            group = [r for r in mine if r["kind"] == kind]
            print(f"{m}.success.{kind}={sum(map(success, group))}/{len(group)}")
        print(f"{m}.success.all={sum(map(success, mine))}/{len(mine)}")
        print(f"{m}.collisions={sum(r['outcome'] == 'collided' for r in mine)}")
        print(f"{m}.tipped={sum(r['outcome'] == 'tipped' for r in mine)}")
        print(f"{m}.limit_violations={sum(r['violation'] for r in mine)}")
        print(f"{m}.runs_wall_s={sum(r['wall'] for r in mine):.1f}")
        planning = [r["planning"] for r in mine if r["planning"] is not None]
        if planning:
            print(f"{m}.planning_s={sum(planning):.1f}")
    wall = time.perf_counter() - started
    aba_after = _aba_us()
    print(f"suite_wall_s={wall:.1f}")
    print(f"aba_us={aba_before:.3f}")
    print(f"aba_us_after={aba_after:.3f}")
    print(f"suite_wall_over_aba={wall / (0.5e-6 * (aba_before + aba_after)):.3g}")
    print()
    print(_table(rows, planners))
    print()
    plan = [r for r in rows if r["method"] == "plan"]
    if plan:
        print(f"plan_success={sum(map(success, plan)) / len(plan):.3f}")
        print(f"plan_collisions={sum(r['outcome'] == 'collided' for r in plan)}")
        print(f"plan_limit_violations={sum(r['violation'] for r in plan)}")


if __name__ == "__main__":
    main()
