"""Where the robot stands on the ground: its contacts, the support polygon and the floor.

The platform moves in the plane (wmm.model.base), so the contacts sit at fixed points of the
platform frame (origin C, x ahead, y to the left): the two driven wheels touch the floor below
their centres, and each passive support (caster, skid) below its link — a caster's swivel is
taken as locked at its neutral pose, so its contact point does not move. The floor is the plane
z = z_f where the wheels touch: z_f = (wheel centre height) − r, constant as the platform does
not roll or pitch.

A skid-steer or omnidirectional base stands on its wheels alone: its support is their contacts
(``wheel_support``; no casters).

The tyres. The first ``Support.tyres`` contacts are wheels, which take horizontal force from the
ground (the two driven wheels of a differential drive; all four wheels of a skid steer or an
omnidirectional base); the passive supports take none (free casters). A mecanum wheel's ground
force has one direction only, along its roller axis at ``roller_angles`` β_i from the heading
(wmm.model.omni_base); the other tyres take lateral force too (wmm.dynamics.contact).

The passive supports come from the description (``[base] casters = [[x, y], ...]``, m in the
platform frame, wmm.model.description) or, failing that, from the URDF: the links whose name
contains "caster" and that carry no further caster link (a swivel's wheel, not its fork; the
paper URDF's caster ball). Where they came from is a note in Robot.notes.

The support polygon is the convex hull of the contact points. In the platform frame it is
constant: edges e with inward unit normals u_e and offsets c_e, a point p being inside iff
u_e · p ≥ c_e for every edge; the signed distance of p to the edge nearest to it (negative
outside) is min_e (u_e · p − c_e), exact inside and a lower bound of the distance outside.

Normal loads. The ground pushes contact c up with N_c. With the ground wrench reduced to the
point ō on the floor below C (force F, moment n_ō; wmm.dynamics.contact), the vertical force
and the horizontal moments give three linear equations (p_c in the platform frame, R(φ) the
heading)::

    Σ N_c = F_z,   Σ N_c p_c = Rᵀ (−n_ō,y, n_ō,x) =: F_z p_zmp   ⇔   G N = w, G = [1ᵀ; P_xᵀ; P_yᵀ]

(p_zmp is the zero-moment point, the centre of pressure, in the platform frame). Three
contacts not on a line: G is invertible, N = G⁻¹ w exactly (``load_map``; a negative load then
means the ZMP is outside the triangle: the robot tips). More contacts: the problem is
statically indeterminate. The rule: a rigid platform standing on equal one-sided springs, one per
contact. Its deflections are a plane d_c = a + b x_c + c y_c, its loads N_c = k max(d_c, 0), and
that is exactly the KKT system of

    min ½ ‖N‖²  s.t.  G N = w,  N ≥ 0          (N = max(Gᵀμ, 0), μ ∝ (a, b, c))

(``loads``, solved by the primal–dual active-set iteration μ ← (G_A G_Aᵀ)⁻¹ w on the contacts
A = {Gᵀμ > 0}, from the two-sided answer; exact when it stops). While no contact lifts this is
the linear least-norm map Gᵀ (G Gᵀ)⁻¹ w (``load_map``, which the QP's friction rows use,
wmm.control.friction_barrier); a solution with N ≥ 0 exists iff the ZMP is inside the polygon,
and outside it the two-sided loads are kept (some negative: the robot tips).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from wmm.errors import InputError

AXLE_TOLERANCE = 1e-6
"""m: tyres whose x (platform frame) differ by at most this share an axle (Support.axles)."""
CASTER_WORD = "caster"
"""A URDF link whose name contains this word is a passive support (a leaf of its chain)."""


@dataclass(frozen=True)
class Support:
    """The contacts (the tyres, then the passive supports) in the platform frame.

    ``points`` is k × 2 (x, y from C, m); the first ``tyres`` rows are the wheels' contacts
    (right wheel, left wheel for a differential drive).
    """

    names: tuple[str, ...]
    points: np.ndarray
    floor: float
    """z_f: the world height of the floor (where the wheels touch)."""
    tyres: int = 2
    """How many of the contacts, first in ``points``, are tyres (module docstring)."""
    roller_angles: tuple[float, ...] | None = None
    """Mecanum wheels: β_i (rad) per tyre, the only direction of its ground force; None: the
    tyres take lateral force as well."""

    def __post_init__(self) -> None:
        points = np.asarray(self.points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) != len(self.names):
            raise InputError("support points must be one (x, y) per named contact")
        centred = points - points.mean(axis=0)
        if len(points) < 3 or np.linalg.matrix_rank(centred, tol=1e-9) < 2:
            raise InputError(f"the contacts {list(self.names)} do not span a support polygon "
                             "(at least one passive support off the wheel axle is needed: "
                             "[base] casters)")
        if not 1 <= self.tyres <= len(points) or (
                self.roller_angles is not None and len(self.roller_angles) != self.tyres):
            raise InputError(f"a support needs between 1 and {len(points)} tyres, with one roller "
                             f"angle each if any (got {self.tyres} tyres, roller angles "
                             f"{self.roller_angles})")
        points.flags.writeable = False
        object.__setattr__(self, "points", points)

    @cached_property
    def load_map(self) -> np.ndarray:
        """L (k × 3) with N = L w, w = [F_z, F_z p_zmp]: G⁻¹ or Gᵀ (G Gᵀ)⁻¹ (module docstring)."""
        G = np.vstack((np.ones(len(self.points)), self.points.T))
        L = G.T @ np.linalg.inv(G @ G.T)
        L.flags.writeable = False
        return L

    def loads(self, w: np.ndarray) -> np.ndarray:
        """N ≥ 0 for each row of ``w`` (N × 3: [F_z, F_z p_zmp]) by the one-sided-spring rule
        (module docstring); the two-sided loads where the ZMP is outside the polygon."""
        loads = w @ self.load_map.T
        if len(self.points) == 3:  # G invertible: the only split
            return loads
        G = np.vstack((np.ones(len(self.points)), self.points.T))
        normals, offsets = self.edges
        for row in np.flatnonzero((loads < 0).any(axis=1) & (w[:, 0] > 0)):
            if (normals @ (w[row, 1:] / w[row, 0]) - offsets).min() > 0:  # the ZMP inside
                one_sided = _one_sided_loads(G, w[row])
                if one_sided is not None:
                    loads[row] = one_sided
        return loads

    @cached_property
    def hull(self) -> np.ndarray:
        """The polygon's corners, counter-clockwise (platform frame)."""
        from scipy.spatial import ConvexHull

        corners = self.points[ConvexHull(self.points).vertices]
        corners.flags.writeable = False
        return corners

    @cached_property
    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """(u, c): inward unit normals (one row per edge) and offsets, inside ⇔ u p ≥ c."""
        start, end = self.hull, np.roll(self.hull, -1, axis=0)
        direction = end - start
        normals = np.column_stack((-direction[:, 1], direction[:, 0]))
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        offsets = np.einsum("ij,ij->i", normals, start)
        for array in (normals, offsets):
            array.flags.writeable = False
        return normals, offsets

    @cached_property
    def axles(self) -> tuple[tuple[int, ...], ...]:
        """The tyres grouped by their x in the platform frame (equal within AXLE_TOLERANCE),
        rear to front: the tyres of one axle act on one lateral line, so they can trade lateral
        force without changing the ground's moment."""
        order = np.argsort(self.points[:self.tyres, 0], kind="stable")
        groups: list[list[int]] = []
        for index in order:
            if groups and self.points[index, 0] - self.points[groups[-1][0], 0] <= AXLE_TOLERANCE:
                groups[-1].append(int(index))
            else:
                groups.append([int(index)])
        return tuple(tuple(sorted(group)) for group in groups)

    def margin(self, point: np.ndarray) -> float:
        """Signed distance (m) of a platform-frame point to the polygon's nearest edge,
        positive inside."""
        normals, offsets = self.edges
        return float((normals @ point - offsets).min())

    def world_points(self, q: np.ndarray) -> np.ndarray:
        """The contact points in the world (k × 3, on the floor) at the base pose q[:3]; for
        N configurations (N × nq), N × k × 3."""
        return self._to_world(q, self.points)

    def world_polygon(self, q: np.ndarray) -> np.ndarray:
        """The support polygon's corners in the world (counter-clockwise, on the floor), as
        world_points."""
        return self._to_world(q, self.hull)

    def _to_world(self, q: np.ndarray, points: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        poses = np.atleast_2d(q)
        c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
        out = np.empty((len(poses), len(points), 3))
        out[..., 0] = poses[:, :1] + c * points[:, 0] - s * points[:, 1]
        out[..., 1] = poses[:, 1:2] + s * points[:, 0] + c * points[:, 1]
        out[..., 2] = self.floor
        return out[0] if q.ndim == 1 else out


def _one_sided_loads(G: np.ndarray, w: np.ndarray) -> np.ndarray | None:
    """min ½‖N‖² s.t. G N = w, N ≥ 0 by the primal–dual active-set iteration; None when no
    solution exists (the ZMP outside the polygon: the active contacts cannot carry w)."""
    mu = np.linalg.lstsq(G @ G.T, w, rcond=None)[0]
    active = G.T @ mu > 0
    for _ in range(2 * G.shape[1]):
        if active.sum() == 0:
            return None
        part = G[:, active]
        mu = np.linalg.lstsq(part @ part.T, w, rcond=None)[0]
        loads = np.maximum(G.T @ mu, 0.0)
        now = G.T @ mu > 0
        if np.array_equal(now, active):
            residual = G @ loads - w
            scale = max(1.0, float(np.abs(w).max()))
            return loads if np.abs(residual).max() <= 1e-9 * scale else None
        active = now
    return None


def _platform_positions(model: pin.Model, yaw_joint: str, frames: list[str]) -> np.ndarray:
    """Frames' origins at the neutral pose (k × 3): x, y in the platform frame (C, heading),
    z the world height."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    yaw = data.oMi[model.getJointId(yaw_joint)]
    out = np.array([yaw.actInv(data.oMf[model.getFrameId(name)]).translation
                    for name in frames]).reshape(-1, 3)
    out[:, 2] += yaw.translation[2]
    return out


def wheel_support(model: pin.Model, yaw_joint: str, wheel_links: tuple[str, ...],
                  floor: float, roller_angles: tuple[float, ...] | None = None
                  ) -> tuple[Support, str]:
    """The support of a base that stands on its wheels alone (skid steer, omnidirectional):
    the wheel contacts below the wheel centres, all of them tyres (``roller_angles``: mecanum
    wheels'), and the note."""
    points = _platform_positions(model, yaw_joint, list(wheel_links))[:, :2]
    support = Support(wheel_links, points, floor, len(wheel_links), roller_angles)
    corners = ", ".join(f"({x:.4g}, {y:.4g})" for x, y in support.points)
    return support, (f"support: the {len(wheel_links)} wheel contacts at {corners} m (platform "
                     f"frame), floor z = {floor:.4g} m, all of them tyres")


def caster_links(xml: object) -> list[str]:
    """The URDF's passive supports: links named '*caster*' that are the parent of no other
    caster link (the wheel of a swivel caster, not its fork)."""
    links: dict[str, list[str]] = {}
    for joint in xml.xpath("/robot/joint"):  # type: ignore[attr-defined]
        links.setdefault(str(joint.find("parent").get("link")), []).append(
            str(joint.find("child").get("link")))
    children = [child for group in links.values() for child in group]
    return [link for link in children if CASTER_WORD in link.lower() and not any(
        CASTER_WORD in child.lower() for child in links.get(link, []))]


def find_support(model: pin.Model, yaw_joint: str, wheel_frames: tuple[str, str],
                 floor: float, casters: tuple[tuple[float, float], ...] | None,
                 xml: object | None) -> tuple[Support | None, str]:
    """The robot's support and a note saying where its passive supports came from.

    ``casters`` (description) wins; else the URDF's caster links (``xml``); else None (no
    support polygon: the contact outputs are left out, and the note says so).
    """
    wheels = _platform_positions(model, yaw_joint, list(wheel_frames))
    names = ["right wheel", "left wheel"]
    if casters is not None:
        passive = np.array(casters, dtype=float).reshape(-1, 2)
        names += [f"caster {i + 1}" for i in range(len(passive))]
        source = f"{len(passive)} passive support(s) from [base] casters"
    else:
        links = [link for link in (caster_links(xml) if xml is not None else [])
                 if model.existFrame(link)]
        if not links:
            return None, ("no passive supports ([base] casters, or URDF links named "
                          "'*caster*'): no support polygon, no contact outputs")
        passive = _platform_positions(model, yaw_joint, links)[:, :2]
        names += links
        source = f"passive supports from the URDF's links {links}"
    support = Support(tuple(names), np.vstack((wheels[:, :2], passive)), floor)
    corners = ", ".join(f"({x:.4g}, {y:.4g})" for x, y in support.points)
    return support, (f"support: {source}; contacts at {corners} m (platform frame), floor "
                     f"z = {floor:.4g} m")
