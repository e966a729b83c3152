"""Cost of planning the classic obstacle worlds, as ratios to one ``pin.aba`` call.

For each world (benchmarks/scenarios/, default a few of the classic suite's): the paper robot,
the world's scenario with ``[planner] method = "plan"``, and its planned stack built as
bench_obstacles.py builds it (wmm.scenario.controller.planned_controller: the goal
configuration, the plan, its timing). Prints ``name=value`` lines per world:
``<world>.planning_s`` (wmm.planning.roadmap.plan_path, the stack's ``planning_time_s``),
``<world>.stack_cpu_s`` (the process's CPU time building the whole stack: the goal, the plan,
its timing; less moved by other jobs than the wall time), ``<world>.checks`` (its validity
checks), ``<world>.path_md5`` (md5 of the timed reference's configurations and times: a faster
check must leave it alone); then over the worlds ``planning_s``, ``stack_cpu_s``, ``checks``,
``aba_us`` (one pin.aba call, best of batches timed before and after each world),
``check_over_aba`` (planning time per validity check over one aba call) and ``md5`` (of the
worlds' path md5s, in order).

Usage: python benchmarks/bench_planning.py [--only GLOB] [--suite]
"""

from __future__ import annotations

import argparse
import hashlib
import time
import timeit
import tomllib
from pathlib import Path

import numpy as np
from baseline import aba_call
from bench_obstacles import SCENARIOS, SUITES

import wmm
from wmm.scenario.controller import planned_controller
from wmm.scenario.scenario import parse_scenario

WORLDS = ("random_00", "random_03", "random_07", "random_12", "trap_narrow_gap", "trap_wall")
"""The default worlds: four random ones and two traps of the classic suite."""


def aba_seconds(call: object) -> float:
    """One pin.aba call's best time (s) over 5 batches of 2000."""
    return min(timeit.repeat(call, number=2000, repeat=5)) / 2000  # type: ignore[arg-type]


def plan_world(robot: wmm.Robot, path: Path) -> tuple[float, float, int, str]:
    """(planning time, CPU time of the whole stack, validity checks, md5 of the timed
    reference) of the world's plan."""
    raw = tomllib.loads(path.read_text())
    raw.setdefault("planner", {})["method"] = "plan"
    scenario = parse_scenario(raw, robot, path.name)
    began = time.process_time()
    controller = planned_controller(robot, scenario)
    cpu = time.process_time() - began
    tracking = controller.nominal  # type: ignore[attr-defined]
    digest = hashlib.md5(np.ascontiguousarray(tracking.reference.q).tobytes())
    digest.update(np.ascontiguousarray(tracking.reference.t).tobytes())
    plan = tracking.plan
    return plan["planning_time_s"], cpu, plan["validity_checks"], digest.hexdigest()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default=None, help="glob of world names (default: WORLDS)")
    parser.add_argument("--suite", action="store_true", help="all 25 classic worlds")
    args = parser.parse_args()
    files = sorted(f for p in SUITES["classic"] for f in SCENARIOS.glob(p))
    if args.only is not None:
        files = [f for f in files if f.match(f"{args.only}.toml")]
    elif not args.suite:
        files = [f for f in files if f.stem in WORLDS]
    robot = wmm.load_paper_robot()
    aba = aba_call(robot, np.random.default_rng(0))[0]
    planning, cpu, checks, abas, digests = 0.0, 0.0, 0, [aba_seconds(aba)], []
    for path in files:
        seconds, stack, count, digest = plan_world(robot, path)
        abas.append(aba_seconds(aba))
        planning, cpu, checks = planning + seconds, cpu + stack, checks + count
        digests.append(digest)
        print(f"{path.stem}.planning_s={seconds:.3f}")
        print(f"{path.stem}.stack_cpu_s={stack:.3f}")
        print(f"{path.stem}.checks={count}")
        print(f"{path.stem}.path_md5={digest}", flush=True)
    best = min(abas)
    print(f"planning_s={planning:.2f}")
    print(f"stack_cpu_s={cpu:.2f}")
    print(f"checks={checks}")
    print(f"aba_us={best * 1e6:.3f}")
    print(f"check_over_aba={planning / checks / best:.1f}")
    print(f"md5={hashlib.md5(' '.join(digests).encode()).hexdigest()}")


if __name__ == "__main__":
    main()
