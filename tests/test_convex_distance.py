"""The compiled GJK (wmm.world.convex_distance) and the compiled path of ObstacleDistances.

Truth from outside the code under test: coal's distances, witnesses and normals (GJK_TOLERANCE
on both sides); closed-form distances of the point-to-shape and of degenerate (parallel) pairs;
the duality bound of the separating plane, from an independent support function; Pinocchio's
frame Jacobians at the witness points; coal's path of ObstacleDistances (compiled=False).
"""

from __future__ import annotations

import itertools
import math

import coal
import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.world import convex_distance
from wmm.world.convex_distance import (
    BEYOND,
    CLEAR,
    COLLIDING,
    SOLVED,
    UNDECIDED,
    bounding_radius,
    pair_distances,
    pairs_clear,
    shape_parameters,
)
from wmm.world.obstacles import parse_world
from wmm.world.proximity import GJK_TOLERANCE, ObstacleDistances

KINDS = ("sphere", "box", "cylinder")
PAIRS_PER_KIND = 60


def _shape(kind: str, rng: np.random.Generator) -> coal.ShapeBase:
    if kind == "sphere":
        return coal.Sphere(rng.uniform(0.05, 0.5))
    if kind == "box":
        return coal.Box(*rng.uniform(0.05, 1.0, 3))
    return coal.Cylinder(rng.uniform(0.05, 0.5), rng.uniform(0.1, 1.5))


def _arrays(shapes: list[coal.ShapeBase], placements: list[pin.SE3]) -> tuple[np.ndarray, ...]:
    """(kinds, sizes, bounds, placements) of the compiled path."""
    parameters = [shape_parameters(s) for s in shapes]
    kinds = np.array([p[0] for p in parameters])  # type: ignore[index]
    sizes = np.array([p[1] for p in parameters])  # type: ignore[index]
    bounds = np.array([bounding_radius(k, size) for k, size in zip(kinds, sizes, strict=True)])
    return kinds, sizes, bounds, np.array([p.homogeneous for p in placements])


def _solve(shapes: list[coal.ShapeBase], placements: list[pin.SE3],
           reach: float = np.inf) -> dict[str, np.ndarray]:
    """pair_distances over the pairs (shapes[2m], shapes[2m+1]), bounding radii from
    convex_distance.bounding_radius."""
    parameters = [shape_parameters(s) for s in shapes]
    kinds = np.array([p[0] for p in parameters])  # type: ignore[index]
    sizes = np.array([p[1] for p in parameters])  # type: ignore[index]
    count = len(shapes) // 2
    out = {"distance": np.empty(count), "normal": np.empty((count, 3)),
           "first": np.empty((count, 3)), "second": np.empty((count, 3)),
           "exact": np.zeros(count, dtype=bool), "unsolved": np.zeros(count, dtype=bool)}
    bounds = np.array([bounding_radius(k, size) for k, size in zip(kinds, sizes, strict=True)])
    left, least = pair_distances(
        kinds, sizes, bounds, np.array([p.homogeneous for p in placements]),
        np.arange(0, 2 * count, 2), np.arange(1, 2 * count, 2), np.full(count, reach), False,
        out["distance"], out["normal"], out["first"], out["second"], out["exact"],
        out["unsolved"], GJK_TOLERANCE)
    assert left == out["unsolved"].sum()
    assert least == out["distance"][out["exact"]].min(initial=np.inf)
    return out


def _surface_distance(shape: coal.ShapeBase, placement: pin.SE3, point: np.ndarray) -> float:
    """Signed distance of a point to the shape's surface (closed forms)."""
    x = placement.actInv(point)
    if isinstance(shape, coal.Sphere):
        return float(np.linalg.norm(x) - shape.radius)
    if isinstance(shape, coal.Box):
        excess = np.abs(x) - shape.halfSide
    else:
        excess = np.array([math.hypot(x[0], x[1]) - shape.radius, abs(x[2]) - shape.halfLength])
    return float(np.linalg.norm(np.maximum(excess, 0.0)) + min(excess.max(), 0.0))


def _support_value(shape: coal.ShapeBase, placement: pin.SE3, d: np.ndarray) -> float:
    """h(d) = max over the shape of dᵀx (closed forms, not the kernel's)."""
    u = placement.rotation.T @ d
    centre = float(d @ placement.translation)
    if isinstance(shape, coal.Sphere):
        return centre + shape.radius * float(np.linalg.norm(d))
    if isinstance(shape, coal.Box):
        return centre + float(np.abs(u) @ shape.halfSide)
    return centre + shape.radius * math.hypot(u[0], u[1]) + shape.halfLength * abs(u[2])


@pytest.fixture(scope="module")
def random_pairs() -> tuple[list, list, dict]:
    """PAIRS_PER_KIND random placed pairs of each ordered kind pair (9 × 60), seed 3."""
    rng = np.random.default_rng(3)
    shapes, placements = [], []
    for first, second in itertools.product(KINDS, KINDS):
        for _ in range(PAIRS_PER_KIND):
            shapes += [_shape(first, rng), _shape(second, rng)]
            placements += [pin.SE3(pin.exp3(rng.normal(size=3) * 2), rng.uniform(-1.5, 1.5, 3))
                           for _ in range(2)]
    return shapes, placements, _solve(shapes, placements)


def test_random_pairs_match_coal(random_pairs: tuple[list, list, dict]) -> None:
    """540 pairs: ρ equal to coal's (1e-12 m where a sphere is in the pair, else 5e-10 m: coal's
    GJK and ours stop at GJK_TOLERANCE = 1e-10; measured 2.1e-10); witnesses on their shapes'
    surfaces (1e-9 m), p_A − p_B = ρ n (1e-12); n equal to coal's (1e-9 with a sphere or for
    box–box, else 1e-4: a cylinder's rim bends the normal by ~√(2 tol / r))."""
    shapes, placements, out = random_pairs
    request = coal.DistanceRequest()
    request.gjk_tolerance = GJK_TOLERANCE
    checked = 0
    for m in range(len(shapes) // 2):
        a, b = shapes[2 * m], shapes[2 * m + 1]
        pa, pb = placements[2 * m], placements[2 * m + 1]
        result = coal.DistanceResult()
        expected = coal.distance(a, coal.Transform3s(pa.rotation, pa.translation),
                                 b, coal.Transform3s(pb.rotation, pb.translation), request, result)
        if out["unsolved"][m]:
            assert expected <= 1e-9  # only touching or penetrating pairs are left to coal
            continue
        checked += 1
        sphere = isinstance(a, coal.Sphere) or isinstance(b, coal.Sphere)
        boxes = isinstance(a, coal.Box) and isinstance(b, coal.Box)
        rho, n = out["distance"][m], out["normal"][m]
        assert rho == pytest.approx(expected, abs=1e-12 if sphere else 5e-10)
        assert abs(_surface_distance(a, pa, out["first"][m])) <= 1e-9
        assert abs(_surface_distance(b, pb, out["second"][m])) <= 1e-9
        np.testing.assert_allclose(out["first"][m] - out["second"][m], rho * n, atol=1e-12)
        np.testing.assert_allclose(n, -np.asarray(result.normal),
                                   atol=1e-9 if sphere or boxes else 1e-4)
    assert checked >= 0.9 * len(shapes) // 2


def test_the_separating_plane_brackets_the_distance(random_pairs: tuple[list, list, dict]) -> None:
    """Duality: for the unit n, ρ ≥ −h_A(−n) − h_B(n) (the slab between the support planes);
    ρ ≤ ‖p_A − p_B‖ with the witnesses on the shapes. The two agree to 1e-10 m: the distance is
    exact to the tolerance, without coal."""
    shapes, placements, out = random_pairs
    for m in np.flatnonzero(~out["unsolved"]):
        a, b, n = shapes[2 * m], shapes[2 * m + 1], out["normal"][m]
        lower = -_support_value(a, placements[2 * m], -n) - _support_value(
            b, placements[2 * m + 1], n)
        assert out["distance"][m] - lower <= 1e-10
        assert out["distance"][m] - lower >= -1e-12


def test_a_reach_leaves_lower_bounds_beyond_it(random_pairs: tuple[list, list, dict]) -> None:
    """With reach 0.3 m: the pairs nearer than it are measured bit for bit as without a reach;
    the others get a lower bound of ρ that is at least the reach (bounding balls or the
    separating plane)."""
    shapes, placements, full = random_pairs
    culled = _solve(shapes, placements, reach=0.3)
    measured = full["exact"] & (full["distance"] < 0.3)
    assert np.array_equal(culled["exact"], measured)
    np.testing.assert_array_equal(culled["distance"][measured], full["distance"][measured])
    beyond = full["exact"] & ~measured
    assert np.all(culled["distance"][beyond] >= 0.3)
    assert np.all(culled["distance"][beyond] <= full["distance"][beyond] + 1e-12)
    np.testing.assert_array_equal(culled["unsolved"], full["unsolved"])
    assert measured.sum() > 30 and beyond.sum() > 300


def _coal_distance(a: coal.ShapeBase, pa: pin.SE3, b: coal.ShapeBase, pb: pin.SE3) -> float:
    request = coal.DistanceRequest()
    request.gjk_tolerance = GJK_TOLERANCE
    return coal.distance(a, coal.Transform3s(pa.rotation, pa.translation),
                         b, coal.Transform3s(pb.rotation, pb.translation), request,
                         coal.DistanceResult())


def _pair_outcome(a: coal.ShapeBase, pa: pin.SE3, b: coal.ShapeBase, pb: pin.SE3,
                  margin: float, band: float) -> int:
    """pairs_clear of the one pair (a, b)."""
    parameters = [shape_parameters(a), shape_parameters(b)]
    kinds = np.array([kind for kind, _ in parameters])  # type: ignore[misc]
    sizes = np.array([size for _, size in parameters])  # type: ignore[misc]
    bounds = np.array([bounding_radius(k, size) for k, size in zip(kinds, sizes, strict=True)])
    return pairs_clear(kinds, sizes, bounds, np.array([pa.homogeneous, pb.homogeneous]),
                       np.array([0]), np.array([1]), margin, band, GJK_TOLERANCE,
                       np.zeros((3, 4, 3)))


def test_pairs_clear_decides_beyond_its_band(random_pairs: tuple[list, list, dict]) -> None:
    """One pair at a time, against coal's ρ: margins ρ ∓ 2 band give CLEAR / COLLIDING, the
    margin ρ itself UNDECIDED (band 1e-5 m); a pair coal finds touching or penetrating is
    never CLEAR at a margin above its ρ (negative margins too)."""
    shapes, placements, _ = random_pairs
    band, penetrating = 1e-5, 0
    for m in range(len(shapes) // 2):
        pair = shapes[2 * m], placements[2 * m], shapes[2 * m + 1], placements[2 * m + 1]
        rho = _coal_distance(*pair)
        if rho <= 1e-9:
            penetrating += 1
            assert _pair_outcome(*pair, rho + 2 * band, band) != CLEAR
            continue
        assert _pair_outcome(*pair, rho - 2 * band, band) == CLEAR
        assert _pair_outcome(*pair, rho + 2 * band, band) == COLLIDING
        assert _pair_outcome(*pair, rho, band) == UNDECIDED
    assert penetrating >= 10


def test_degenerate_pairs_are_exact() -> None:
    """Parallel box faces, a cylinder's end face on a box face, parallel cylinder sides and a
    cylinder's end face over another's: ρ exact (1e-12 m) though the witnesses are not unique;
    touching pairs are left to coal."""
    box, cylinder = coal.Box(1.0, 2.0, 0.5), coal.Cylinder(0.3, 1.0)
    turn = pin.utils.rotate("x", np.pi / 2)
    cases = [  # (shape A, placement A, shape B, placement B, distance)
        (box, pin.SE3(np.eye(3), np.array([0.2, 0.3, 0.85])), box, pin.SE3.Identity(), 0.35),
        (cylinder, pin.SE3(np.eye(3), np.array([0.1, -0.2, 0.9])), box, pin.SE3.Identity(), 0.15),
        (cylinder, pin.SE3(turn, np.array([0.0, 0.0, 0.8])), cylinder,
         pin.SE3(turn, np.array([0.1, 0.0, 0.0])), math.hypot(0.1, 0.8) - 0.6),
        (cylinder, pin.SE3(np.eye(3), np.array([0.05, 0.0, 1.4])), cylinder, pin.SE3.Identity(),
         0.4),
        (box, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.5])), box, pin.SE3.Identity(), 0.0),
    ]
    shapes = [s for case in cases for s in (case[0], case[2])]
    placements = [p for case in cases for p in (case[1], case[3])]
    out = _solve(shapes, placements)
    for m, case in enumerate(cases[:-1]):
        assert not out["unsolved"][m]
        assert out["distance"][m] == pytest.approx(case[4], abs=1e-12)
        np.testing.assert_allclose(out["first"][m] - out["second"][m],
                                   out["distance"][m] * out["normal"][m], atol=1e-12)
    assert out["unsolved"][-1]  # touching faces


def _random_world(rng: np.random.Generator, q: np.ndarray, robot: wmm.Robot) -> list[dict]:
    """Spheres, yawed boxes and cylinders round the robot's base and end effector."""
    ee = robot.task(q)[:3]
    obstacles = []
    for i in range(6):
        centre = (ee if i % 2 else np.array([q[0], q[1], 0.3])) + rng.uniform(-1.2, 1.2, 3)
        shape = KINDS[i % 3]
        size = {"sphere": [rng.uniform(0.1, 0.4)], "box": list(rng.uniform(0.2, 1.0, 3)),
                "cylinder": [rng.uniform(0.1, 0.4), rng.uniform(0.5, 2.0)]}[shape]
        obstacles.append({"shape": shape, "size": size, "position": list(centre),
                          "yaw": float(rng.uniform(0, 360)), "velocity": list(rng.normal(size=3))})
    return obstacles


def test_compiled_proximities_match_coals(robot: wmm.Robot) -> None:
    """The paper's robot in 20 random worlds (seed 11): the compiled path's ρ equal coal's path's
    (5e-10 m, both GJK at 1e-10); with a sphere in the pair also n, witnesses, point Jacobians
    and gradients (1e-9); for every pair J_p S equals Pinocchio's frame Jacobian at the witness
    times S (1e-10), the gradient nᵀ J_p S and the rate −nᵀ ṗ_obstacle (1e-12)."""
    rng = np.random.default_rng(11)
    sphere_pairs = 0
    for _ in range(20):
        q = robot.random_configuration(rng)
        world = parse_world(_random_world(rng, q, robot), "t")
        compiled, reference = ObstacleDistances(robot, world), \
            ObstacleDistances(robot, world, compiled=False)
        assert compiled.compiled and not reference.compiled
        S = robot.null_space(q)
        ours, theirs = compiled.proximities(q, 0.7), reference.proximities(q, 0.7)
        assert [(p.body, p.obstacle) for p in ours] == [(p.body, p.obstacle) for p in theirs]
        for mine, coals in zip(ours, theirs, strict=True):
            assert mine.distance == pytest.approx(coals.distance, abs=5e-10)
            body = compiled.geometry.geometryObjects[compiled.body_names.index(mine.body)]
            frame = pin.SE3(np.eye(3), mine.body_point)
            jacobian = pin.getFrameJacobian(
                robot.model, compiled.data, body.parentJoint,
                compiled.data.oMi[body.parentJoint].actInv(frame),
                pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3] @ S
            np.testing.assert_allclose(mine.point_jacobian, jacobian, atol=1e-10)
            np.testing.assert_allclose(mine.gradient, mine.normal @ mine.point_jacobian,
                                       atol=1e-12)
            velocity = world.obstacles[mine.obstacle].velocity(0.7)
            assert mine.rate == pytest.approx(-mine.normal @ velocity, abs=1e-12)
            if mine.body == "ee" or world.obstacles[mine.obstacle].shape == "sphere":
                sphere_pairs += 1
                np.testing.assert_allclose(mine.normal, coals.normal, atol=1e-9)
                np.testing.assert_allclose(mine.body_point, coals.body_point, atol=1e-9)
                np.testing.assert_allclose(mine.obstacle_point, coals.obstacle_point, atol=1e-9)
                np.testing.assert_allclose(mine.point_jacobian, coals.point_jacobian, atol=1e-9)
                np.testing.assert_allclose(mine.gradient, coals.gradient, atol=1e-9)
        np.testing.assert_allclose(compiled.distances(q, 0.7), reference.distances(q, 0.7),
                                   atol=5e-10)
        assert compiled.clearance(q, 0.7) == pytest.approx(reference.clearance(q, 0.7),
                                                           abs=5e-10)
        assert compiled.clear(q, 0.7, -np.inf)  # a coal call: coal's copy of the poses at 0.7
        for k, obstacle in enumerate(world.obstacles):  # placed as Obstacle.placement, exactly
            placed = compiled.geometry.geometryObjects[compiled.obstacle_ids[k]].placement
            np.testing.assert_array_equal(placed.homogeneous, obstacle.placement(0.7).homogeneous)
        reach = rng.uniform(0.0, 1.0, len(compiled.pairs))
        near = compiled.closer_than(q, 0.7, reach)
        assert near == reference.closer_than(q, 0.7, reach)
    assert sphere_pairs > 20


def test_body_placements_are_pinocchios(robot: wmm.Robot) -> None:
    """The compiled path's own body placements (it does not update geometry_data.oMg) equal
    updateGeometryPlacements' and so does ``body_placement``, bit for bit, at 10 random
    states (seed 13) of the paper's robot."""
    rng = np.random.default_rng(13)
    world = parse_world(_random_world(rng, robot.random_configuration(rng), robot), "t")
    compiled = ObstacleDistances(robot, world)
    assert compiled.compiled
    bodies = range(len(compiled.body_names))
    for _ in range(10):
        q = robot.random_configuration(rng)
        compiled.distances(q, 0.3)
        data, geometry_data = robot.model.createData(), pin.GeometryData(compiled.geometry)
        pin.framesForwardKinematics(robot.model, data, q)
        pin.updateGeometryPlacements(robot.model, data, compiled.geometry, geometry_data)
        for body in bodies:
            expected = geometry_data.oMg[body].homogeneous
            np.testing.assert_array_equal(compiled.body_placement(body).homogeneous, expected)
            np.testing.assert_array_equal(compiled._shapes.placements[body], expected)


def test_reach_and_least_give_the_same_numbers(robot: wmm.Robot) -> None:
    """The culled evaluations (proximities within a reach, the clearance, closer_than), in any
    order at one state, return the same ρ as every pair measured, bit for bit."""
    rng = np.random.default_rng(12)
    for _ in range(10):
        q = robot.random_configuration(rng)
        world = parse_world(_random_world(rng, q, robot), "t")
        culled, full = ObstacleDistances(robot, world), ObstacleDistances(robot, world)
        everything = full.distances(q, 0.0)
        assert culled.clearance(q, 0.0) == everything.min()
        for p in culled.proximities(q, 0.0, within=0.5):
            assert p.distance == everything[culled.pairs.index(
                (culled.body_names.index(p.body), p.obstacle))]
        assert len(culled.proximities(q, 0.0, within=0.5)) == int(np.sum(everything < 0.5))
        np.testing.assert_array_equal(culled.distances(q, 0.0), everything)
        for within in (0.2, 0.5, 1.0):  # a reach first, then the least: the same numbers
            later = ObstacleDistances(robot, world)
            assert len(later.proximities(q, 0.0, within=within)) == int(np.sum(everything < within))
            assert later.clearance(q, 0.0) == everything.min()
            reach = np.full(len(later.pairs), within)
            assert later.closer_than(q, 0.0, reach) == np.flatnonzero(everything < within).tolist()
            assert len(later.proximities(q, 0.0, within=2 * within)) == \
                int(np.sum(everything < 2 * within))


def _gjk_clear(kinds: np.ndarray, sizes: np.ndarray, bounds: np.ndarray, placed: np.ndarray,
               first: np.ndarray, second: np.ndarray, margin: float, band: float) -> int:
    """The readable formulation the prefilter must leave alone: per pair the first's bounding ball
    against the second shape, else GJK decides (CLEAR, COLLIDING at the first colliding pair,
    else UNDECIDED)."""
    simplex, weights, undecided = np.zeros((3, 4, 3)), np.zeros((2, 4)), False
    for i, j in zip(first, second, strict=True):
        bound = convex_distance._ball_lower_bound(kinds, sizes, bounds, placed, i, j)
        if bound > 0.0 and bound >= margin + band:
            continue
        radii = sum(sizes[k, 0] if kinds[k] == convex_distance.SPHERE else 0.0 for k in (i, j))
        outcome, delta, *_ = convex_distance.gjk(
            kinds, sizes, placed, i, j, margin + band + radii, GJK_TOLERANCE, simplex[0],
            simplex[1], simplex[2], weights[0], weights[1])
        if (outcome == BEYOND and delta > 0.0) or (outcome == SOLVED
                                                   and delta - radii >= margin + band):
            continue
        if outcome == SOLVED and delta - radii < margin - band:
            return COLLIDING
        undecided = True
    return UNDECIDED if undecided else CLEAR


def test_pairs_clear_answers_as_gjk_alone(random_pairs: tuple[list, list, dict]) -> None:
    """Bit-identical outcomes to the formulation without the balls' prefilter (``_gjk_clear``):
    each pair alone at margins about its ρ and fixed ones (negative too), and random sets of
    six pairs (which pair collides first matters) at the planners' margins."""
    shapes, placements, out = random_pairs
    kinds, sizes, bounds, placed = _arrays(shapes, placements)
    band, rng, scratch = 1e-5, np.random.default_rng(5), np.zeros((3, 4, 3))
    count = len(shapes) // 2
    for m in range(count):
        rho = out["distance"][m] if out["exact"][m] else 0.0
        for margin in (rho - 2 * band, rho, rho + 2 * band, rho - 1e-12 - band, -0.1, 0.0,
                       0.05, 0.1, 0.3):
            pair = np.array([2 * m]), np.array([2 * m + 1])
            assert (pairs_clear(kinds, sizes, bounds, placed, *pair, margin, band,
                                GJK_TOLERANCE, scratch)
                    == _gjk_clear(kinds, sizes, bounds, placed, *pair, margin, band))
    outcomes = set()
    for _ in range(400):
        chosen = rng.choice(count, 6, replace=False)
        pair = 2 * chosen, 2 * chosen + 1
        for margin in (0.05, 0.1, 0.3):
            expected = _gjk_clear(kinds, sizes, bounds, placed, *pair, margin, band)
            assert pairs_clear(kinds, sizes, bounds, placed, *pair, margin, band,
                               GJK_TOLERANCE, scratch) == expected
            outcomes.add(expected)
    assert outcomes == {CLEAR, COLLIDING, UNDECIDED}
