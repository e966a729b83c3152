"""replay.html: a run as one self-contained meshcat animation.

At most MAX_FPS frames per second of playback; runs longer than REPLAY_SECONDS are compressed to
it. Exported with meshcat's static HTML: the viewer's JavaScript and every scene command are
inlined, so the file plays offline with no server and no network.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from meshcat.animation import Animation
from meshcat.visualizer import srcdoc_escape

from wmm.files.atomic import write_text_atomic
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

REPLAY_SECONDS = 45.0
TRAIL_CHUNKS = 100
"""The replay reveals each trail in this many pieces (meshcat animates poses and visibility)."""

def replay_schedule(t: np.ndarray, seconds: float = REPLAY_SECONDS,
                    fps: float = MAX_FPS) -> tuple[np.ndarray, float]:
    """The sample index shown at each animation frame, and the speed-up (sim s per real s).

    Runs up to ``seconds`` long play in real time, longer ones are compressed to ``seconds``;
    each frame shows the sample nearest its time, the last frame the last sample.
    """
    span = float(t[-1] - t[0])
    speed = max(1.0, span / seconds)
    frames = max(1, math.ceil(span / speed * fps)) + 1
    times = np.minimum(t[0] + np.arange(frames) * speed / fps, t[-1])
    return np.rint(np.interp(times, t, np.arange(len(t)))).astype(int), speed


def replay_html(robot: Robot, run: Trajectory, shapes: Iterable[Shape] = (),
                seconds: float = REPLAY_SECONDS, fps: float = MAX_FPS) -> str:
    """The run as a meshcat animation in one self-contained HTML page."""
    indices, speed = replay_schedule(run.t, seconds, fps)
    with MeshcatServer(port=0) as server:
        scene = RobotScene.of(robot, server.visualizer)
        trails = np.array([scene.trail_points(run.q[i]) for i in indices])  # frames × 2 × 3
        scene.draw(run.q[0], run.goal, shapes, frame=trails.reshape(-1, 3))
        if run.plan is not None:
            scene.draw_plan(run.plan)
        trails[:, 1, 2] = scene.floor + 0.005
        animation = Animation(default_framerate=fps)
        for frame, index in enumerate(indices):
            scene.place(animation.at_frame(scene.vis, frame), run.q[index], int(index))
        for column, (name, color) in enumerate((("ee", EE_COLOR), ("base", BASE_COLOR))):
            _animated_trail(scene.vis[TRAILS][name], animation, trails[:, column], color)
        server.visualizer.set_animation(animation, play=True, repetitions=1)
        html = server.visualizer.static_html()
    caption = (f'<div style="position:absolute;left:10px;bottom:10px;font:14px sans-serif;'
               f'color:#222">wmm replay: t = {run.t[0]:g} to '
               f'{run.t[-1]:g} s at {speed:.3g}× speed. Red: end-effector trail, blue: base '
               f'trail, green: goal and heading, orange: platform heading'
               f'{", pale: the planned paths" if run.plan is not None else ""}. Replay: Open '
               f'Controls → Animations → play.</div>')
    return html.replace("</body>", caption + "</body>", 1)


def _animated_trail(node: Any, animation: Animation, points: np.ndarray, color: int) -> None:
    """The trail in pieces, each shown from the frame where it ends."""
    edges = np.unique(np.linspace(0, len(points) - 1, min(TRAIL_CHUNKS, len(points)) + 1)
                      .round().astype(int))
    for piece, (start, end) in enumerate(itertools.pairwise(edges)):
        node[str(piece)].set_object(line_geometry(points[start:end + 1], color))
        for frame, visible in ((0, False), (int(end), True)):
            with animation.at_frame(node, frame) as frame_node:
                frame_node[str(piece)].set_property("visible", "boolean", visible)


def write_replay(folder: str | Path, robot: Robot, run: Trajectory,
                 shapes: Iterable[Shape] = ()) -> Path:
    """Write ``folder/replay.html`` atomically; return its path."""
    return write_text_atomic(Path(folder) / "replay.html", replay_html(robot, run, shapes))


def notebook_replay(html: str, height: int = 500) -> Any:
    """A replay page (replay_html, or replay.html's text) inline in a notebook cell."""
    from IPython.display import HTML

    return HTML(f'<div style="height:{height}px;width:100%;resize:both;overflow:hidden">'
                f'<iframe srcdoc="{srcdoc_escape(html)}" style="width:100%;height:100%;'
                f'border:none"></iframe></div>')
