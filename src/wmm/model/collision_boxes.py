"""Mesh collision geometry replaced by boxes that contain it (``[collision] meshes = "box"``).

Why: coal's distance between a triangle mesh (a BVH of a few hundred to a few thousand
triangles) and an obstacle costs 0.3–1 ms per pair; between two primitives ~1 µs. A robot with
mesh collision links (TIAGo Pro, the UR5 mounts) pays this at every state of the obstacle APF,
the distance barriers and the planner (wmm.world.proximity).

The box. For a mesh geometry g (coal BVH or convex hull) with vertices v_i expressed in g's own
frame G (coal has applied the URDF's mesh scale when loading them), the axis-aligned bounding
box in G::

    lo = min_i v_i,  hi = max_i v_i   (componentwise),  c = (lo + hi) / 2,  h = (hi − lo) / 2

is a ``coal.Box`` of half-sides h placed at ᴶM_G · (I, c) on g's parent joint J. It contains
every vertex, hence the mesh (its triangles are convex hulls of vertices). So for any obstacle
O, ρ(box, O) ≤ ρ(mesh, O): the distances are conservative. And since the mesh lies in the box,
every point of the box is within its diagonal 2‖h‖ of the mesh: ρ(mesh, O) ≤ ρ(box, O) + 2‖h‖.
(The half-diagonal ‖h‖ bounds this only for meshes that fill their box: a mesh made of two
small parts at opposite corners leaves the other corners farther than ‖h‖ from it.)

Axis-aligned in G, not the oriented (principal axes) box: the URDF's collision meshes are
mostly modelled along their link's axes, where the axis-aligned box is already tight, and it
needs no choice of axes. Primitive shapes (boxes, cylinders, spheres, capsules) are kept.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

MESH_KINDS = ("mesh", "box")
"""The values of the description key ``[collision] meshes``."""


def _vertices(shape: coal.CollisionGeometry) -> np.ndarray | None:
    """The mesh's vertices in its own frame (n × 3), None for a primitive shape."""
    if isinstance(shape, coal.BVHModelBase):
        return np.asarray(shape.vertices())
    if isinstance(shape, coal.ConvexBase):
        return np.asarray(shape.points())
    return None


def bounding_box(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre c and half-sides h of the vertices' axis-aligned bounding box."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    return (lo + hi) / 2.0, (hi - lo) / 2.0


def replace_meshes(geometry: pin.GeometryModel) -> int:
    """Replace, in place, every mesh geometry by its bounding box (above); the count replaced."""
    replaced = 0
    for obj in geometry.geometryObjects:
        vertices = _vertices(obj.geometry)
        if vertices is None:
            continue
        centre, half = bounding_box(vertices)
        obj.geometry = coal.Box(*(2.0 * half))
        obj.placement = obj.placement * pin.SE3(np.eye(3), centre)
        obj.meshPath, obj.meshScale = "BOX", np.ones(3)
        replaced += 1
    return replaced
