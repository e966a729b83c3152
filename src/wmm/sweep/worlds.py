"""Generated obstacle worlds, by seed: the benchmark's random and room worlds, as scenario TOML.

``random_world(robot, seed)``: the paper's start pose, a random goal ahead (x_A ∈ [4.5, 7],
y_A ∈ [−2, 2], z_A ∈ [2.6, 3.6], φ ∈ [−30°, 30°]) and 3–6 obstacles (spheres, boxes, vertical
cylinders; one world in four has one moving at constant velocity) between them. An obstacle is
kept only if the scenario still validates (start and goal outside every obstacle) and it stands
at least 1 m (horizontally) from the start base and from the goal.

``room_world(robot, seed)``: worlds that look like rooms (ROOM_TYPES, in turn by seed): a
full-height wall with a 1.0–1.6 m doorway; a 1.4–2.2 m corridor to the goal; a shelf beside the
goal and a table; clutter (4–8 random obstacles); 1–3 pedestrians (cylinders of 0.25 m, 1.8 m
tall) crossing at 0.3–1.0 m/s. Each has a random goal ahead (x_A ∈ [5, 7]) and 150 s to reach
it; a layout that does not validate (the start or the goal inside an obstacle) is drawn again.

Seeded (numpy's default_rng): the same seed gives the same text, byte for byte — the files of
benchmarks/scenarios/ are these (benchmarks/scenarios/generate.py writes them; a test checks
they match), and a sweep's ``key = "world"`` axis generates them by seed (wmm.sweep.file).
"""

from __future__ import annotations

import json
import tomllib
from typing import Any

import numpy as np

from wmm.errors import InputError
from wmm.model.robot import Robot
from wmm.scenario.scenario import parse_scenario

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
    entry: dict[str, Any]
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


def _toml(goal: list[float], obstacles: list[dict], common: str = COMMON) -> str:
    text = common + f"\n[goal]\nX = {json.dumps(goal)}\n"
    for entry in obstacles:
        text += "\n[[obstacles]]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in entry.items())
    return text


def random_world(robot: Robot, seed: int) -> str:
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


ROOM_TYPES = ("doorway", "corridor", "shelf", "clutter", "pedestrians")
ROOMS = 200
WALL_HEIGHT = 4.5
"""m: walls and shelves of rooms stand on the floor and reach above the arm."""
ROOM_COMMON = COMMON.replace("t_final = 60.0", "t_final = 150.0")


def _box(centre: list[float], size: list[float], yaw: float = 0.0) -> dict:
    entry: dict = {"shape": "box", "size": np.round(size, 3).tolist(),
                   "position": np.round([centre[0], centre[1], GROUND + size[2] / 2], 3).tolist()}
    if yaw:
        entry["yaw"] = round(yaw, 3)
    return entry


def _wall_with_door(rng: np.random.Generator, x: float) -> list[dict]:
    """A full-height wall across y ∈ [−5, 5] at x, with one doorway 1.0–1.6 m wide."""
    width, centre = rng.uniform(1.0, 1.6), rng.uniform(-2.0, 2.0)
    low, high = centre - width / 2, centre + width / 2
    return [_box([x, (-5.0 + low) / 2], [0.2, low + 5.0, WALL_HEIGHT]),
            _box([x, (high + 5.0) / 2], [0.2, 5.0 - high, WALL_HEIGHT])]


def _pedestrian(rng: np.random.Generator) -> dict:
    """A person (cylinder r 0.25 m, 1.8 m) crossing y at 0.3–1.0 m/s, passing the robot's
    straight line at 2–20 s."""
    speed, side = rng.uniform(0.3, 1.0), float(rng.choice([-1.0, 1.0]))
    x, crossing = rng.uniform(1.5, 5.5), rng.uniform(2.0, 20.0)
    start_y, end_y = -side * speed * crossing, side * 6.0
    duration = round((end_y - start_y) / (side * speed), 3)
    z = round(GROUND + 0.9, 3)
    return {"shape": "cylinder", "size": [0.25, 1.8],
            "waypoints": [[0.0, round(x, 3), round(start_y, 3), z],
                          [duration, round(x, 3), round(end_y, 3), z]]}


def room_world(robot: Robot, seed: int) -> str:
    """The TOML text of room world ``seed``: its kind is ROOM_TYPES[seed % 5]."""
    rng = np.random.default_rng(1000 + seed)
    kind = ROOM_TYPES[seed % len(ROOM_TYPES)]
    goal = [round(rng.uniform(5.0, 7.0), 3), round(rng.uniform(-1.5, 1.5), 3),
            round(rng.uniform(2.6, 3.6), 3), round(rng.uniform(-30.0, 30.0), 1)]
    fixed: list[dict] = []
    if kind == "doorway":
        fixed = _wall_with_door(rng, rng.uniform(2.5, 3.5))
    elif kind == "corridor":
        width = rng.uniform(1.4, 2.2)
        goal[1] = round(rng.uniform(-0.2, 0.2), 3)
        fixed = [_box([3.0, side * (width / 2 + 0.1)], [3.6, 0.2, WALL_HEIGHT])
                 for side in (-1.0, 1.0)]
    elif kind == "shelf":
        height = rng.uniform(1.5, 2.5)
        side = float(rng.choice([-1.0, 1.0]))
        fixed = [_box([goal[0], goal[1] + side * rng.uniform(0.45, 0.7)], [1.2, 0.4, height]),
                 _box([rng.uniform(3.0, 4.0), -side * rng.uniform(1.0, 2.0)],
                      [0.8, 0.8, rng.uniform(0.7, 1.0)])]  # a table on the other side
    extra = {"doorway": 1, "corridor": 0, "shelf": 2, "clutter": int(rng.integers(4, 9)),
             "pedestrians": 2}[kind]
    walkers = [_pedestrian(rng) for _ in range(int(rng.integers(1, 4)))] \
        if kind == "pedestrians" else []
    obstacles = [*fixed, *walkers]
    if not _valid(robot, goal, obstacles):  # a new draw for a layout that does not validate
        return room_world(robot, seed + len(ROOM_TYPES) * ROOMS)
    tries = 0
    while extra and tries < 200:
        tries += 1
        candidate = _obstacle(rng, False)
        centre = np.array(candidate["position"][:2])
        if min(np.linalg.norm(centre), np.linalg.norm(centre - goal[:2])) < 1.2:
            continue
        if _valid(robot, goal, [*obstacles, candidate]):
            obstacles.append(candidate)
            extra -= 1
    return (f"# room world {seed}: {kind} (benchmarks/scenarios/generate.py)\n"
            + _toml(goal, obstacles, ROOM_COMMON))


def _valid(robot: Robot, goal: list[float], obstacles: list[dict]) -> bool:
    try:
        parse_scenario(tomllib.loads(_toml(goal, obstacles, ROOM_COMMON)), robot, "gen")
    except InputError:
        return False
    return True


GENERATORS = {"random": random_world, "rooms": room_world}
"""The generators a sweep's world axis names."""
