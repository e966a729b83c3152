"""[collision] meshes = "box" (wmm.model.collision_boxes): mesh collision links replaced by the
bounding boxes of their meshes.

Truth from outside the code under test: the mesh files read by trimesh (with the URDF's mesh
scale), and coal's distances to the robot's own meshes (the default robot). Tolerances: 1e-12 m
for the containment of the vertices (the box's bounds are the vertices' own extremes, a sum and
half a difference away), 1e-9 m for the distances (GJK_TOLERANCE 1e-10 on the primitive pairs).
"""

from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh

import wmm
from wmm.cli import main
from wmm.errors import InputError
from wmm.files.data import robots_dir
from wmm.world.obstacles import World, parse_obstacle
from wmm.world.proximity import GJK_TOLERANCE, ObstacleDistances

TIAGO_PRO = (robots_dir() / "tiago_pro.toml").read_text()


def _variant(tmp_path: Path, text: str, name: str = "variant.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def meshes() -> wmm.Robot:
    return wmm.Robot.from_config("tiago_pro")


@pytest.fixture(scope="module")
def boxes() -> wmm.Robot:
    return wmm.Robot.from_config("tiago_pro_boxes")


def _is_mesh(obj: pin.GeometryObject) -> bool:
    return isinstance(obj.geometry, coal.BVHModelBase | coal.ConvexBase)


def test_every_mesh_is_a_box_and_the_rest_is_kept(meshes: wmm.Robot, boxes: wmm.Robot) -> None:
    mesh_objects, box_objects = meshes.collision_model.geometryObjects, \
        boxes.collision_model.geometryObjects
    assert [o.name for o in mesh_objects] == [o.name for o in box_objects]
    replaced = [o.name for o in mesh_objects if _is_mesh(o)]
    assert len(replaced) == 38 and not any(_is_mesh(o) for o in box_objects)
    assert "collision.meshes = 'box': 38 collision meshes replaced by their bounding boxes" \
        in boxes.notes
    for mesh, box in zip(mesh_objects, box_objects, strict=True):
        assert (mesh.parentJoint, mesh.parentFrame) == (box.parentJoint, box.parentFrame)
        if _is_mesh(mesh):
            assert isinstance(box.geometry, coal.Box)
            assert np.array_equal(box.placement.rotation, mesh.placement.rotation)
        else:  # a primitive: the same shape at the same place
            assert type(box.geometry) is type(mesh.geometry)
            assert box.placement.isApprox(mesh.placement, 0.0)


def test_the_box_contains_every_vertex_of_the_mesh_file_and_touches_its_extremes(
        meshes: wmm.Robot, boxes: wmm.Robot) -> None:
    """Each mesh file's vertices (trimesh, times the URDF's mesh scale: three of TIAGo Pro's
    meshes are mirrored, scale [1, -1, 1]) in the box's frame lie within its half-sides, and
    reach them on every side (the box is the tightest axis-aligned one)."""
    scales = set()
    for mesh, box in zip(meshes.collision_model.geometryObjects,
                         boxes.collision_model.geometryObjects, strict=True):
        if not _is_mesh(mesh):
            continue
        scales.add(tuple(mesh.meshScale))
        vertices = np.asarray(trimesh.load(mesh.meshPath, force="mesh", process=False).vertices,
                              dtype=float) * mesh.meshScale
        in_joint = vertices @ mesh.placement.rotation.T + mesh.placement.translation
        in_box = (in_joint - box.placement.translation) @ box.placement.rotation
        half = box.geometry.halfSide
        assert np.all(np.abs(in_box) <= half + 1e-12), mesh.name
        assert np.allclose(in_box.max(axis=0), half, rtol=0.0, atol=1e-12), mesh.name
        assert np.allclose(in_box.min(axis=0), -half, rtol=0.0, atol=1e-12), mesh.name
    assert (1.0, -1.0, 1.0) in scales


def _world(rng: np.random.Generator, q: np.ndarray) -> World:
    """Three obstacles (sphere, yawed box, cylinder) within 1.2 m of the base at q."""
    def near() -> list[float]:
        return [*(q[:2] + rng.uniform(-1.2, 1.2, 2)), float(rng.uniform(0.1, 1.6))]
    return World((
        parse_obstacle("sphere", {"shape": "sphere", "size": [0.1], "position": near()}),
        parse_obstacle("box", {"shape": "box", "size": [0.3, 0.5, 0.2], "position": near(),
                               "yaw": float(rng.uniform(-180.0, 180.0))}),
        parse_obstacle("cylinder", {"shape": "cylinder", "size": [0.08, 0.6],
                                    "position": near()})))


def _mesh_distance(mesh: pin.GeometryObject, placement: pin.SE3, obstacle: pin.SE3,
                   shape: coal.CollisionGeometry) -> float:
    """coal's distance from the mesh to the obstacle, with the obstacle's pose expressed in the
    mesh's frame. (In world coordinates coal 3.0.3 returned −0.1, a false penetration its own
    collision test denies, for TIAGo Pro's laptop tray 1 m from a 0.1 m sphere.)"""
    relative = placement.actInv(obstacle)
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    request.gjk_tolerance = GJK_TOLERANCE
    return coal.distance(mesh.geometry, coal.Transform3s(), shape,
                         coal.Transform3s(relative.rotation, relative.translation), request, result)


def test_box_distances_are_conservative_within_the_box_diagonal(
        meshes: wmm.Robot, boxes: wmm.Robot) -> None:
    """For 12 random configurations and worlds, pair by pair: ρ_box ≤ ρ_mesh + 1e-9, and
    ρ_mesh ≤ ρ_box + 2‖h‖ + 1e-9 (every point of the box is within its diagonal of the mesh it
    contains); primitive bodies' distances are the same to 1e-12."""
    rng = np.random.default_rng(7)
    slack, same = [], 0
    for _ in range(12):
        q = meshes.random_configuration(rng)
        world = _world(rng, q)
        with_meshes = ObstacleDistances(meshes, world)
        with_boxes = ObstacleDistances(boxes, world, compiled=False)  # coal on both: same shapes
        assert with_meshes.pairs == with_boxes.pairs
        rho_mesh, rho_box = with_meshes.distances(q, 0.0), with_boxes.distances(q, 0.0)
        for k, (body, obstacle) in enumerate(with_boxes.pairs):
            box, mesh = (d.geometry.geometryObjects[body] for d in (with_boxes, with_meshes))
            if _is_mesh(mesh):
                reference = _mesh_distance(mesh, with_meshes.geometry_data.oMg[body],
                                           world.obstacles[obstacle].placement(0.0),
                                           world.obstacles[obstacle].geometry())
                diagonal = 2.0 * float(np.linalg.norm(box.geometry.halfSide))
                assert rho_box[k] <= reference + 1e-9, box.name
                assert reference <= rho_box[k] + diagonal + 1e-9, box.name
                slack.append((reference - rho_box[k]) / diagonal)
            else:
                assert abs(rho_box[k] - rho_mesh[k]) <= 1e-12, box.name
                same += 1
    assert len(slack) == 12 * 3 * 38 and same == 12 * 3 * 14
    assert 0.0 < max(slack) < 1.0


def test_default_and_mesh_are_todays_model_bit_for_bit(tmp_path: Path, meshes: wmm.Robot) -> None:
    """An explicit meshes = "mesh" builds the same geometry as no [collision] section, and the
    same distances, bit for bit; no note about boxes."""
    explicit = wmm.Robot.from_config(
        _variant(tmp_path, TIAGO_PRO + '[collision]\nmeshes = "mesh"\n'))
    assert not any("bounding boxes" in note for note in meshes.notes + explicit.notes)
    for a, b in zip(meshes.collision_model.geometryObjects,
                    explicit.collision_model.geometryObjects, strict=True):
        assert type(a.geometry) is type(b.geometry) and a.placement.isApprox(b.placement, 0.0)
    rng = np.random.default_rng(3)
    q = meshes.random_configuration(rng)
    world = _world(rng, q)
    assert np.array_equal(ObstacleDistances(meshes, world).distances(q, 0.0),
                          ObstacleDistances(explicit, world).distances(q, 0.0))


@pytest.mark.parametrize(("section", "message"), [
    ('[collision]\nmeshes = "capsule"\n',
     "collision.meshes must be one of ['mesh', 'box'], got 'capsule'"),
    ("[collision]\nmeshes = 1\n", "collision.meshes must be one of ['mesh', 'box'], got 1"),
    ('[collision]\nmesh = "box"\n', "unknown key collision.mesh; known: ['meshes']"),
])
def test_bad_collision_key_is_one_line(tmp_path: Path, section: str, message: str) -> None:
    path = _variant(tmp_path, TIAGO_PRO + section)
    with pytest.raises(InputError) as error:
        wmm.Robot.from_config(path)
    assert str(error.value) == f"{path}: {message}"


def test_a_robot_without_meshes_is_unaffected(tmp_path: Path) -> None:
    """The paper's robot (boxes and cylinders): nothing replaced, the same distances."""
    paper = (robots_dir() / "paper.toml").read_text().replace(
        '"../urdf/', f'"{robots_dir().parent}/urdf/')
    default = wmm.Robot.from_config(_variant(tmp_path, paper, "paper.toml"))
    boxed = wmm.Robot.from_config(_variant(tmp_path, paper + '[collision]\nmeshes = "box"\n',
                                           "boxed.toml"))
    assert "collision.meshes = 'box': 0 collision meshes replaced by their bounding boxes" \
        in boxed.notes
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = default.random_configuration(rng)
        world = _world(rng, q)
        assert np.array_equal(ObstacleDistances(default, world).distances(q, 0.0),
                              ObstacleDistances(boxed, world).distances(q, 0.0))


def test_a_bad_value_stops_the_cli_with_one_line(tmp_path: Path, capsys) -> None:
    path = _variant(tmp_path, TIAGO_PRO + '[collision]\nmeshes = "boxes"\n')
    assert main(["simulate", "--robot", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"wmm: error: {path}: collision.meshes must be one of ['mesh', 'box'], "
                   "got 'boxes'")
