"""Obstacle worlds: spheres, boxes and vertical cylinders, static or moving, from scenario TOML.

The paper's robot works in an empty world; its §6 names known environments with moving
obstacles as the next step. A world is a list of ``[[obstacles]]`` tables::

    [[obstacles]]
    shape = "box"                  # "sphere" | "box" | "cylinder" (axis vertical)
    size = [0.4, 3.0, 4.5]         # sphere: [radius]; box: [x, y, z] edge lengths;
                                   # cylinder: [radius, height]   (m, all > 0)
    position = [2.0, 1.5, 2.0]     # centre at t = 0 (m); the ground is z = -0.25
    yaw = 0.0                      # degrees about z (boxes; optional)
    velocity = [0.0, 0.3, 0.0]     # optional: constant velocity (m/s)
    # or, instead of position/velocity, piecewise-linear waypoints [t, x, y, z]:
    # waypoints = [[0.0, 2.0, -2.0, 1.0], [20.0, 2.0, 4.0, 1.0]]

Motion: the centre is p(t) = P(t) + w t, where P interpolates the waypoints (t_i, p_i)
linearly and holds p_0 before t_0 and the last point after it (a single point = static), and
w is the constant velocity (0 with waypoints). So ṗ(t) = P'(t) + w, piecewise constant.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from wmm.errors import InputError, shown
from wmm.files.tomlfile import float_array

SHAPES = {"sphere": 1, "box": 3, "cylinder": 2}
"""Shape name → number of size values."""
OBSTACLE_KEYS = {"shape", "size", "position", "yaw", "velocity", "waypoints"}


@dataclass(frozen=True)
class Obstacle:
    """One convex obstacle: shape, size (m), yaw (rad) and motion p(t) = P(t) + w t."""

    shape: str
    size: tuple[float, ...]
    yaw: float
    times: np.ndarray
    """Waypoint times t_i (s), increasing; one entry for a static or constant-velocity body."""
    points: np.ndarray
    """Waypoint centres p_i, (k, 3)."""
    drift: np.ndarray
    """The constant velocity w (m/s)."""

    @property
    def moving(self) -> bool:
        """Whether the centre depends on time."""
        return len(self.times) > 1 or bool(np.any(self.drift))

    @property
    def rest_time(self) -> float:
        """The time of the last waypoint (after it only w moves the body)."""
        return float(self.times[-1])

    def position(self, t: float) -> np.ndarray:
        """p(t), the centre at time t."""
        if len(self.times) == 1:
            return self.points[0] + self.drift * t
        interpolated = [np.interp(t, self.times, self.points[:, axis]) for axis in range(3)]
        return np.array(interpolated) + self.drift * t

    def velocity(self, t: float) -> np.ndarray:
        """ṗ(t): the slope of the waypoint segment containing t (0 outside them) plus w."""
        segment = int(np.searchsorted(self.times, t, side="right")) - 1
        if 0 <= segment < len(self.times) - 1:
            slope = ((self.points[segment + 1] - self.points[segment])
                     / (self.times[segment + 1] - self.times[segment]))
            return slope + self.drift
        return self.drift.copy()

    def placement(self, t: float) -> pin.SE3:
        """The pose at time t: yaw about z, centre p(t)."""
        return pin.SE3(pin.utils.rotate("z", self.yaw), self.position(t))

    def geometry(self) -> coal.ShapeBase:
        """The coal shape, centred at its origin (a cylinder's axis is its z axis)."""
        if self.shape == "sphere":
            return coal.Sphere(self.size[0])
        if self.shape == "box":
            return coal.Box(*self.size)
        return coal.Cylinder(self.size[0], self.size[1])

    def contains(self, point: np.ndarray, t: float) -> bool:
        """Whether ``point`` lies inside the body (boundary included) at time t."""
        local = self.placement(t).actInv(np.asarray(point, dtype=float))
        if self.shape == "sphere":
            return bool(np.linalg.norm(local) <= self.size[0])
        if self.shape == "box":
            return bool(np.all(np.abs(local) <= np.array(self.size) / 2))
        return bool(math.hypot(local[0], local[1]) <= self.size[0]
                    and abs(local[2]) <= self.size[1] / 2)


@dataclass(frozen=True)
class World:
    """The obstacles of a scenario (possibly none)."""

    obstacles: tuple[Obstacle, ...] = ()

    @property
    def moving(self) -> bool:
        """Whether any obstacle moves."""
        return any(obstacle.moving for obstacle in self.obstacles)

    def at_rest(self) -> World:
        """The static world met once every motion is over: each waypoint obstacle held at its
        last waypoint; one with a constant velocity w moves away for good and is left out."""
        return World(tuple(
            replace(o, times=o.times[-1:], points=o.points[-1:]) for o in self.obstacles
            if not np.any(o.drift)))

    def obstacle_containing(self, point: np.ndarray) -> int | None:
        """The index of an obstacle containing ``point`` at t = 0 or at its rest time."""
        for index, obstacle in enumerate(self.obstacles):
            if any(obstacle.contains(point, t) for t in (0.0, obstacle.rest_time)):
                return index
        return None


def _vector(where: str, value: Any, size: int) -> np.ndarray:
    array = float_array(where, value)
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise InputError(f"{where} must be {size} finite numbers, got {shown(value)}")
    return array


def _waypoints(where: str, value: Any) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(value, list) or not value:
        raise InputError(f"{where} must be a non-empty list of [t, x, y, z]")
    rows = np.array([_vector(f"{where}[{i}]", row, 4) for i, row in enumerate(value)])
    if np.any(np.diff(rows[:, 0]) <= 0):
        raise InputError(f"{where} times must increase strictly, got {shown(rows[:, 0].tolist())}")
    return rows[:, 0], rows[:, 1:]


def parse_obstacle(where: str, raw: dict[str, Any]) -> Obstacle:
    """Validate one ``[[obstacles]]`` table (keys checked by wmm.scenario.scenario)."""
    shape = raw.get("shape")
    if not isinstance(shape, str) or shape not in SHAPES:
        raise InputError(f"{where}.shape: unknown shape {shown(shape)}; use one of "
                         f"{sorted(SHAPES)}")
    if "size" not in raw:
        raise InputError(f"{where}.size is missing")
    size_raw = raw["size"] if isinstance(raw["size"], list) else [raw["size"]]
    size = _vector(f"{where}.size ({shape})", size_raw, SHAPES[shape])
    if np.any(size <= 0):
        raise InputError(f"{where}.size must be positive, got {size.tolist()}")
    if ("waypoints" in raw) == ("position" in raw):
        raise InputError(f"{where}: give either position (with optional velocity) or waypoints")
    if "waypoints" in raw:
        if "velocity" in raw:
            raise InputError(f"{where}: velocity and waypoints exclude each other")
        times, points = _waypoints(f"{where}.waypoints", raw["waypoints"])
    else:
        times, points = np.zeros(1), _vector(f"{where}.position", raw["position"], 3)[None, :]
    drift = _vector(f"{where}.velocity", raw.get("velocity", [0.0, 0.0, 0.0]), 3)
    yaw = float(_vector(f"{where}.yaw", [raw.get("yaw", 0.0)], 1)[0])
    return Obstacle(shape, tuple(map(float, size)), math.radians(yaw), times, points, drift)


def parse_world(raw: Sequence[dict[str, Any]], origin: str) -> World:
    """Validate the ``[[obstacles]]`` list of a scenario."""
    if not isinstance(raw, list):
        raise InputError(f"{origin}: obstacles must be an array of tables ([[obstacles]])")
    return World(tuple(parse_obstacle(f"{origin}: obstacles[{i}]", entry)
                       for i, entry in enumerate(raw)))
