"""Showing a Robot in meshcat: live in the browser, or as one self-contained replay.html.

The meshcat server (wmm.viewer.server) is bound to 127.0.0.1 only.
"""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from wmm.errors import InputError, shown
from wmm.files.paths import given_path
from wmm.model.robot import Robot

MAX_FPS = 30.0

ROOT, ROBOT, GOAL, HEADING, TRAILS, SHAPES = "wmm", "robot", "goal", "heading", "trails", "shapes"
PLAN, PLAN_EE_COLOR, PLAN_BASE_COLOR = "plan", 0xF4A6A6, 0x9ECAE9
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
                             f"{SHAPE_SIZES[self.kind]} positive size value(s), got "
                             f"{shown(self.size)}")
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


def line_geometry(points: np.ndarray, color: int) -> mg.Line:
    return mg.Line(mg.PointsGeometry(points.T.astype(np.float32)),
                   mg.LineBasicMaterial(color=color, linewidth=2))


@dataclass
class Trajectory:
    """A finished run's samples: times t, configurations q (from results.npz) and the goal;
    for a planned run also the planned configurations (drawn as the planned paths)."""

    t: np.ndarray
    q: np.ndarray
    goal: np.ndarray | None = None
    plan: np.ndarray | None = None

    @classmethod
    def load(cls, folder: str | Path) -> Trajectory:
        """Read results.npz and the goal from summary.json; a missing, truncated or corrupt
        file, a missing array or a malformed one is an InputError."""
        folder = given_path(folder, "results folder")
        try:
            with np.load(folder / "results.npz", allow_pickle=False) as arrays:
                t, q = np.asarray(arrays["t"], dtype=float), np.asarray(arrays["q"], dtype=float)
            goal = np.asarray(json.loads((folder / "summary.json").read_bytes())["goal_X"],
                              dtype=float)
        except (OSError, KeyError, ValueError, TypeError, EOFError, zipfile.BadZipFile,
                zlib.error) as exc:
            reason = shown(str(exc), 120, quoted=False)
            raise InputError(f"{folder}: not a finished wmm run ({reason})") from None
        if not (t.ndim == 1 and len(t) and q.ndim == 2 and len(q) == len(t) and goal.shape == (4,)
                and np.isfinite(t).all() and np.isfinite(q).all() and np.isfinite(goal).all()
                and np.all(np.diff(t) >= 0)):
            raise InputError(f"{folder}: not a finished wmm run (t {t.shape}, q {q.shape}, goal_X "
                             f"{goal.shape}: not a sampled run with finite values)")
        return cls(t, q, goal)


class RobotScene:
    """The robot and its drawings on one meshcat visualizer.

    ``ee_frame`` and ``platform_joint`` (Pinocchio ids) enable the trails and the heading
    arrow; :meth:`of` takes them from a :class:`Robot`. ``floor``: the floor's height
    (``Robot.floor_height``, from the wheel contacts); None: the lowest visual point at q0.
    """

    def __init__(self, model: pin.Model, visual_model: pin.GeometryModel,
                 visualizer: meshcat.Visualizer, ee_frame: int | None = None,
                 platform_joint: int | None = None, floor: float | None = None):
        self.model, self.vis = model, visualizer[ROOT]
        self.ee_frame, self.platform_joint = ee_frame, platform_joint
        self.pin_viz = MeshcatVisualizer(model, None, visual_model)
        self.pin_viz.initViewer(viewer=self.vis)
        self.pin_viz.loadViewerModel(rootNodeName=ROBOT)
        self.shapes: list[Shape] = []
        self.floor = 0.0 if floor is None else floor
        self._floor_given = floor is not None

    @classmethod
    def of(cls, robot: Robot, visualizer: meshcat.Visualizer) -> RobotScene:
        return cls(robot.model, robot.visual_model, visualizer, robot.ee_id,
                   robot.model.getJointId(robot.base.yaw_joint), robot.floor_height)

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
        if not self._floor_given:  # a bare URDF: its lowest visual point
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

    def draw_plan(self, plan: np.ndarray) -> None:
        """The planned paths of the end effector and of the base (on the floor), thin and pale."""
        points = np.array([self.trail_points(q) for q in plan])
        for column, (name, color) in enumerate((("ee", PLAN_EE_COLOR), ("base", PLAN_BASE_COLOR))):
            self.vis[PLAN][name].set_object(line_geometry(points[:, column], color))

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
