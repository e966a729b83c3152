"""Robot description files: any differential-drive mobile manipulator from its URDF and a TOML.

A description (``robots/tiago.toml``, ``robots/paper.toml``)::

    [robot]
    urdf = "package://example-robot-data/robots/tiago_description/robots/tiago.urdf"
                                    # or a path relative to the description file
    ee_frame = "arm_tool_link"      # the end effector A of eq. (5)
    [base]
    wheel_joints = ["wheel_right_joint", "wheel_left_joint"]   # right, left; default: the two
                                    # joints whose name contains "wheel"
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
"""

from __future__ import annotations

import importlib.metadata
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
from wmm.files.tomlfile import check_sections, read_toml
from wmm.model.base import DiffDriveBase
from wmm.model.inertia import check_urdf_inertias
from wmm.model.urdf_parser import urdf_parsing

_LOG = logging.getLogger(__name__)
_PACKAGE = "package://"
_SECTIONS = {"robot": {"urdf", "ee_frame", "scenario"},
             "base": {"wheel_joints", "planar_joints", "wheel_radius", "track", "wheels",
                      "casters"},
             "lock": {"prefixes", "values"}, "inertia": {"accept"}}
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
    wheel_joints: tuple[str, str] | None
    planar_joints: tuple[str, str, str] | None
    wheel_radius: float | None
    track: float | None
    wheels_as_joints: bool = False
    lock_prefixes: tuple[str, ...] = ()
    lock_values: dict[str, float] = field(default_factory=dict)
    accept_inertia: frozenset[str] = frozenset()
    scenario: str | None = None
    """The default scenario: a bundled scenario's name or a path (relative to the file)."""
    casters: tuple[tuple[float, float], ...] | None = None
    """The passive supports' contact points (x, y) in the platform frame (wmm.model.support)."""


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
    check_sections(raw, _SECTIONS, str(path))
    robot, base = raw.get("robot", {}), raw.get("base", {})
    lock, inertia = raw.get("lock", {}), raw.get("inertia", {})
    for key in ("urdf", "ee_frame"):
        if not isinstance(robot.get(key), str):
            raise InputError(f"{path}: robot.{key} must be given as a string")
    if not isinstance(robot.get("scenario", ""), str):
        raise InputError(f"{path}: robot.scenario must be a scenario name or path (a string)")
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
        wheel_joints=(_names(f"{path}: base.wheel_joints", base["wheel_joints"], 2)  # type: ignore[arg-type]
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
        casters=_points(f"{path}: base.casters", base["casters"]) if "casters" in base else None,
    )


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
              revolute: tuple[str, ...] = ()) -> LoadedURDF:
    """Parse a URDF, check its inertias, build its model and geometries.

    The ``revolute`` joints (wheel joints kept in the model) get one coordinate each: if
    continuous, they are built as revolute joints with limits ±inf. A mesh that cannot be found
    does not stop the load: the robot comes without visuals (or collisions), and a note says so.
    """
    xml = parse_xml(path)
    notes: list[str] = []
    _as_revolute(xml, revolute, path)
    with urdf_parsing(path):
        description = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
        check_urdf_inertias(description, accept_inertia, notes)
        model = pin.buildModelFromXML(etree.tostring(xml, encoding="unicode"))
    _unbounded_limits(model, revolute)
    dirs = [str(d) for d in (package_dirs or [])]
    geometries = []
    for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
        try:
            geometries.append(pin.buildGeomFromUrdf(model, str(path), kind, package_dirs=dirs))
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


def _wheel_joints(xml: Any, where: Path, named: tuple[str, str] | None) -> tuple[str, str]:
    if named is not None:
        for name in named:
            if not xml.xpath("/robot/joint[@name=$name]", name=name):
                raise InputError(f"{where}: no wheel joint {shown(name)} in the URDF")
        return named
    found = tuple(j.get("name") for j in xml.xpath("/robot/joint") if "wheel" in (
        j.get("name") or "") and j.get("type") in ("continuous", "revolute"))
    if len(found) != 2:
        raise InputError(f"{where}: name the two wheel joints in [base] wheel_joints "
                         f"(found {len(found)} continuous joints named '*wheel*': {list(found)})")
    return found[0], found[1]


def _child_link(urdf: LoadedURDF, joint: str) -> str:
    return str(urdf.xml.xpath("/robot/joint[@name=$name]/child/@link", name=joint)[0])


def _cylinder_radius(urdf: LoadedURDF, link: str) -> float | None:
    for kind in ("collision", "visual"):
        radii = urdf.xml.xpath(f"/robot/link[@name=$name]/{kind}/geometry/cylinder/@radius",
                               name=link)
        if radii:
            return float(radii[0])
    return None


def _lock_list(model: pin.Model, description: RobotDescription,
               wheels: tuple[str, ...]) -> tuple[list[int], np.ndarray]:
    """Joint ids to lock (``wheels`` among them) and the configuration they are locked at."""
    names = list(model.names)
    unknown = sorted(set(description.lock_values) - set(names))
    if unknown:
        raise InputError(f"{description.source}: lock.values names unknown joint(s) "
                         f"{shown(unknown)}")
    q = pin.neutral(model)
    locked = []
    for index, name in enumerate(names[1:], start=1):
        joint = model.joints[index]
        if name in wheels or name in description.lock_values or name.startswith(
                description.lock_prefixes):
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
                     frame: int) -> pin.GeometryModel | None:
    """The geometry of ``model`` once appended to ``base`` at ``frame`` (pin.appendModel)."""
    if geometry is None:
        return None
    return pin.appendModel(base, model, pin.GeometryModel(), geometry, frame,
                           pin.SE3.Identity())[1]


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
    base: DiffDriveBase
    ee_frame: str
    visual: pin.GeometryModel | None
    collision: pin.GeometryModel | None
    urdf_path: Path
    notes: list[str]


def build_model(description: RobotDescription) -> BuiltModel:
    """The locked model with its planar base, its base description, and the notes."""
    wheels = _wheel_joints(parse_xml(description.urdf), description.urdf,
                           description.wheel_joints)
    jointed = description.wheels_as_joints
    urdf = load_urdf(description.urdf, share_dirs(), description.accept_inertia,
                     revolute=wheels if jointed else ())
    notes = urdf.notes
    joint_of = {_child_link(urdf, joint): joint for joint in wheels}
    locked, q_lock = _lock_list(urdf.model, description, () if jointed else wheels)
    geometries = [g for g in (urdf.visual, urdf.collision) if g is not None]
    model, reduced = pin.buildReducedModel(urdf.model, geometries, locked, q_lock)
    reduced_geometries = list(reduced)
    visual = reduced_geometries.pop(0) if urdf.visual is not None else None
    collision = reduced_geometries.pop(0) if urdf.collision is not None else None
    if description.planar_joints is None:
        base_model, phi_frame = _planar_base()
        visual = _append_geometry(base_model, model, visual, phi_frame)
        collision = _append_geometry(base_model, model, collision, phi_frame)
        model = pin.appendModel(base_model, model, phi_frame, pin.SE3.Identity())
        planar: tuple[str, ...] = tuple(name for name, _, _ in _PLANAR)
        notes.append("planar base x, y, phi added ahead of the URDF's root")
    else:
        planar = description.planar_joints
    if not model.existFrame(description.ee_frame):
        raise InputError(f"{description.source}: unknown end-effector frame "
                         f"{shown(description.ee_frame)}")
    wheel_links = _right_then_left(model, planar[2], tuple(joint_of))
    wheel_joints = (joint_of[wheel_links[0]], joint_of[wheel_links[1]]) if jointed else None
    if description.track is not None:
        _set_track(model, wheel_links, wheel_joints, description.track, description.source)
        notes.append(f"track {description.track:g} m (override)")
    radius = description.wheel_radius
    if radius is None:
        radius = _cylinder_radius(urdf, wheel_links[0])
        if radius is None:
            raise InputError(f"{description.source}: wheel link '{wheel_links[0]}' has no "
                             "cylinder; give base.wheel_radius")
        notes.append(f"wheel radius {radius:g} m (cylinder of {wheel_links[0]})")
    else:
        notes.append(f"wheel radius {radius:g} m (override)")
    wheel_note = (f"the wheels {list(wheels)} are joints (rolling constraints, m = 3)"
                  if jointed else f"the wheels {list(wheels)} among them")
    notes.append(f"locked {len(locked)} joints: prefixes {list(description.lock_prefixes)}, "
                 f"values {list(description.lock_values)}; {wheel_note}")
    base = DiffDriveBase(radius, x_joint=planar[0], y_joint=planar[1], yaw_joint=planar[2],
                         right_wheel_frame=wheel_links[0], left_wheel_frame=wheel_links[1],
                         wheel_joints=wheel_joints)
    return BuiltModel(model, base, description.ee_frame, visual, collision, urdf.path, notes)


def _right_then_left(model: pin.Model, yaw_joint: str, links: tuple[str, ...]) -> tuple[str, str]:
    """Order the wheel frames by their side in the platform frame (right: −y)."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    yaw = data.oMi[model.getJointId(yaw_joint)]
    lateral = [yaw.actInv(data.oMf[model.getFrameId(link)]).translation[1] for link in links]
    ordered = sorted(zip(lateral, links, strict=True))
    return ordered[0][1], ordered[1][1]


def log_notes(source: Path, notes: list[str]) -> None:
    """Log what the description found (the CLI prints the same notes)."""
    for note in notes:
        _LOG.info("%s: %s", source, note)
