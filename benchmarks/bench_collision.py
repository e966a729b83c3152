"""Cost of one obstacle distance evaluation per state, collision meshes against their boxes.

For each robot with mesh collision links (TIAGo Pro, omni_ur5's UR5) in the world of its
planned scenario (tiago_pro_plan, omni_ur5_plan: one box), built as described
(``collision.meshes = "mesh"``) and with ``collision.meshes = "box"``
(wmm.model.collision_boxes): one ``ObstacleDistances.distances`` call, every (body, obstacle)
pair, at each of 30 postures (the scenario's base pose, the arm drawn within its limits),
timed in batches alternating with one pin.aba call on the same model (baseline.paired).

Prints ``name=value`` lines per robot and collision model: ``pairs``, ``meshes`` (mesh bodies),
``aba_us`` (the baseline), ``distance_us`` (one evaluation, all pairs), ``distance_over_aba``;
then ``box_speedup_<robot>`` (mesh time over box time).

Then the paper's robot in a classic world (benchmarks/scenarios/random_03.toml) at 30 postures
near its start: one ``proximities`` evaluation (every pair, and within the APF's influence
distance ρ₀) and one ``distances`` evaluation, each state new (kinematics included), on coal's
path (``compiled=False``) and on the compiled GJK (wmm.world.convex_distance):
``paper_<coal|compiled>_<what>_over_aba`` and ``paper_<what>_speedup`` (coal over compiled).

Usage: python benchmarks/bench_collision.py
"""

from __future__ import annotations

import itertools
import tempfile
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import coal
import numpy as np
from baseline import aba_call, paired

import wmm
from wmm.files.data import robots_dir
from wmm.scenario.scenario import load_scenario, parse_scenario
from wmm.world.proximity import ObstacleDistances

ROBOTS = {"tiago_pro": "tiago_pro_plan", "omni_ur5": "omni_ur5_plan"}
POSTURES = 30
CLASSIC = Path(__file__).parent / "scenarios" / "random_03.toml"


def boxed(name: str, folder: Path) -> Path:
    """The bundled description ``name`` with ``[collision] meshes = "box"`` (in ``folder``)."""
    text = (robots_dir() / f"{name}.toml").read_text()
    path = folder / f"{name}_boxes.toml"
    path.write_text(text.replace('urdf = "../', f'urdf = "{robots_dir()}/../')
                    + '\n[collision]\nmeshes = "box"\n')
    return path


def distance_cost(label: str, robot: wmm.Robot, scenario_name: str) -> float:
    """Print and return one distance evaluation's time (s)."""
    rng = np.random.default_rng(0)
    scenario = load_scenario(scenario_name, robot)
    start = scenario.start_configuration(robot)
    arm = list(robot.arm_indices)
    postures = []
    for _ in range(POSTURES):
        q = start.copy()
        q[arm] = robot.random_configuration(rng)[arm]
        postures.append(q)
    distances = ObstacleDistances(robot, scenario.world)
    cycle = itertools.cycle(postures)
    aba, cost = paired(aba_call(robot, rng)[0], lambda: distances.distances(next(cycle), 0.0),
                       POSTURES)
    meshes = sum(isinstance(distances.geometry.geometryObjects[b].geometry,
                            coal.BVHModelBase | coal.ConvexBase) for b, _ in distances.pairs)
    print(f"{label}_pairs={len(distances.pairs)}")
    print(f"{label}_meshes={meshes}")
    print(f"{label}_aba_us={aba * 1e6:.2f}")
    print(f"{label}_distance_us={cost * 1e6:.1f}")
    print(f"{label}_distance_over_aba={cost / aba:.0f}")
    return cost


def _evaluations(distances: ObstacleDistances, rho0: float) -> dict[str, Callable[..., Any]]:
    return {"proximities": lambda q: distances.proximities(q, 0.0),
            "proximities_rho0": lambda q: distances.proximities(q, 0.0, within=rho0),
            "distances": lambda q: distances.distances(q, 0.0)}


def _cycling(call: Callable[[np.ndarray], Any], postures: list[np.ndarray]) -> Callable[[], Any]:
    cycle = itertools.cycle(postures)
    return lambda: call(next(cycle))


def paper_costs() -> None:
    """Print the paper robot's proximity costs on both paths, over one pin.aba."""
    robot = wmm.load_paper_robot()
    scenario = parse_scenario(tomllib.loads(CLASSIC.read_text()), robot, CLASSIC.name)
    rng = np.random.default_rng(0)
    start = scenario.start_configuration(robot)
    postures = [start + rng.normal(scale=0.3, size=start.shape) for _ in range(POSTURES)]
    rho0 = scenario.planner.rho0
    costs: dict[str, dict[str, float]] = {}
    for path in ("coal", "compiled"):
        distances = ObstacleDistances(robot, scenario.world, compiled=path == "compiled")
        for what, call in _evaluations(distances, rho0).items():
            aba, cost = paired(aba_call(robot, rng)[0], _cycling(call, postures), POSTURES)
            costs.setdefault(what, {})[path] = cost
            print(f"paper_{path}_{what}_over_aba={cost / aba:.1f}")
    print(f"paper_pairs={len(scenario.world.obstacles) * 6}")
    for what, cost in costs.items():
        print(f"paper_{what}_speedup={cost['coal'] / cost['compiled']:.2f}")


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        for name, scenario in ROBOTS.items():
            mesh = distance_cost(f"{name}_mesh", wmm.Robot.from_config(name), scenario)
            box = distance_cost(f"{name}_box", wmm.Robot.from_config(boxed(name, Path(folder))),
                                scenario)
            print(f"box_speedup_{name}={mesh / box:.0f}")
    paper_costs()


if __name__ == "__main__":
    main()
