"""The live view: a Robot in the browser while it simulates, or a finished run streamed again.

The view paces itself to the simulation clock: the sample at time t is drawn at wall time
t / speed after the first (at most MAX_FPS frames per second); only the newest trail piece is
re-sent on each frame.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wmm.errors import InputError
from wmm.model.robot import Robot
from wmm.viewer.scene import (
    BASE_COLOR,
    EE_COLOR,
    MAX_FPS,
    TRAILS,
    RobotScene,
    Shape,
    Trajectory,
    line_geometry,
)
from wmm.viewer.server import MeshcatServer

LIVE_CHUNK = 100
"""Points per live trail piece: only the newest piece is re-sent on each frame."""

@dataclass
class _LiveTrail:
    """A growing trail: finished pieces stay, the newest piece is re-sent on each frame."""

    node: Any
    color: int
    pieces: int = 0
    points: list[np.ndarray] = field(default_factory=list)

    def add(self, point: np.ndarray) -> None:
        self.points.append(point)
        if len(self.points) > LIVE_CHUNK:
            self.flush()
            self.pieces, self.points = self.pieces + 1, self.points[-1:]

    def flush(self) -> None:
        if len(self.points) > 1:
            self.node[str(self.pieces)].set_object(line_geometry(np.array(self.points), self.color))


class LiveViewer:
    """A Robot in the browser, served from 127.0.0.1; streams a running simulation when used
    as simulate(..., on_sample=viewer), or replays a finished run with :meth:`replay`."""

    def __init__(self, robot: Robot, q0: np.ndarray, goal: np.ndarray | None = None,
                 shapes: Iterable[Shape] = (), port: int | None = None, speed: float = 1.0):
        if not (math.isfinite(speed) and speed > 0):
            raise InputError(f"speed must be a positive number, got {speed}")
        self.speed = speed
        self.server = MeshcatServer(port)
        self.url, self.note = self.server.url, self.server.note
        self.scene = RobotScene.of(robot, self.server.visualizer)
        self.scene.draw(np.asarray(q0, dtype=float), goal, shapes)
        self._trails = (_LiveTrail(self.scene.vis[TRAILS]["ee"], EE_COLOR),
                        _LiveTrail(self.scene.vis[TRAILS]["base"], BASE_COLOR))
        self._clock: tuple[float, float] | None = None
        self._last_frame = -math.inf
        self._index = 0

    def __call__(self, t: float, q: np.ndarray) -> None:
        """Draw the sample (t, q) at its wall-clock time (skipping frames beyond 30 per s)."""
        for trail, point in zip(self._trails, self.scene.trail_points(q), strict=True):
            trail.add(point)
        if self._clock is None:
            self._clock = (t, time.monotonic())
        due = self._clock[1] + (t - self._clock[0]) / self.speed
        if due - self._last_frame >= 1 / MAX_FPS:
            time.sleep(max(0.0, due - time.monotonic()))
            self.show(q)
            self._last_frame = due
        self._index += 1

    def show(self, q: np.ndarray) -> None:
        """Place the robot at q and send the newest trail pieces."""
        self.scene.place(self.scene.vis, q, self._index)
        for trail in self._trails:
            trail.flush()

    def draw_plan(self, plan: np.ndarray) -> None:
        """Draw a planned run's path (configurations q_k) before it runs, as replay.html does."""
        self.scene.draw_plan(plan)

    def replay(self, run: Trajectory) -> None:
        """Stream a finished run at the viewer's speed."""
        for t, q in zip(run.t, run.q, strict=True):
            self(float(t), q)
        self.show(run.q[-1])

    def jupyter_cell(self, height: int = 500) -> Any:
        """The live viewer in a notebook cell (an iframe on the local server)."""
        return self.server.visualizer.jupyter_cell(height)

    def close(self) -> None:
        self.server.close()
