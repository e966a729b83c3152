"""Obstacles in the viewer: one wmm.viewer.scene.Shape per obstacle, posed at the sample times.

A static obstacle gets its one pose; a moving one a 4×4 pose per sample t_k (p(t_k), yaw),
which the live view and replay.html follow sample by sample.
"""

from __future__ import annotations

import numpy as np

from wmm.viewer.scene import Shape
from wmm.world.obstacles import World

OBSTACLE_COLOR = (0.55, 0.55, 0.6, 0.75)


def obstacle_shapes(world: World, t: np.ndarray) -> list[Shape]:
    """The world's obstacles as viewer shapes over the sample times ``t``."""
    return [Shape(f"obstacle{i}", obstacle.shape, obstacle.size,
                  np.array([obstacle.placement(tk).homogeneous for tk in t]) if obstacle.moving
                  else obstacle.placement(0.0).homogeneous, OBSTACLE_COLOR)
            for i, obstacle in enumerate(world.obstacles)]
