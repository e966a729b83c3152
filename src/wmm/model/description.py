"""Robot description files: any mobile manipulator from its URDF(s) and a TOML.

A description (``robots/tiago.toml``, ``robots/paper.toml``)::

    [robot]
    urdf = "package://example-robot-data/robots/tiago_description/robots/tiago.urdf"
                                    # or a path relative to the description file
    ee_frame = "arm_tool_link"      # the end effector A of eq. (5)
    [base]
    kind = "differential"           # or "skid_steer", "omnidirectional" (below)
    wheel_joints = ["wheel_right_joint", "wheel_left_joint"]   # right, left; default: the two
                                    # joints whose name contains "wheel" (passive ones left out)
    planar_joints = ["x", "y", "phi"]   # only if the URDF has them; default: added (below)
    wheel_radius = 0.0985           # optional override (default: the wheel link's cylinder)
    track = 0.4044                  # optional override (default: the wheel joint origins)
    wheels = "locked"               # or "joints": the wheels keep their joints (below)
    casters = [[0.2, 0.0]]          # passive supports' contacts, m in the platform frame
                                    # (default: the URDF's caster links; wmm.model.support)
    [lock]                          # joints frozen by pin.buildReducedModel
    prefixes = ["hand_", "head_"]   # locked at their neutral value
    values = { head_2_joint = -30.0 }   # degrees (revolute) or m (prismatic)
    [inertia]
    accept = ["base_antenna_left_link"]  # links whose unphysical inertia is kept (noted)
    [[mount]]                       # parts composed onto the base (wmm.model.mount), any number
    urdf = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
    parent = "base_link"            # a link of the base (or of an earlier mount)
    xyz = [0.15, 0.0, 0.15]         # m
    rpy = [0.0, 0.0, 0.0]           # degrees
    prefix = "arm_"                 # put before every link and joint name of the part
    [collision]
    meshes = "mesh"                 # or "box": each collision mesh replaced by its bounding
                                    # box (conservative distances; wmm.model.collision_boxes)

The planar base (eq. 1–4) needs q = [x, y, φ, ...] with x, y prismatic along world X, Y and φ
revolute about Z, joints 1–3 of the model (:mod:`wmm.model.base`). A URDF with a fixed root (TIAGo's
``base_footprint``) gets them ahead of its root: a three-joint model PX → PY → RZ with massless
bodies, onto whose φ frame the locked URDF model is appended (pin.appendModel), so the URDF's
root sits at C = (x, y) with heading φ.

By default the wheel joints are locked (fixed): the wheels are massless rollers in the sense of the
paper, their links' inertia part of the platform. With ``wheels = "joints"`` they stay in the model,
one angle each (a continuous joint is built as a revolute one with unbounded limits, nq = nv = 1),
with one rolling constraint per wheel (wmm.model.base, m = 3). The wheel frames are the wheel
joints' child links; the track follows from their origins, the radius from the wheel link's
collision (else visual) cylinder. Every value found is returned as a note (``Robot.notes``) and
logged.

Real URDFs. Passive joints (planar or floating roots, casters, unactuated wheels:
wmm.model.joint_roles) are locked with a note; mimic joints stay mimic joints (Pinocchio's
``mimic=True``: no coordinate of their own; lock a mimic joint and its leader together); wheel
joint axes within 1e-6 (1 − |cos|) of the axle — rounded angles such as ``rpy="-1.57 0 0"`` —
are turned onto it with a note (wmm.model.base_layout.align_wheel_axes). The floor is where the
wheels touch (their centres' height less the radius): when wmm adds the planar base it lifts
the URDF's root so that the floor is z = 0, and z_A is measured from the floor
(``Robot.floor_height``; a URDF with its own planar joints keeps its frame, the note gives the
floor's height in it).

Base kinds. ``kind = "differential"`` (the default) needs exactly two driven wheels: a URDF
with more (four driven wheels called a differential drive) is refused. ``kind =
"omnidirectional"``: mecanum or omni wheels, locked (massless rollers), ``wheel_joints`` any
number ≥ 3 (default: every non-passive "*wheel*" joint) and ``roller_angles`` (degrees, one per
wheel joint; default the standard mecanum layout ±45°); no ``wheels = "joints"`` or ``track``
(wmm.model.omni_base, wmm.model.omni_robot). ``kind = "skid_steer"``: four wheels, two per
side, locked; ``icr_offset`` (m) the ICR line's x in the platform frame (default the wheels'
mean x), built as a differential drive with virtual wheels on that line (wmm.model.skid_steer).
"""

from __future__ import annotations

import importlib.metadata
import io
import logging
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yourdfpy
from lxml import etree

from wmm.errors import InputError, shown
from wmm.files.data import robots_dir
from wmm.files.paths import given_path
from wmm.files.tomlfile import check_sections, float_array, is_number, read_toml
from wmm.model.base import DiffDriveBase
from wmm.model.base_layout import align_wheel_axes, floor_height
from wmm.model.collision_boxes import MESH_KINDS, replace_meshes
from wmm.model.inertia import check_urdf_inertias
from wmm.model.joint_roles import (
    BASE_KINDS,
    check_differential,
    passive_joints,
    passive_note,
    wheel_candidates,
)
from wmm.model.mount import MOUNT_KEYS, Mount, add_prefix, compose, read_mounts
from wmm.model.omni_base import OmniBase
from wmm.model.skid_steer import add_virtual_wheels
from wmm.model.urdf_parser import urdf_parsing

_LOG = logging.getLogger(__name__)
_PACKAGE = "package://"
_SECTIONS = {"robot": {"urdf", "ee_frame", "scenario"},
             "base": {"wheel_joints", "planar_joints", "wheel_radius", "track", "wheels",
                      "kind", "roller_angles", "icr_offset", "casters"},
             "lock": {"prefixes", "values"}, "inertia": {"accept"}, "mount": MOUNT_KEYS,
             "collision": {"meshes"}}
_PLANAR = (("x", pin.JointModelPX, 10.0), ("y", pin.JointModelPY, 10.0),
           ("phi", pin.JointModelRZ, math.pi))
"""The added base joints: name, type, symmetric position limit (the paper URDF's limits)."""
_WHEELS = ("locked", "joints")
_UNBOUNDED = 1e300
"""The position limits written for a continuous joint built as revolute (URDF has no inf);
the model gets ±inf."""


def share_dirs() -> list[Path]:
    """Folders that resolve ``package://NAME/...`` (example-robot-data's share folder)."""
    try:
        share = importlib.metadata.distribution("example-robot-data").locate_file(
            "cmeel.prefix/share")
    except importlib.metadata.PackageNotFoundError:
        return []
    return [Path(str(share))]


def description_path(name_or_path: str | Path) -> Path:
    """A bundled robot's description (``tiago``, ``paper``) or a TOML file's path."""
    path = given_path(name_or_path, "robot (--robot)")
    if path.suffix == ".toml":
        return path
    known = sorted(p.stem for p in robots_dir().glob("*.toml"))
    if path.name not in known or str(path) != path.name:
        raise InputError(f"unknown robot {shown(str(path))}; bundled: {known} (or a .toml "
                         "path)")
    return robots_dir() / f"{path.name}.toml"


@dataclass(frozen=True)
class RobotDescription:
    """A validated description file."""

    source: Path
    urdf: Path
    ee_frame: str
    wheel_joints: tuple[str, ...] | None
    planar_joints: tuple[str, str, str] | None
    wheel_radius: float | None
    track: float | None
    wheels_as_joints: bool = False
    lock_prefixes: tuple[str, ...] = ()
    lock_values: dict[str, float] = field(default_factory=dict)
    accept_inertia: frozenset[str] = frozenset()
    scenario: str | None = None
    """The default scenario: a bundled scenario's name or a path (relative to the file)."""
    mounts: tuple[Mount, ...] = ()
    """Parts composed onto the base URDF (wmm.model.mount), in order."""
    base_kind: str = "differential"
    roller_angles: tuple[float, ...] | None = None
    """Radians, one per wheel joint (omnidirectional bases; None: the standard mecanum layout)."""
    icr_offset: float | None = None
    """m, x_ICR of a skid-steer base in the platform frame (None: the wheels' mean x)."""
    casters: tuple[tuple[float, float], ...] | None = None
    """The passive supports' contact points (x, y) in the platform frame (wmm.model.support)."""
    collision_meshes: str = "mesh"
    """"mesh": the URDF's collision meshes; "box": their bounding boxes
    (wmm.model.collision_boxes)."""


def _names(where: str, value: Any, size: int | None = None) -> tuple[str, ...]:
    if not (isinstance(value, list) and all(isinstance(v, str) for v in value)) or (
            size is not None and len(value) != size):
        count = f"{size} " if size else ""
        raise InputError(f"{where} must be a list of {count}names, got {shown(value)}")
    return tuple(value)


def _positive(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and value > 0):
        raise InputError(f"{where} must be a positive number, got {shown(value)}")
    return float(value)


def resolve_urdf(reference: str, relative_to: Path) -> Path:
    """``package://NAME/...`` in the share folders, else a path relative to the description.

    A package reference stays inside its package's folder: ``package://NAME/../..`` (or an
    absolute path after the package name) is refused.
    """
    if reference.startswith(_PACKAGE):
        rest = reference[len(_PACKAGE):]
        package = rest.split("/", 1)[0]
        inside = os.path.normpath(rest)
        if package in ("", ".", "..") or not inside.startswith(f"{package}/"):
            raise InputError(f"{shown(reference, quoted=False)}: a package:// reference must "
                             "name a file inside its package folder (package://NAME/path, no "
                             "'..' out)")
        for share in share_dirs():
            if (share / inside).is_file():
                return share / inside
        raise InputError(f"{shown(reference, quoted=False)}: not found in "
                         f"{[str(d) for d in share_dirs()]}")
    path = given_path(reference, "robot.urdf")
    return path if path.is_absolute() else relative_to / path


def read_description(path: str | Path) -> RobotDescription:
    """Read and validate a description TOML (unknown keys and wrong types are InputErrors)."""
    path = Path(path)
    raw = read_toml(path, "robot description")
    check_sections(raw, _SECTIONS, str(path), arrays=("mount",))
    robot, base = raw.get("robot", {}), raw.get("base", {})
    lock, inertia = raw.get("lock", {}), raw.get("inertia", {})
    for key in ("urdf", "ee_frame"):
        if not isinstance(robot.get(key), str):
            raise InputError(f"{path}: robot.{key} must be given as a string")
    if not isinstance(robot.get("scenario", ""), str):
        raise InputError(f"{path}: robot.scenario must be a scenario name or path (a string)")
    if base.get("kind", "differential") not in BASE_KINDS:
        raise InputError(f"{path}: base.kind must be one of {list(BASE_KINDS)}, got "
                         f"{shown(base['kind'])}")
    omni = base.get("kind") == "omnidirectional"
    skid = base.get("kind") == "skid_steer"
    if (omni or skid) and (base.get("wheels") == "joints" or "track" in base):
        raise InputError(f"{path}: base.kind = {shown(base['kind'])} takes no base.wheels = "
                         "'joints' or base.track (its wheels are locked, placed by the URDF)")
    if "icr_offset" in base and not (skid and is_number(base["icr_offset"]) and math.isfinite(
            base["icr_offset"])):
        raise InputError(f"{path}: base.icr_offset (m) is a finite number, for base.kind = "
                         "'skid_steer'")
    if not omni and "roller_angles" in base:
        raise InputError(f"{path}: base.roller_angles is for base.kind = 'omnidirectional'")
    meshes = raw.get("collision", {}).get("meshes", "mesh")
    if meshes not in MESH_KINDS:
        raise InputError(f"{path}: collision.meshes must be one of {list(MESH_KINDS)}, got "
                         f"{shown(meshes)}")
    if base.get("wheels", "locked") not in _WHEELS:
        raise InputError(f"{path}: base.wheels must be one of {list(_WHEELS)}, got "
                         f"{shown(base['wheels'])}")
    values = lock.get("values", {})
    if not isinstance(values, dict) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in values.values()):
        raise InputError(f"{path}: lock.values must be a table of joint = finite number")
    return RobotDescription(
        source=path,
        urdf=resolve_urdf(robot["urdf"], path.parent),
        ee_frame=robot["ee_frame"],
        wheel_joints=(_names(f"{path}: base.wheel_joints", base["wheel_joints"],
                             None if omni else 4 if skid else 2)
                      if "wheel_joints" in base else None),
        planar_joints=(_names(f"{path}: base.planar_joints", base["planar_joints"], 3)  # type: ignore[arg-type]
                       if "planar_joints" in base else None),
        wheel_radius=(_positive(f"{path}: base.wheel_radius", base["wheel_radius"])
                      if "wheel_radius" in base else None),
        track=_positive(f"{path}: base.track", base["track"]) if "track" in base else None,
        wheels_as_joints=base.get("wheels") == "joints",
        lock_prefixes=_names(f"{path}: lock.prefixes", lock.get("prefixes", [])),
        lock_values={k: float(v) for k, v in values.items()},
        accept_inertia=frozenset(_names(f"{path}: inertia.accept", inertia.get("accept", []))),
        scenario=_scenario_reference(robot["scenario"], path.parent) if "scenario" in robot
        else None,
        mounts=read_mounts(raw.get("mount", []), str(path),
                           lambda reference: resolve_urdf(reference, path.parent)),
        base_kind=base.get("kind", "differential"),
        roller_angles=_roller_angles(path, base, omni),
        icr_offset=float(base["icr_offset"]) if "icr_offset" in base else None,
        casters=_points(f"{path}: base.casters", base["casters"]) if "casters" in base else None,
        collision_meshes=meshes,
    )


def _roller_angles(path: Path, base: dict[str, Any], omni: bool) -> tuple[float, ...] | None:
    """base.roller_angles (degrees) in radians: one per wheel joint, which must be named."""
    if "roller_angles" not in base:
        return None
    angles = float_array(f"{path}: base.roller_angles", base["roller_angles"])
    named = base.get("wheel_joints")
    if angles.ndim != 1 or not isinstance(named, list) or len(angles) != len(named) or not (
            np.isfinite(angles).all()):
        raise InputError(f"{path}: base.roller_angles must be one finite angle (degrees) per "
                         "joint of base.wheel_joints (name them)")
    return tuple(math.radians(a) for a in angles)


def _points(where: str, value: Any) -> tuple[tuple[float, float], ...]:
    """A non-empty list of [x, y] pairs of finite numbers (m)."""
    if not (isinstance(value, list) and value and all(
            isinstance(p, list) and len(p) == 2 and all(
                isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
                for x in p) for p in value)):
        raise InputError(f"{where} must be a list of [x, y] points (m), got {shown(value)}")
    return tuple((float(x), float(y)) for x, y in value)


def _scenario_reference(reference: str, relative_to: Path) -> str:
    """A path ending in .toml is taken relative to the description; a name is a bundled one."""
    return str(relative_to / reference) if reference.endswith(".toml") else reference


@dataclass
class LoadedURDF:
    """A parsed URDF: its Pinocchio model and geometries, the XML tree, and notes."""

    path: Path
    model: pin.Model
    visual: pin.GeometryModel | None
    collision: pin.GeometryModel | None
    xml: Any
    notes: list[str]


def parse_xml(path: Path) -> Any:
    """The URDF's XML tree (lxml)."""
    path = given_path(path, "URDF file")
    try:
        if not path.is_file():
            raise InputError(f"{path}: " + ("is a folder, not a URDF file" if path.is_dir() else
                                            "no such URDF file"))
        return etree.parse(str(path))
    except OSError as exc:
        raise InputError(f"{path}: cannot read the URDF file ({exc.strerror or exc})") from None
    except etree.XMLSyntaxError as exc:
        cause = shown(str(exc).splitlines()[0], 160, quoted=False)
        raise InputError(f"{path}: malformed URDF ({cause})") from None


def _as_revolute(xml: Any, joints: tuple[str, ...], where: Path) -> None:
    """Rewrite the named continuous joints as revolute ones with unbounded limits (in place)."""
    for name in joints:
        found = xml.xpath("/robot/joint[@name=$name]", name=name)
        if not found:
            raise InputError(f"{where}: no wheel joint {shown(name)} in the URDF")
        joint = found[0]
        if joint.get("type") not in ("continuous", "revolute"):
            raise InputError(f"{where}: wheel joint '{name}' is {joint.get('type')}; wheels as "
                             "joints need continuous or revolute joints")
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = etree.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", str(-_UNBOUNDED))
            limit.set("upper", str(_UNBOUNDED))


def load_urdf(path: Path, package_dirs: list[Path] | None = None,
              accept_inertia: frozenset[str] = frozenset(),
              revolute: tuple[str, ...] = (), prefix: str = "") -> LoadedURDF:
    """Parse a URDF, check its inertias, build its model and geometries.

    The ``revolute`` joints (wheel joints kept in the model) get one coordinate each: if
    continuous, they are built as revolute joints with limits ±inf. Mimic joints stay mimic
    joints (no coordinate of their own: q_m = multiplier · q_leader + offset). A ``prefix`` is
    put in front of every link and joint name first (wmm.model.mount; ``accept_inertia`` then
    names prefixed links). A mesh that cannot be found does not stop the load: the robot comes
    without visuals (or collisions), and a note says so.
    """
    xml = parse_xml(path)
    notes: list[str] = []
    add_prefix(xml, prefix)
    _as_revolute(xml, revolute, path)
    text = etree.tostring(xml, encoding="unicode")
    with urdf_parsing(path):
        description = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=False,
                                         load_meshes=False)
        check_urdf_inertias(description, accept_inertia, notes)
        model = pin.buildModelFromXML(text, mimic=True)
    _unbounded_limits(model, revolute)
    dirs = [str(d) for d in (package_dirs or [])]
    geometries = []
    for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
        try:
            geometries.append(pin.buildGeomFromUrdfString(model, text, kind, package_dirs=dirs)
                              if prefix else
                              pin.buildGeomFromUrdf(model, str(path), kind, package_dirs=dirs))
        except ValueError as exc:
            geometries.append(None)
            notes.append(f"no {str(kind).split('.')[-1].lower()} geometry: "
                         f"{str(exc).splitlines()[0]}")
    return LoadedURDF(path, model, geometries[0], geometries[1], xml, notes)


def _unbounded_limits(model: pin.Model, joints: tuple[str, ...]) -> None:
    """Position limits ±inf for the joints (their URDF limits were ±_UNBOUNDED)."""
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for name in joints:
        index = model.joints[model.getJointId(name)].idx_q
        lower[index], upper[index] = -math.inf, math.inf
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper


def _wheel_joints(xml: Any, where: Path, named: tuple[str, ...] | None,
                  passive: dict[str, str], kind: str) -> tuple[str, ...]:
    """The driven wheel joints: the named ones, else the non-passive joints named "*wheel*";
    a differential drive has two, a skid-steer base four, an omnidirectional one at least
    three."""
    if named is not None:
        for name in named:
            if not xml.xpath("/robot/joint[@name=$name]", name=name):
                raise InputError(f"{where}: no wheel joint {shown(name)} in the URDF")
        return named
    found = wheel_candidates(xml, passive)
    if kind == "omnidirectional":
        if len(found) < 3:
            raise InputError(f"{where}: an omnidirectional base needs at least three wheels; "
                             f"found {len(found)} joints named '*wheel*': {list(found)}")
        return found
    if kind == "skid_steer":
        if len(found) != 4:
            raise InputError(f"{where}: a skid-steer base has four wheels; found {len(found)} "
                             f"joints named '*wheel*': {list(found)}")
        return found
    if len(found) > 2:
        check_differential(xml, (), passive, where)
    if len(found) != 2:
        raise InputError(f"{where}: name the two wheel joints in [base] wheel_joints "
                         f"(found {len(found)} continuous joints named '*wheel*': {list(found)})")
    return found


def _child_link(urdf: LoadedURDF, joint: str) -> str:
    return str(urdf.xml.xpath("/robot/joint[@name=$name]/child/@link", name=joint)[0])


def _cylinder_radius(urdf: LoadedURDF, link: str) -> float | None:
    for kind in ("collision", "visual"):
        radii = urdf.xml.xpath(f"/robot/link[@name=$name]/{kind}/geometry/cylinder/@radius",
                               name=link)
        if radii:
            return float(radii[0])
    return None


def _mimic_leaders(xmls: list[Any]) -> dict[str, str]:
    """Each mimic joint of the URDFs and the joint it follows."""
    return {str(joint.get("name")): str(joint.xpath("mimic/@joint")[0]) for xml in xmls
            for joint in xml.xpath("/robot/joint[mimic]")}


def _lock_list(model: pin.Model, description: RobotDescription, wheels: tuple[str, ...],
               passive: dict[str, str], mimics: dict[str, str]) -> tuple[list[int], np.ndarray]:
    """Joint ids to lock (``wheels`` and the ``passive`` joints among them; a mimic joint with
    its leader) and the configuration they are locked at."""
    names = list(model.names)
    unknown = sorted(set(description.lock_values) - set(names))
    if unknown:
        raise InputError(f"{description.source}: lock.values names unknown joint(s) "
                         f"{shown(unknown)}")

    def chosen(name: str) -> bool:
        return name in wheels or name in passive or name in description.lock_values or (
            name.startswith(description.lock_prefixes))

    q = pin.neutral(model)
    locked = []
    for index, name in enumerate(names[1:], start=1):
        joint = model.joints[index]
        if name in mimics and chosen(name) != chosen(mimics[name]):
            raise InputError(f"{description.source}: joint '{name}' mimics '{mimics[name]}': "
                             "lock both or neither")
        if name in mimics:
            if chosen(name):
                locked.append(index)  # it follows its leader's locked value
        elif chosen(name):
            locked.append(index)
            value = description.lock_values.get(name, 0.0)
            if joint.nq == 2:  # continuous: (cos, sin)
                angle = math.radians(value)
                q[joint.idx_q:joint.idx_q + 2] = math.cos(angle), math.sin(angle)
            elif name in description.lock_values:
                revolute = "Revolute" in joint.shortname() or joint.shortname()[-2] == "R"
                q[joint.idx_q] = math.radians(value) if revolute else value
        elif joint.nq != 1 or joint.nv != 1:
            raise InputError(f"{description.source}: joint '{name}' has {joint.nq} coordinates; "
                             "lock it ([lock]) — every kept joint needs one")
    return locked, q


def _planar_base() -> tuple[pin.Model, int]:
    """x, y, φ (PX, PY, RZ), massless, the paper URDF's limits; returns the φ frame id."""
    base = pin.Model()
    parent = 0
    for name, joint_type, limit in _PLANAR:
        parent = base.addJoint(parent, joint_type(), pin.SE3.Identity(), name,
                               np.array([1e4]), np.array([1e2]), np.array([-limit]),
                               np.array([limit]))
        base.addJointFrame(parent)
    return base, base.getFrameId("phi")


def _append_geometry(base: pin.Model, model: pin.Model, geometry: pin.GeometryModel | None,
                     frame: int, placement: pin.SE3) -> pin.GeometryModel | None:
    """The geometry of ``model`` once appended to ``base`` at ``frame`` (pin.appendModel)."""
    if geometry is None:
        return None
    return pin.appendModel(base, model, pin.GeometryModel(), geometry, frame, placement)[1]


def _set_track(model: pin.Model, frames: tuple[str, str], joints: tuple[str, str] | None,
               track: float, where: Path) -> None:
    """Move the wheels symmetrically about their midpoint to half-track track/2: the wheel
    frames (locked wheels) or, with wheel ``joints``, the joints' placements."""
    if joints is None:
        ids = [model.getFrameId(name) for name in frames]
        parents = [model.frames[i].parentJoint for i in ids]
        placements = [model.frames[i].placement for i in ids]
    else:
        ids = [model.getJointId(name) for name in joints]
        parents = [model.parents[i] for i in ids]
        placements = [model.jointPlacements[i] for i in ids]
    if parents[0] != parents[1]:
        raise InputError(f"{where}: base.track needs both wheels on the same body")
    right, left = (placement.translation.copy() for placement in placements)
    middle, axle = (right + left) / 2, (right - left) / np.linalg.norm(right - left)
    for index, placement, sign in zip(ids, placements, (1.0, -1.0), strict=True):
        placement.translation = middle + sign * track / 2 * axle
        if joints is None:
            frame = model.frames[index]
            frame.placement = placement
            model.frames[index] = frame
        else:
            model.jointPlacements[index] = placement


@dataclass
class BuiltModel:
    """What Robot's constructor needs, and what was found on the way."""

    model: pin.Model
    base: DiffDriveBase | OmniBase
    ee_frame: str
    visual: pin.GeometryModel | None
    collision: pin.GeometryModel | None
    urdf_path: Path
    notes: list[str]


def build_model(description: RobotDescription) -> BuiltModel:
    """The locked model with its planar base, its base description, and the notes."""
    xml = parse_xml(description.urdf)
    passive = passive_joints(xml, description.wheel_joints or ())
    omni = description.base_kind == "omnidirectional"
    skid = description.base_kind == "skid_steer"
    wheels = _wheel_joints(xml, description.urdf, description.wheel_joints, passive,
                           description.base_kind)
    if not (omni or skid):
        check_differential(xml, wheels, passive, description.urdf)
    jointed = description.wheels_as_joints
    urdf = load_urdf(description.urdf, share_dirs(), description.accept_inertia,
                     revolute=wheels if jointed else ())
    notes = urdf.notes
    joint_of = {_child_link(urdf, joint): joint for joint in wheels}
    full, geometries, xmls = _compose_mounts(urdf, description, passive, notes)
    if passive:
        notes.append(passive_note(passive))
    locked, q_lock = _lock_list(full, description, () if jointed else wheels, passive,
                                _mimic_leaders(xmls))
    model, reduced = pin.buildReducedModel(full, [g for g in geometries if g is not None],
                                           locked, q_lock)
    reduced_geometries = list(reduced)
    visual, collision = (None if g is None else reduced_geometries.pop(0) for g in geometries)
    wheel_links = tuple(joint_of) if omni or skid else _right_then_left(
        model, description.planar_joints and description.planar_joints[2], tuple(joint_of))
    radius = _wheel_radius(urdf, description, wheel_links[0], notes)
    floor = floor_height(model, tuple(model.getFrameId(link) for link in wheel_links), radius)
    if description.planar_joints is None:
        root = pin.SE3(np.eye(3), np.array([0.0, 0.0, -floor]))
        base_model, phi_frame = _planar_base()
        visual = _append_geometry(base_model, model, visual, phi_frame, root)
        collision = _append_geometry(base_model, model, collision, phi_frame, root)
        model = pin.appendModel(base_model, model, phi_frame, root)
        planar: tuple[str, ...] = tuple(name for name, _, _ in _PLANAR)
        notes.append("planar base x, y, phi added ahead of the URDF's root, the root "
                     f"{0.0 - floor:.6g} m above the floor (the wheel contacts): z = 0 is the "
                     "floor")
    else:
        planar = description.planar_joints
        notes.append(f"the floor (the wheel contacts) is at z = {floor:.6g} m of the URDF's "
                     "frame; z_A is measured from the URDF's origin")
    if description.collision_meshes == "box" and collision is not None:
        notes.append(f"collision.meshes = 'box': {replace_meshes(collision)} collision meshes "
                     "replaced by their bounding boxes")
    if not model.existFrame(description.ee_frame):
        raise InputError(f"{description.source}: unknown end-effector frame "
                         f"{shown(description.ee_frame)}")
    sides = None
    if skid:
        wheel_links, sides, skid_notes = add_virtual_wheels(model, planar[2], wheel_links,
                                                     description.icr_offset)
        notes += skid_notes
    wheel_joints = (joint_of[wheel_links[0]], joint_of[wheel_links[1]]) if jointed else None
    if wheel_joints:
        notes += align_wheel_axes(model, planar[2], wheel_joints)
    if description.track is not None:
        _set_track(model, (wheel_links[0], wheel_links[1]), wheel_joints, description.track,
                   description.source)
        notes.append(f"track {description.track:g} m (override)")
    wheel_note = (f"the wheels {list(wheels)} are joints (rolling constraints, m = 3)"
                  if jointed else f"the wheels {list(wheels)} among them")
    notes.append(f"locked {len(locked)} joints: prefixes {list(description.lock_prefixes)}, "
                 f"values {list(description.lock_values)}; {wheel_note}")
    base: DiffDriveBase | OmniBase = (
        OmniBase(radius, wheel_links, description.roller_angles, *planar[:3]) if omni else
        DiffDriveBase(radius, x_joint=planar[0], y_joint=planar[1], yaw_joint=planar[2],
                      right_wheel_frame=wheel_links[0], left_wheel_frame=wheel_links[1],
                      wheel_joints=wheel_joints, kind=description.base_kind, side_links=sides))
    return BuiltModel(model, base, description.ee_frame, visual, collision, urdf.path, notes)


def _compose_mounts(urdf: LoadedURDF, description: RobotDescription, passive: dict[str, str],
                    notes: list[str]) -> tuple[pin.Model, list[pin.GeometryModel | None],
                                               list[Any]]:
    """The base URDF's model with every ``[[mount]]`` composed on (wmm.model.mount), its visual
    and collision geometries, and the XML trees (base first); the mounts' passive joints are
    added to ``passive``, their notes to ``notes``."""
    model, geometries, xmls = urdf.model, [urdf.visual, urdf.collision], [urdf.xml]
    for mount in description.mounts:
        part = load_urdf(mount.urdf, share_dirs(), description.accept_inertia,
                         prefix=mount.prefix)
        model, geometries = compose(model, geometries, part.model,
                                    [part.visual, part.collision], mount, description.source)
        passive.update(passive_joints(part.xml, ()))
        xmls.append(part.xml)
        notes += [f"{mount.urdf.name}: {note}" for note in part.notes]
        notes.append(f"mounted {mount.urdf.name} on {mount.parent} (prefix "
                     f"{shown(mount.prefix)}, {part.model.nq} coordinates)")
    return model, geometries, xmls


def _wheel_radius(urdf: LoadedURDF, description: RobotDescription, link: str,
                  notes: list[str]) -> float:
    """The override, else the radius of the wheel link's cylinder (noted)."""
    if description.wheel_radius is not None:
        notes.append(f"wheel radius {description.wheel_radius:g} m (override)")
        return description.wheel_radius
    radius = _cylinder_radius(urdf, link)
    if radius is None:
        raise InputError(f"{description.source}: wheel link '{link}' has no cylinder; give "
                         "base.wheel_radius")
    notes.append(f"wheel radius {radius:g} m (cylinder of {link})")
    return radius


def _right_then_left(model: pin.Model, yaw_joint: str | None,
                     links: tuple[str, ...]) -> tuple[str, str]:
    """Order the wheel frames by their side in the platform frame (right: −y); no yaw joint:
    the model's root frame is the platform's."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    yaw = data.oMi[model.getJointId(yaw_joint)] if yaw_joint else pin.SE3.Identity()
    lateral = [yaw.actInv(data.oMf[model.getFrameId(link)]).translation[1] for link in links]
    ordered = sorted(zip(lateral, links, strict=True))
    return ordered[0][1], ordered[1][1]


def log_notes(source: Path, notes: list[str]) -> None:
    """Log what the description found (the CLI prints the same notes)."""
    for note in notes:
        _LOG.info("%s: %s", source, note)
