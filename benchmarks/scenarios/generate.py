"""Write the seeded random obstacle worlds random_00.toml ... random_19.toml next to this file.

Each world: the paper's start pose, a random goal ahead (x_A ∈ [4.5, 7], y_A ∈ [−2, 2],
z_A ∈ [2.6, 3.6], φ ∈ [−30°, 30°]) and 3–6 obstacles (spheres, boxes, vertical cylinders;
one world in four has one moving at constant velocity) between them. An obstacle is kept
only if the scenario still validates (start and goal outside every obstacle) and it stands
at least 1 m (horizontally) from the start base and from the goal. Seeded: reruns write the
same files.

Usage: python benchmarks/scenarios/generate.py
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np

import wmm
from wmm.errors import InputError
from wmm.scenario.scenario import parse_scenario

HERE = Path(__file__).parent
GROUND = -0.25
COMMON = """[start]
X = [1.0, 0.0, 3.732, 0.0]
fixed = { theta1 = 0.0 }

[controller]
K = [20.0, 20.0, 20.0, 2.0]
KD = [80.0, 80.0, 40.0, 5.0]

[simulation]
t_final = 60.0
method = "rk4"
rk4_step = 0.01
goal_tolerance = 0.02

[planner]
eta = 1.0
rho0 = 0.6
vortex = 3.0
"""


def _obstacle(rng: np.random.Generator, moving: bool) -> dict:
    shape = str(rng.choice(["sphere", "box", "cylinder"]))
    x, y = rng.uniform(1.5, 6.5), rng.uniform(-3.0, 3.0)
    if shape == "sphere":
        radius = rng.uniform(0.2, 0.5)
        entry = {"size": [radius], "position": [x, y, rng.choice([GROUND + radius, 3.0])]}
    elif shape == "box":
        size = [rng.uniform(0.3, 1.2), rng.uniform(0.3, 1.2), rng.uniform(0.5, 4.5)]
        entry = {"size": size, "position": [x, y, GROUND + size[2] / 2],
                 "yaw": rng.uniform(-90, 90)}
    else:
        radius, height = rng.uniform(0.2, 0.5), rng.uniform(1.0, 4.5)
        entry = {"size": [radius, height], "position": [x, y, GROUND + height / 2]}
    if moving:
        entry["velocity"] = [0.0, float(rng.choice([-1, 1]) * rng.uniform(0.05, 0.2)), 0.0]
    return {"shape": shape, **{k: np.round(v, 3).tolist() for k, v in entry.items()}}


def _toml(goal: list[float], obstacles: list[dict]) -> str:
    text = COMMON + f"\n[goal]\nX = {json.dumps(goal)}\n"
    for entry in obstacles:
        text += "\n[[obstacles]]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in entry.items())
    return text


def world(robot: wmm.Robot, seed: int) -> str:
    """The TOML text of random world ``seed``."""
    rng = np.random.default_rng(seed)
    goal = [round(rng.uniform(4.5, 7.0), 3), round(rng.uniform(-2.0, 2.0), 3),
            round(rng.uniform(2.6, 3.6), 3), round(rng.uniform(-30.0, 30.0), 1)]
    obstacles: list[dict] = []
    wanted, moving = int(rng.integers(3, 7)), seed % 4 == 3
    while len(obstacles) < wanted:
        candidate = _obstacle(rng, moving and not obstacles)
        centre = np.array(candidate["position"][:2])
        if min(np.linalg.norm(centre), np.linalg.norm(centre - goal[:2])) < 1.0:
            continue
        try:
            parse_scenario(tomllib.loads(_toml(goal, [*obstacles, candidate])), robot, "gen")
        except InputError:
            continue
        obstacles.append(candidate)
    return f"# random world, seed {seed} (benchmarks/scenarios/generate.py)\n" + \
        _toml(goal, obstacles)


def main() -> None:
    robot = wmm.load_paper_robot()
    for seed in range(20):
        (HERE / f"random_{seed:02d}.toml").write_text(world(robot, seed))


if __name__ == "__main__":
    main()
