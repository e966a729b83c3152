"""The robot's surroundings and how a run went among them.

- :mod:`wmm.world.obstacles`: spheres, boxes and vertical cylinders, static or moving, and the
  ``[[obstacles]]`` scenario section;
- :mod:`wmm.world.proximity`: distances between the robot's collision bodies and the
  obstacles (coal, or the compiled GJK for primitive bodies), with witness-point Jacobians;
- :mod:`wmm.world.convex_distance`: the compiled GJK distance of box, cylinder and sphere pairs;
- :mod:`wmm.world.outcome`: clearance, stagnation and the outcome written to summary.json.

May import :mod:`wmm.model` and :mod:`wmm.files` (docs/architecture.md).
"""

from wmm.world.obstacles import Obstacle, World

__all__ = ["Obstacle", "World"]
