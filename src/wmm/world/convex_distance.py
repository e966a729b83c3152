"""Distance between convex primitive shapes by GJK, compiled (numba), many pairs in one call.

Shapes (coal's, centred at their origin): a box with half extents (a, b, c); a cylinder of
radius r and half length h about its z axis; a sphere of radius r. Each is a *core* C plus a
radius: the sphere is its centre (a point) swept by r, box and cylinder are their own core
with radius 0. A shape placed by (R, t) has the support function (the core's point farthest
along a world direction d)::

    s(d) = R s_loc(Rᵀ d) + t,   box:      s_loc(u) = (sgn u_x a, sgn u_y b, sgn u_z c)
                                cylinder: s_loc(u) = (r u_x/‖u_xy‖, r u_y/‖u_xy‖, sgn u_z h)
                                          (the disc centre when u_xy = 0)
                                sphere:   s_loc(u) = 0

GJK (Gilbert–Johnson–Keerthi, in van den Bergen's distance form) walks the Minkowski
difference M = C_A − C_B, whose support is s_M(d) = s_A(d) − s_B(−d): with v ∈ M the point of
the current simplex nearest the origin, it adds w = s_M(−v) and keeps the smallest sub-simplex
whose hull holds the new nearest point (Voronoi regions of segment, triangle, tetrahedron). The
separating plane through w bounds the core distance δ = min ‖M‖ from both sides::

    vᵀw / ‖v‖ ≤ δ ≤ ‖v‖,

so it stops once ‖v‖ − vᵀw/‖v‖ ≤ tolerance (wmm.world.proximity.GJK_TOLERANCE): δ is then
‖v‖ to that tolerance (box pairs, polytopes, mostly end sooner on a repeated support point; a
cylinder's rim makes it iterative, 11–13 steps on average). With the simplex weights λ_i
(v = Σ λ_i w_i, w_i = a_i − b_i) the core witnesses are Σ λ_i a_i and Σ λ_i b_i, and with
n = v/‖v‖::

    ρ = δ − r_A − r_B,   p_A = Σ λ_i a_i − r_A n,   p_B = Σ λ_i b_i + r_B n,

so p_A − p_B = ρ n and sphere pairs are as exact as the point's. Where the nearest features
are parallel (box faces, a cylinder's end face on a box face) the witnesses are not unique:
ρ is still exact, the witnesses some valid pair. When the cores touch or overlap (δ below
CONTACT, the origin inside a tetrahedron), the shapes touch or penetrate (ρ ≤ 0) or the
iteration does not settle, the pair is reported unsolved: the caller asks coal (penetration
depths are EPA's business), so a collision's numbers are coal's.

A caller that needs ρ only where it is below a reach skips the pairs whose bounding balls
(radius R about each origin) are that far apart, ‖t_A − t_B‖ − R_A − R_B ≥ reach, and stops GJK
as soon as its separating plane shows vᵀw/‖v‖ − r_A − r_B ≥ reach: lower bounds of ρ
(``pair_distances``).
"""

from __future__ import annotations

import math

import coal
import numpy as np
from numba import njit

SPHERE, BOX, CYLINDER = 0, 1, 2
"""Shape kinds of the compiled path."""
CONTACT = 1e-9
"""Core distance (m) below which a pair counts as touching: left to coal."""
MAX_ITERATIONS = 200
"""GJK steps before a pair is left to coal (measured: at most 32 on random pairs)."""


def shape_parameters(shape: coal.CollisionGeometry) -> tuple[int, np.ndarray] | None:
    """(kind, [size₀, size₁, size₂]) of a coal primitive the compiled path handles, else None:
    box (a, b, c) half extents, cylinder (r, h, 0), sphere (r, 0, 0)."""
    if isinstance(shape, coal.ShapeBase) and shape.getSweptSphereRadius() != 0.0:
        return None
    if isinstance(shape, coal.Box):
        return BOX, np.array(shape.halfSide, dtype=float)
    if isinstance(shape, coal.Cylinder):
        return CYLINDER, np.array([shape.radius, shape.halfLength, 0.0])
    if isinstance(shape, coal.Sphere):
        return SPHERE, np.array([shape.radius, 0.0, 0.0])
    return None


def bounding_radius(kind: int, size: np.ndarray) -> float:
    """Radius of the smallest ball about the shape's origin holding it."""
    if kind == BOX:
        return float(np.linalg.norm(size))
    if kind == CYLINDER:
        return math.hypot(size[0], size[1])
    return float(size[0])


@njit(cache=True)
def _support(kinds, sizes, placements, index, dx, dy, dz):
    """The core of shape ``index``: its point farthest along the world direction d (see the
    module docstring)."""
    ux = placements[index, 0, 0] * dx + placements[index, 1, 0] * dy + placements[index, 2, 0] * dz
    uy = placements[index, 0, 1] * dx + placements[index, 1, 1] * dy + placements[index, 2, 1] * dz
    uz = placements[index, 0, 2] * dx + placements[index, 1, 2] * dy + placements[index, 2, 2] * dz
    sx = sy = sz = 0.0
    a, b, c = sizes[index, 0], sizes[index, 1], sizes[index, 2]
    if kinds[index] == BOX:
        sx, sy, sz = (a if ux >= 0.0 else -a), (b if uy >= 0.0 else -b), (c if uz >= 0.0 else -c)
    elif kinds[index] == CYLINDER:
        rim = math.sqrt(ux * ux + uy * uy)
        if rim > 0.0:
            sx, sy = a * ux / rim, a * uy / rim
        sz = b if uz >= 0.0 else -b
    p = placements
    return (p[index, 0, 0] * sx + p[index, 0, 1] * sy + p[index, 0, 2] * sz + p[index, 0, 3],
            p[index, 1, 0] * sx + p[index, 1, 1] * sy + p[index, 1, 2] * sz + p[index, 1, 3],
            p[index, 2, 0] * sx + p[index, 2, 1] * sy + p[index, 2, 2] * sz + p[index, 2, 3])


@njit(cache=True)
def _offsets(w, m, abx, aby, abz, acx, acy, acz):
    """(−abᵀ w_m, −acᵀ w_m): the origin's offsets from vertex m along the edges ab and ac."""
    return (-(abx * w[m, 0] + aby * w[m, 1] + abz * w[m, 2]),
            -(acx * w[m, 0] + acy * w[m, 1] + acz * w[m, 2]))


@njit(cache=True)
def _triangle(w, i, j, k, weights):
    """Weights (indices i, j, k) of the triangle point nearest the origin: its Voronoi regions
    (Ericson, Real-Time Collision Detection §5.1.5) with the query point at the origin."""
    abx, aby, abz = w[j, 0] - w[i, 0], w[j, 1] - w[i, 1], w[j, 2] - w[i, 2]
    acx, acy, acz = w[k, 0] - w[i, 0], w[k, 1] - w[i, 1], w[k, 2] - w[i, 2]
    d1, d2 = _offsets(w, i, abx, aby, abz, acx, acy, acz)
    if d1 <= 0.0 and d2 <= 0.0:
        weights[i] = 1.0
        return
    d3, d4 = _offsets(w, j, abx, aby, abz, acx, acy, acz)
    if d3 >= 0.0 and d4 <= d3:
        weights[j] = 1.0
        return
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        s = d1 / (d1 - d3)
        weights[i], weights[j] = 1.0 - s, s
        return
    d5, d6 = _offsets(w, k, abx, aby, abz, acx, acy, acz)
    if d6 >= 0.0 and d5 <= d6:
        weights[k] = 1.0
        return
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        s = d2 / (d2 - d6)
        weights[i], weights[k] = 1.0 - s, s
        return
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
        s = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        weights[j], weights[k] = 1.0 - s, s
        return
    total = va + vb + vc
    if total <= 0.0:  # a degenerate (flat) triangle: its nearest edge
        _nearest_edge(w, i, j, k, weights)
        return
    weights[i], weights[j], weights[k] = va / total, vb / total, vc / total


@njit(cache=True)
def _segment_weight(w, i, j):
    """s ∈ [0, 1] of the point (1 − s) w_i + s w_j nearest the origin, and its squared norm."""
    ex, ey, ez = w[j, 0] - w[i, 0], w[j, 1] - w[i, 1], w[j, 2] - w[i, 2]
    length2 = ex * ex + ey * ey + ez * ez
    s = 0.0 if length2 <= 0.0 else -(w[i, 0] * ex + w[i, 1] * ey + w[i, 2] * ez) / length2
    s = min(max(s, 0.0), 1.0)
    x, y, z = w[i, 0] + s * ex, w[i, 1] + s * ey, w[i, 2] + s * ez
    return s, x * x + y * y + z * z


@njit(cache=True)
def _nearest_edge(w, i, j, k, weights):
    best, first, second, weight = np.inf, i, j, 0.0
    for a, b in ((i, j), (j, k), (i, k)):
        s, norm2 = _segment_weight(w, a, b)
        if norm2 < best:
            best, first, second, weight = norm2, a, b, s
    weights[first], weights[second] = 1.0 - weight, weight


@njit(cache=True)
def _point(points, weights, count):
    x = y = z = 0.0
    for i in range(count):
        x += weights[i] * points[i, 0]
        y += weights[i] * points[i, 1]
        z += weights[i] * points[i, 2]
    return x, y, z


@njit(cache=True)
def _separates(w, i, j, k, m):
    """Whether the plane of face (i, j, k) has the origin on the other side from vertex m (or on
    it, or the tetrahedron is flat: the face is then searched too)."""
    abx, aby, abz = w[j, 0] - w[i, 0], w[j, 1] - w[i, 1], w[j, 2] - w[i, 2]
    acx, acy, acz = w[k, 0] - w[i, 0], w[k, 1] - w[i, 1], w[k, 2] - w[i, 2]
    nx, ny, nz = aby * acz - abz * acy, abz * acx - abx * acz, abx * acy - aby * acx
    origin_side = -(nx * w[i, 0] + ny * w[i, 1] + nz * w[i, 2])
    vertex_side = (nx * (w[m, 0] - w[i, 0]) + ny * (w[m, 1] - w[i, 1])
                   + nz * (w[m, 2] - w[i, 2]))
    return origin_side * vertex_side <= 0.0


@njit(cache=True)
def _nearest(w, count, weights, trial):
    """Weights of the simplex point nearest the origin (``trial``: scratch); False when the
    origin is inside the tetrahedron (the cores overlap)."""
    weights[:] = 0.0
    if count == 1:
        weights[0] = 1.0
    elif count == 2:
        weights[1] = _segment_weight(w, 0, 1)[0]
        weights[0] = 1.0 - weights[1]
    elif count == 3:
        _triangle(w, 0, 1, 2, weights)
    else:
        best, found = np.inf, False
        for i, j, k, m in ((0, 1, 2, 3), (0, 1, 3, 2), (0, 2, 3, 1), (1, 2, 3, 0)):
            if _separates(w, i, j, k, m):
                trial[:] = 0.0
                _triangle(w, i, j, k, trial)
                x, y, z = _point(w, trial, 4)
                if x * x + y * y + z * z < best:
                    best, found = x * x + y * y + z * z, True
                    weights[:] = trial
        return found
    return True


@njit(cache=True)
def _keep(w, a, b, weights, count):
    """Drop the vertices of zero weight (in place); the number kept."""
    kept = 0
    for i in range(count):
        if weights[i] > 0.0:
            for axis in range(3):
                w[kept, axis], a[kept, axis], b[kept, axis] = w[i, axis], a[i, axis], b[i, axis]
            weights[kept] = weights[i]
            kept += 1
    return kept


SOLVED, BEYOND, UNSOLVED = 0, 1, 2
"""``gjk`` outcomes."""


@njit(cache=True)
def gjk(kinds, sizes, placements, i, j, cutoff, tolerance, w, a, b, weights, trial):
    """Core distance δ of shapes i and j (placements (R | t) as 4 × 4) and their core witnesses:
    (SOLVED, δ, a_x, a_y, a_z, b_x, b_y, b_z); (BEYOND, lower bound of δ, …) as soon as the
    separating plane shows δ ≥ cutoff; (UNSOLVED, …) when the cores touch (δ < CONTACT), overlap
    or the iteration does not settle. Scratch: w, a, b (4 × 3, the simplex), weights, trial."""
    vx = placements[i, 0, 3] - placements[j, 0, 3]  # a point of M: the centres' difference
    vy = placements[i, 1, 3] - placements[j, 1, 3]
    vz = placements[i, 2, 3] - placements[j, 2, 3]
    if vx * vx + vy * vy + vz * vz == 0.0:
        vx = 1.0
    count, started = 0, False
    for _ in range(MAX_ITERATIONS):
        ax, ay, az = _support(kinds, sizes, placements, i, -vx, -vy, -vz)
        bx, by, bz = _support(kinds, sizes, placements, j, vx, vy, vz)
        wx, wy, wz = ax - bx, ay - by, az - bz
        norm = math.sqrt(vx * vx + vy * vy + vz * vz)
        lower = (vx * wx + vy * wy + vz * wz) / norm
        if lower >= cutoff:
            return BEYOND, lower, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        if count > 0:
            if norm - lower <= tolerance:
                break
            repeated = False
            for m in range(count):
                if w[m, 0] == wx and w[m, 1] == wy and w[m, 2] == wz:
                    repeated = True
            if repeated:  # no new support point: v is as near as this arithmetic gets
                break
        w[count, 0], w[count, 1], w[count, 2] = wx, wy, wz
        a[count, 0], a[count, 1], a[count, 2] = ax, ay, az
        b[count, 0], b[count, 1], b[count, 2] = bx, by, bz
        count += 1
        if not _nearest(w, count, weights, trial):
            return UNSOLVED, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        count = _keep(w, a, b, weights, count)
        vx, vy, vz = _point(w, weights, count)
        if vx * vx + vy * vy + vz * vz < CONTACT * CONTACT:
            return UNSOLVED, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        if started and vx * vx + vy * vy + vz * vz >= norm * norm:  # no progress: rounding
            break
        started = True
    else:
        return UNSOLVED, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    ax, ay, az = _point(a, weights, count)
    bx, by, bz = _point(b, weights, count)
    return SOLVED, math.sqrt(vx * vx + vy * vy + vz * vz), ax, ay, az, bx, by, bz


@njit(cache=True)
def _lower_bound(bounds, placements, i, j):
    """‖t_i − t_j‖ − R_i − R_j ≤ ρ: the bounding balls' distance."""
    dx = placements[i, 0, 3] - placements[j, 0, 3]
    dy = placements[i, 1, 3] - placements[j, 1, 3]
    dz = placements[i, 2, 3] - placements[j, 2, 3]
    return math.sqrt(dx * dx + dy * dy + dz * dz) - bounds[i] - bounds[j]


@njit(cache=True)
def _radius(kinds, sizes, i):
    return sizes[i, 0] if kinds[i] == SPHERE else 0.0


@njit(cache=True)
def pair_distances(kinds, sizes, bounds, placements, first, second, reach, shrink,
                   distance, normal, first_point, second_point, exact, unsolved, tolerance):
    """For each pair k (shapes first[k], second[k]; placements (R | t) as 4 × 4): signed
    distance ρ, unit normal n from the second shape to the first, witness points, into the
    output arrays, and exact[k] = True; a pair already exact is kept. A pair shown to be at
    least reach[k] apart (with ``shrink``: or at least the least ρ found so far), by its
    bounding balls or by a separating plane, gets that lower bound instead and exact[k] =
    False. Unsolved pairs (ρ ≤ 0, or the cores touching: see ``gjk``) get unsolved[k] = True,
    exact False, ρ NaN. Returns the number of unsolved pairs and the least ρ measured (kept
    ones included)."""
    w, a, b, weights, trial = np.zeros((4, 3)), np.zeros((4, 3)), np.zeros((4, 3)), \
        np.zeros(4), np.zeros(4)
    least, left = np.inf, 0
    for k in range(len(first)):
        unsolved[k] = False
        if exact[k]:  # measured before at this state
            least = min(least, distance[k])
            continue
        i, j = first[k], second[k]
        cutoff = min(reach[k], least) if shrink else reach[k]
        bound = _lower_bound(bounds, placements, i, j)
        if bound >= cutoff:
            distance[k] = bound
            continue
        radius_a, radius_b = _radius(kinds, sizes, i), _radius(kinds, sizes, j)
        outcome, delta, ax, ay, az, bx, by, bz = gjk(
            kinds, sizes, placements, i, j, cutoff + radius_a + radius_b, tolerance, w, a, b,
            weights, trial)
        if outcome == BEYOND:
            distance[k] = delta - radius_a - radius_b
            continue
        if outcome == UNSOLVED or delta - radius_a - radius_b <= 0.0:  # touching, penetrating
            unsolved[k] = True
            distance[k] = np.nan
            left += 1
            continue
        exact[k] = True
        distance[k] = delta - radius_a - radius_b
        least = min(least, distance[k])
        for axis, core_a, core_b in ((0, ax, bx), (1, ay, by), (2, az, bz)):
            n = (core_a - core_b) / delta
            normal[k, axis] = n
            first_point[k, axis] = core_a - radius_a * n
            second_point[k, axis] = core_b + radius_b * n
    return left, least


CLEAR, COLLIDING, UNDECIDED = 0, 1, 2
"""``pairs_clear`` outcomes."""
CULL_ROUNDING = 1e-12
"""m by which ``pairs_clear``'s bounding balls' test clears margin + band: thousands of times
its roundings (a few operations on coordinates of metres, 2⁻⁵³ relative)."""


@njit(cache=True)
def _ball_lower_bound(kinds, sizes, bounds, placements, i, j):
    """dist(B_i, shape j), ≤ ρ where positive (B_i apart from shape j holds shape i): the
    distance from shape i's bounding ball B_i to shape j itself
    (box: the ball's centre c clamped to the box in its frame, u = Rᵀ(c − t), ‖u − clamp(u)‖;
    cylinder: the radial and axial excesses (‖u_xy‖ − r)⁺, (|u_z| − h)⁺; sphere: ‖u‖ − r),
    minus the ball's radius."""
    dx = placements[i, 0, 3] - placements[j, 0, 3]
    dy = placements[i, 1, 3] - placements[j, 1, 3]
    dz = placements[i, 2, 3] - placements[j, 2, 3]
    ux = placements[j, 0, 0] * dx + placements[j, 1, 0] * dy + placements[j, 2, 0] * dz
    uy = placements[j, 0, 1] * dx + placements[j, 1, 1] * dy + placements[j, 2, 1] * dz
    uz = placements[j, 0, 2] * dx + placements[j, 1, 2] * dy + placements[j, 2, 2] * dz
    a, b, c = sizes[j, 0], sizes[j, 1], sizes[j, 2]
    if kinds[j] == BOX:
        ex, ey, ez = max(abs(ux) - a, 0.0), max(abs(uy) - b, 0.0), max(abs(uz) - c, 0.0)
        outside = math.sqrt(ex * ex + ey * ey + ez * ez)
    elif kinds[j] == CYLINDER:
        radial, axial = max(math.sqrt(ux * ux + uy * uy) - a, 0.0), max(abs(uz) - b, 0.0)
        outside = math.sqrt(radial * radial + axial * axial)
    else:
        outside = math.sqrt(ux * ux + uy * uy + uz * uz) - a
    return outside - bounds[i]


@njit(cache=True)
def pairs_clear(kinds, sizes, bounds, placements, first, second, margin, band, tolerance,
                scratch):
    """Whether every pair k (shapes first[k], second[k]) is at least ``margin`` apart, decided
    where the compiled ρ is more than ``band`` from it: CLEAR when every pair is shown
    ρ ≥ margin + band (by the first's bounding ball against the second shape, a separating
    plane or GJK's ρ), COLLIDING at the
    first pair with ρ < margin − band, else UNDECIDED (a pair within the band, or unsolved:
    touching, penetrating, see ``gjk``) — another test decides then. ``scratch``: GJK's
    simplex, 3 × 4 × 3.

    Before the ball against the shape, the two bounding balls (no rotation, no root): where
    ‖t_i − t_j‖² ≥ (R_i + R_j + margin + band + CULL_ROUNDING)² and margin + band > 0, the ball
    bound, at least ‖t_i − t_j‖ − R_i − R_j (shape j lies in its ball), is above margin + band
    by more than both tests' roundings, so the outcome is the one without this test."""
    w, a, b = scratch[0], scratch[1], scratch[2]
    weights, trial = np.zeros(4), np.zeros(4)
    undecided = False
    for k in range(len(first)):
        i, j = first[k], second[k]
        dx = placements[i, 0, 3] - placements[j, 0, 3]
        dy = placements[i, 1, 3] - placements[j, 1, 3]
        dz = placements[i, 2, 3] - placements[j, 2, 3]
        apart = bounds[i] + bounds[j] + margin + band + CULL_ROUNDING
        if margin + band > 0.0 and dx * dx + dy * dy + dz * dz >= apart * apart:
            continue  # the balls apart: the ball bound below would pass too
        bound = _ball_lower_bound(kinds, sizes, bounds, placements, i, j)
        if bound > 0.0 and bound >= margin + band:  # (≤ 0: penetration, ρ may be below it)
            continue
        radii = _radius(kinds, sizes, i) + _radius(kinds, sizes, j)
        outcome, delta, _, _, _, _, _, _ = gjk(kinds, sizes, placements, i, j,
                                               margin + band + radii, tolerance, w, a, b,
                                               weights, trial)
        if ((outcome == BEYOND and delta > 0.0)  # the cores apart: ρ = δ − r_A − r_B
                or (outcome == SOLVED and delta - radii >= margin + band)):
            continue
        if outcome == SOLVED and delta - radii < margin - band:
            return COLLIDING
        undecided = True
    return UNDECIDED if undecided else CLEAR
