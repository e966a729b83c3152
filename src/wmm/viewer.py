"""Showing a Robot in meshcat: live in the browser, or as one self-contained replay.html.

The robot is drawn from its URDF visuals by Pinocchio's ``MeshcatVisualizer``; with it the goal
X_d = [x, y, z, φ] (a sphere at the goal position, an arrow along the goal heading φ_d), the
platform's heading (an arrow along the platform's x axis), the end-effector trail (the points
p_A(q(t)) of the task map X(q), eq. 5, first three rows) and the base trail (the platform
origin, drawn on the floor), plus any extra :class:`Shape` (obstacles, with poses over time).

The meshcat server (wmm.meshcat_server) is bound to 127.0.0.1 only. The live view paces
itself to the simulation clock: the sample at time t is drawn at wall time t / speed after the
first (at most 30 frames per second). The replay is a meshcat animation (at most 30 frames per
second of playback, runs longer than 45 s compressed to 45 s) exported
with meshcat's static HTML: the viewer's JavaScript and every scene command are inlined, so the
file plays offline with no server and no network.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation
from meshcat.visualizer import srcdoc_escape
from pinocchio.visualize import MeshcatVisualizer

from wmm.errors import InputError
from wmm.files.atomic import write_text_atomic
from wmm.meshcat_server import DEFAULT_PORT, LOCALHOST, MeshcatServer
from wmm.model.robot import Robot

MAX_FPS = 30.0
REPLAY_SECONDS = 45.0
TRAIL_CHUNKS = 100
"""The replay reveals each trail in this many pieces (meshcat animates poses and visibility)."""
LIVE_CHUNK = 100
"""Points per live trail piece: only the newest piece is re-sent on each frame."""

ROOT, ROBOT, GOAL, HEADING, TRAILS, SHAPES = "wmm", "robot", "goal", "heading", "trails", "shapes"
EE_COLOR, BASE_COLOR, GOAL_COLOR, HEADING_COLOR = 0xD62728, 0x1F77B4, 0x2CA02C, 0xFF7F0E


# ---- what is drawn ------------------------------------------------------------------------

SHAPE_SIZES = {"sphere": 1, "box": 3, "cylinder": 2}
"""How many size values each Shape kind takes."""


@dataclass(frozen=True)
class Shape:
    """Extra geometry: a sphere (size = (radius,)), a box (size = (lx, ly, lz)) or a cylinder
    along its z axis (size = (radius, length)); ``poses`` is one 4×4 pose or one per sample of
    the run (n×4×4, at the result's sample times)."""

    name: str
    kind: str
    size: tuple[float, ...]
    poses: np.ndarray
    color: tuple[float, float, float, float] = (0.5, 0.5, 0.5, 0.8)

    def __post_init__(self) -> None:
        if self.kind not in SHAPE_SIZES:
            raise InputError(f"shape '{self.name}': unknown kind '{self.kind}'; "
                             f"use one of {sorted(SHAPE_SIZES)}")
        if len(self.size) != SHAPE_SIZES[self.kind] or not all(
                math.isfinite(s) and s > 0 for s in self.size):
            raise InputError(f"shape '{self.name}': a {self.kind} needs "
                             f"{SHAPE_SIZES[self.kind]} positive size value(s), got {self.size}")
        poses = np.asarray(self.poses, dtype=float)
        if poses.shape[-2:] != (4, 4) or poses.ndim not in (2, 3) or not np.isfinite(poses).all():
            raise InputError(f"shape '{self.name}': poses must be a finite 4×4 or n×4×4 array")
        object.__setattr__(self, "poses", poses)

    @property
    def moves(self) -> bool:
        return self.poses.ndim == 3

    def pose(self, index: int) -> np.ndarray:
        """The pose at sample ``index`` (the last one after the poses end)."""
        return self.poses[min(index, len(self.poses) - 1)] if self.moves else self.poses

    def geometry(self) -> mg.Geometry:
        if self.kind == "sphere":
            return mg.Sphere(self.size[0])
        if self.kind == "box":
            return mg.Box(self.size)
        return mg.Cylinder(self.size[1], self.size[0])

    def material(self) -> mg.Material:
        r, g, b, a = self.color
        color = (int(255 * r) << 16) | (int(255 * g) << 8) | int(255 * b)
        return mg.MeshLambertMaterial(color=color, opacity=a, transparent=a < 1)


_CYLINDER_TO_Z = pin.SE3(pin.utils.rotate("x", np.pi / 2), np.zeros(3)).homogeneous
"""three.js cylinders are along y; a Shape's cylinder is along z."""


def _translation(p: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _yaw_pose(p: Sequence[float], yaw: float) -> np.ndarray:
    T = _translation(p)
    T[:3, :3] = pin.utils.rotate("z", yaw)
    return T


def _draw_arrow(node: meshcat.Visualizer, length: float, radius: float, color: int) -> None:
    """An arrow from the node's origin along its x axis."""
    material = mg.MeshLambertMaterial(color=color)
    head = 0.25 * length
    along_x = pin.SE3(pin.utils.rotate("z", -np.pi / 2), np.zeros(3)).homogeneous
    node["shaft"].set_object(mg.Cylinder(length - head, radius), material)
    node["shaft"].set_transform(_translation([(length - head) / 2, 0, 0]) @ along_x)
    node["head"].set_object(mg.Cylinder(head, radiusTop=0.0, radiusBottom=2.5 * radius), material)
    node["head"].set_transform(_translation([length - head / 2, 0, 0]) @ along_x)


def _line(points: np.ndarray, color: int) -> mg.Line:
    return mg.Line(mg.PointsGeometry(points.T.astype(np.float32)),
                   mg.LineBasicMaterial(color=color, linewidth=2))


@dataclass
class Trajectory:
    """A finished run's samples: times t, configurations q (from results.npz) and the goal."""

    t: np.ndarray
    q: np.ndarray
    goal: np.ndarray | None = None

    @classmethod
    def load(cls, folder: str | Path) -> Trajectory:
        """Read results.npz and the goal from summary.json."""
        folder = Path(folder)
        try:
            with np.load(folder / "results.npz") as arrays:
                t, q = arrays["t"], arrays["q"]
            goal = json.loads((folder / "summary.json").read_text())["goal_X"]
        except (OSError, KeyError, ValueError) as exc:
            raise InputError(f"{folder}: not a finished wmm run ({exc})") from None
        return cls(t, q, np.array(goal, dtype=float))


class RobotScene:
    """The robot and its drawings on one meshcat visualizer.

    ``ee_frame`` and ``platform_joint`` (Pinocchio ids) enable the trails and the heading
    arrow; :meth:`of` takes them from a :class:`Robot`.
    """

    def __init__(self, model: pin.Model, visual_model: pin.GeometryModel,
                 visualizer: meshcat.Visualizer, ee_frame: int | None = None,
                 platform_joint: int | None = None):
        self.model, self.vis = model, visualizer[ROOT]
        self.ee_frame, self.platform_joint = ee_frame, platform_joint
        self.pin_viz = MeshcatVisualizer(model, None, visual_model)
        self.pin_viz.initViewer(viewer=self.vis)
        self.pin_viz.loadViewerModel(rootNodeName=ROBOT)
        self.shapes: list[Shape] = []
        self.floor = 0.0

    @classmethod
    def of(cls, robot: Robot, visualizer: meshcat.Visualizer) -> RobotScene:
        return cls(robot.model, robot.visual_model, visualizer, robot.ee_id,
                   robot.model.getJointId(robot.base.yaw_joint))

    # -- geometry of a configuration --

    def ee_point(self, q: np.ndarray) -> np.ndarray:
        data = self.pin_viz.data
        pin.framesForwardKinematics(self.model, data, q)
        return data.oMf[self.ee_frame].translation.copy()

    def platform_pose(self, q: np.ndarray) -> pin.SE3:
        pin.forwardKinematics(self.model, self.pin_viz.data, q)
        return self.pin_viz.data.oMi[self.platform_joint].copy()

    def geometry_corners(self, q: np.ndarray) -> np.ndarray:
        """The corners of every visual's bounding box at q (framing and the floor height)."""
        viz = self.pin_viz
        pin.forwardKinematics(self.model, viz.data, q)
        pin.updateGeometryPlacements(self.model, viz.data, viz.visual_model, viz.visual_data)
        corners = []
        for index, obj in enumerate(viz.visual_model.geometryObjects):
            obj.geometry.computeLocalAABB()
            box = obj.geometry.aabb_local
            local = np.array([[x, y, z] for x in (box.min_[0], box.max_[0])
                              for y in (box.min_[1], box.max_[1])
                              for z in (box.min_[2], box.max_[2])]) * obj.meshScale
            M = viz.visual_data.oMg[index]
            corners.append(local @ M.rotation.T + M.translation)
        return np.vstack(corners) if corners else np.zeros((1, 3))

    # -- drawing --

    def draw(self, q0: np.ndarray, goal: np.ndarray | None = None,
             shapes: Iterable[Shape] = (), frame: np.ndarray | None = None) -> None:
        """Draw the static elements, place everything at q0 and point the camera at the
        robot, the goal and ``frame`` (extra points to keep in view)."""
        corners = self.geometry_corners(q0)
        self.floor = float(corners[:, 2].min())
        points = [corners]
        if goal is not None:
            self.draw_goal(goal)
            points.append(goal[None, :3])
        if frame is not None:
            points.append(frame)
        if self.platform_joint is not None:
            _draw_arrow(self.vis[HEADING], 0.8, 0.03, HEADING_COLOR)
        self.draw_shapes(shapes)
        self.place(self.vis, q0, 0)
        self.frame_camera(np.vstack(points))

    def draw_goal(self, goal: np.ndarray) -> None:
        """The goal position (a translucent sphere) and heading φ_d (an arrow)."""
        node = self.vis[GOAL]
        node.set_transform(_yaw_pose(goal[:3].tolist(), float(goal[3])))
        node["position"].set_object(mg.Sphere(0.1), mg.MeshLambertMaterial(
            color=GOAL_COLOR, opacity=0.5, transparent=True))
        _draw_arrow(node["heading"], 0.6, 0.02, GOAL_COLOR)

    def draw_shapes(self, shapes: Iterable[Shape]) -> None:
        """Add extra geometry (obstacles); moving shapes follow the sample index in place()."""
        for shape in shapes:
            node = self.vis[SHAPES][shape.name]
            inner = node["geometry"]
            inner.set_object(shape.geometry(), shape.material())
            if shape.kind == "cylinder":
                inner.set_transform(_CYLINDER_TO_Z)
            node.set_transform(shape.pose(0))
            self.shapes.append(shape)

    def place(self, target: Any, q: np.ndarray, index: int) -> None:
        """Set every moving pose for configuration q (sample ``index``) on ``target``: the
        visualizer, or one frame of an animation (meshcat.animation.AnimationFrameVisualizer)."""
        self.pin_viz.viewer = target
        try:
            self.pin_viz.display(q)
        finally:
            self.pin_viz.viewer = self.vis
        if self.platform_joint is not None:
            M = self.platform_pose(q)
            target[HEADING].set_transform(
                _yaw_pose(M.translation + np.array([0, 0, 0.05]), math.atan2(M.rotation[1, 0],
                                                                   M.rotation[0, 0])))
        for shape in self.shapes:
            if shape.moves:
                target[SHAPES][shape.name].set_transform(shape.pose(index))

    def trail_points(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The end-effector point and the base point on the floor, for configuration q."""
        base = self.platform_pose(q).translation.copy()
        base[2] = self.floor + 0.005
        return self.ee_point(q), base

    def frame_camera(self, points: np.ndarray) -> None:
        """Aim the camera at the points' bounding box, from the front right and above.

        meshcat 0.3's camera always looks at the world origin, so the scene's root node is
        shifted to put the box's center there (the grid and the axes move with the scene).
        """
        low, high = points.min(axis=0), points.max(axis=0)
        center, radius = (low + high) / 2, max(0.5 * float(np.linalg.norm(high - low)), 0.5)
        shift = _translation(-center)
        self.vis.set_transform(shift)
        self.vis["/Axes"].set_transform(shift)
        self.vis["/Grid"].set_transform(shift @ _translation([center[0], center[1], self.floor]))
        offset = 1.35 * radius * np.array([0.55, -0.7, 0.45]) / np.linalg.norm([0.55, -0.7, 0.45])
        # the camera sits in meshcat's y-up frame: (x, y, z) is (x, z, -y) there
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [offset[0], offset[2], -offset[1]])
        self.pin_viz.setBackgroundColor("gray")


# ---- live ---------------------------------------------------------------------------------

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
            self.node[str(self.pieces)].set_object(_line(np.array(self.points), self.color))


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


# ---- replay -------------------------------------------------------------------------------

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
               f'trail, green: goal and heading, orange: platform heading. Replay: Open '
               f'Controls → Animations → play.</div>')
    return html.replace("</body>", caption + "</body>", 1)


def _animated_trail(node: Any, animation: Animation, points: np.ndarray, color: int) -> None:
    """The trail in pieces, each shown from the frame where it ends."""
    edges = np.unique(np.linspace(0, len(points) - 1, min(TRAIL_CHUNKS, len(points)) + 1)
                      .round().astype(int))
    for piece, (start, end) in enumerate(itertools.pairwise(edges)):
        node[str(piece)].set_object(_line(points[start:end + 1], color))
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


def urdf_scene(path: str | Path, port: int | None = None) -> tuple[MeshcatServer, RobotScene]:
    """A URDF (any robot, no base description needed) at its neutral pose on a live server."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such URDF file")
    try:
        model, _, visual = pin.buildModelsFromUrdf(str(path), str(path.parent))
    except (ValueError, RuntimeError) as exc:
        raise InputError(f"{path}: malformed URDF ({str(exc).splitlines()[0]})") from None
    server = MeshcatServer(port)
    scene = RobotScene(model, visual, server.visualizer)
    scene.draw(pin.neutral(model))
    return server, scene


# ---- command line -------------------------------------------------------------------------

def announce(url: str, note: str | None) -> None:
    """Tell the user where the viewer is (and why its port is not the one asked for)."""
    if note:
        print(f"meshcat viewer: {note}", flush=True)
    print(f"meshcat viewer: open {url} in a browser", flush=True)


def wait_for_ctrl_c() -> None:
    print("meshcat viewer: serving until Ctrl-C", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        while True:
            time.sleep(3600)


def run_view(args: Any) -> int:
    """``wmm view``: replay a finished run live, or show a URDF at its neutral pose."""
    from wmm.model.robot import load_paper_robot

    if (args.results is None) == (args.urdf is None):
        raise InputError("wmm view needs a results folder or --urdf FILE (not both)")
    if args.urdf is not None:
        server, _ = urdf_scene(args.urdf, args.port)
        announce(server.url, server.note)
        wait_for_ctrl_c()
        server.close()
        return 0
    run = Trajectory.load(args.results)
    robot = Robot.from_config(args.robot) if args.robot else load_paper_robot()
    if run.q.shape[1] != robot.nq:
        raise InputError(f"{args.results}: q has {run.q.shape[1]} columns but the robot has "
                         f"{robot.nq} joints (use --robot)")
    viewer = LiveViewer(robot, run.q[0], run.goal, port=args.port,
                        speed=1.0 if args.speed is None else args.speed)
    announce(viewer.url, viewer.note)
    try:
        viewer.replay(run)
        wait_for_ctrl_c()
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
    return 0


def register(sub: Any) -> None:
    """Add ``wmm view`` to the command line (wmm.cli.COMMANDS)."""
    p = sub.add_parser("view", help="replay a finished run, or show a URDF, in the browser")
    p.add_argument("results", nargs="?", help="a results folder written by wmm simulate")
    p.add_argument("--urdf", help="show this URDF at its neutral pose instead")
    p.add_argument("--robot", help="the run's robot: tiago, paper or a description TOML "
                   "(default: the paper's robot)")
    add_view_options(p)
    p.set_defaults(run=run_view)


def add_view_options(p: Any) -> None:
    """--port and --speed (shared by wmm view and wmm simulate --view)."""
    p.add_argument("--port", type=int, default=None,
                   help=f"web port on {LOCALHOST} (default {DEFAULT_PORT} or the next free one)")
    p.add_argument("--speed", type=float, default=None,
                   help="playback speed-up over real time (default 1)")


def live_from_args(args: Any, robot: Robot, q0: np.ndarray, goal: np.ndarray,
                   shapes: Iterable[Shape] = ()) -> LiveViewer | None:
    """``wmm simulate --view [--port N] [--speed X]``: the live viewer, started before the run."""
    if not args.view:
        if args.port is not None or args.speed is not None:
            raise InputError("--port and --speed need --view")
        return None
    viewer = LiveViewer(robot, q0, goal, shapes, port=args.port,
                        speed=1.0 if args.speed is None else args.speed)
    announce(viewer.url, viewer.note)
    return viewer


def close_live(viewer: LiveViewer | None, final_q: np.ndarray | None = None) -> None:
    """Show ``final_q`` (the last sample, which frame skipping may have dropped), then close
    the live view, if any. Results on disk are untouched."""
    if viewer is None:
        return
    if final_q is not None:
        viewer.show(final_q)
    viewer.close()
