"""The ground contact in the viewer: the support polygon under the platform and the ZMP.

The polygon (wmm.model.support) is drawn as one thin box per edge on the floor, moving with the
platform; the zero-moment point (results array ``zmp``, wmm.dynamics.contact) as a small ball
on the floor — outside the polygon the robot tips over. A sample without a ZMP (F_z ≤ 0, or
not finite) shows it under C.
"""

from __future__ import annotations

import math

import numpy as np

from wmm.model.robot import Robot
from wmm.viewer.scene import Shape

POLYGON_COLOR = (0.17, 0.63, 0.17, 0.9)
ZMP_COLOR = (0.85, 0.1, 0.75, 0.95)
EDGE_WIDTH, EDGE_HEIGHT, ZMP_RADIUS = 0.012, 0.004, 0.03
"""m: the edges' width and height, the ZMP ball's radius."""


def _planar_pose(x: np.ndarray, y: np.ndarray, yaw: np.ndarray, z: float) -> np.ndarray:
    """n × 4 × 4 poses at (x_k, y_k, z) turned by yaw_k about z."""
    poses = np.zeros((len(x), 4, 4))
    c, s = np.cos(yaw), np.sin(yaw)
    poses[:, 0, 0], poses[:, 0, 1], poses[:, 1, 0], poses[:, 1, 1] = c, -s, s, c
    poses[:, 2, 2] = poses[:, 3, 3] = 1.0
    poses[:, 0, 3], poses[:, 1, 3], poses[:, 2, 3] = x, y, z
    return poses


def contact_shapes(robot: Robot, arrays: dict[str, np.ndarray]) -> list[Shape]:
    """The polygon's edges and the ZMP as shapes over the run's samples (none without them)."""
    support = robot.support
    if support is None or "zmp" not in arrays:
        return []
    q = arrays["q"]
    z = support.floor + EDGE_HEIGHT / 2
    shapes = []
    corners = support.hull
    for k, (start, end) in enumerate(zip(corners, np.roll(corners, -1, axis=0), strict=True)):
        middle, direction = (start + end) / 2, end - start
        heading = q[:, 2] + math.atan2(direction[1], direction[0])
        c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
        x = q[:, 0] + c * middle[0] - s * middle[1]
        y = q[:, 1] + s * middle[0] + c * middle[1]
        shapes.append(Shape(f"support_edge{k}", "box",
                            (float(np.linalg.norm(direction)), EDGE_WIDTH, EDGE_HEIGHT),
                            _planar_pose(x, y, heading, z), POLYGON_COLOR))
    zmp = np.where(np.isfinite(arrays["zmp"]), arrays["zmp"], q[:, :2])
    shapes.append(Shape("zmp", "sphere", (ZMP_RADIUS,),
                        _planar_pose(zmp[:, 0], zmp[:, 1], np.zeros(len(q)), support.floor),
                        ZMP_COLOR))
    return shapes
