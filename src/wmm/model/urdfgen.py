"""The paper's robot as a URDF, generated from its parameter file (paper §2, appendix A).

Kinematic tree (q = [x, y, φ, θ1, θ2], exactly the paper's generalized coordinates)::

    world ─x (prismatic, X)─ ─y (prismatic, Y)─ ─phi (revolute, Z)─ platform
    platform ─theta1 (revolute, Z, at C)─ link1 ─theta2 (revolute, −Y, at height l1)─ link2
    link2 ─(fixed, l2 along the link)─ ee      (the end effector A of eq. 5)
    platform ─(fixed)─ right_wheel, left_wheel (on the axle through P, d behind C), caster

The origin of ``platform`` is the point C of eq. (1): the arm's vertical axis, at the height of
joint 1 (z = 0, so that z_A = l1 + l2 sin θ2 as in eq. 5). The inertias reproduce the paper's
kinetic energy (22):

* platform: mass m0 at C, yaw moment J0; roll and pitch moments of a uniform box (they never
  enter the dynamics of a planar base);
* link 1: mass m1 at height r1 on the axis, yaw moment J1 (a solid cylinder's transverse moments);
* link 2: mass m2 at r2 along the link, isotropic inertia J2·I₃, so its rotational energy is
  ½ J2 [(φ̇ + θ̇1)² + θ̇2²] as in (22);
* wheels: massless, as in the paper (links without an ``<inertial>``); their discs are collision
  shapes too (they stand 7.5 cm out of the platform box, part of the footprint).

θ2 turns about −Y so that θ2 > 0 raises the end effector (z_A grows with sin θ2).

The same robot with wheels of mass m_w and principal moments (I_x, I_y, I_z) (x forward, y the
axle, z up in the wheel frame at the wheel centre), fixed or on continuous joints
``right_wheel_joint``/``left_wheel_joint`` turning about +y: :class:`Wheels`. It builds the
paper's robot both ways for the convergence of the wheels-as-joints model (docs/robots.md); the
default, massless and fixed, is the committed ``urdf/paper_wmm.urdf``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yourdfpy
from lxml import etree
from yourdfpy import urdf as U

from wmm.files.atomic import write_text_atomic
from wmm.model.params import PaperParameters, load_parameters

_EFFORT, _VELOCITY = 1.0e4, 1.0e2
"""URDF requires effort and velocity limits; the paper has none (see wmm.control.limits)."""

_COLORS = {
    "platform": (0.20, 0.35, 0.65, 1.0),
    "link1": (0.85, 0.55, 0.15, 1.0),
    "link2": (0.90, 0.75, 0.20, 1.0),
    "wheel": (0.10, 0.10, 0.10, 1.0),
    "ee": (0.80, 0.10, 0.10, 1.0),
}


def _pose(xyz: tuple[float, float, float],
          rpy: tuple[float, float, float] = (0, 0, 0)) -> np.ndarray:
    """Homogeneous transform from translation and roll-pitch-yaw (URDF convention)."""
    roll, pitch, yaw = rpy
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = xyz
    return T


def _visual(name: str, geometry: U.Geometry, origin: np.ndarray, color: str) -> U.Visual:
    material = U.Material(name=color, color=U.Color(rgba=np.array(_COLORS[color])))
    return U.Visual(name=name, origin=origin, geometry=geometry, material=material)


def _solid(name: str, shape: str, geometry: U.Geometry, origin: np.ndarray,
           inertial: U.Inertial) -> U.Link:
    """A link with one shape, used both as its visual (colour ``name``) and its collision."""
    return U.Link(name=name, inertial=inertial,
                  visuals=[_visual(shape, geometry, origin, name)],
                  collisions=[U.Collision(name=shape, geometry=geometry, origin=origin)])


def _joint(name: str, kind: str, parent: str, child: str, origin: np.ndarray,
           axis: tuple[float, float, float] | None = None,
           limits: tuple[float, float] | None = None) -> U.Joint:
    limit = None
    if limits is not None or kind == "continuous":
        lower, upper = limits or (None, None)
        limit = U.Limit(effort=_EFFORT, velocity=_VELOCITY, lower=lower, upper=upper)
    return U.Joint(name=name, type=kind, parent=parent, child=child, origin=origin,
                   axis=None if axis is None else np.array(axis, dtype=float), limit=limit)


@dataclass(frozen=True)
class Wheels:
    """The driven wheels: mass, principal moments in the wheel frame, and whether jointed."""

    mass: float = 0.0
    moments: tuple[float, float, float] = (0.0, 0.0, 0.0)
    jointed: bool = False

    def inertial(self) -> U.Inertial | None:
        """None for a massless wheel (no ``<inertial>``, as in the paper)."""
        if self.mass == 0 and not any(self.moments):
            return None
        return U.Inertial(origin=np.eye(4), mass=self.mass, inertia=np.diag(self.moments))


def paper_robot_description(params: PaperParameters,
                            wheels: Wheels | None = None) -> yourdfpy.URDF:
    """Build the paper's robot as a yourdfpy URDF object (validated); default wheels: the
    paper's (massless, fixed)."""
    wheels = wheels or Wheels()
    p = params.values()
    g = params.geometry
    length, width, height = g["platform_size"]
    rho1, rho2, wheel_width = g["link1_radius"], g["link2_radius"], g["wheel_width"]
    m0, m1, m2 = p["m0"], p["m1"], p["m2"]
    half_track, wheel_z = p["R"] / 2, -height / 2

    platform_inertia = np.diag([m0 * (width**2 + height**2) / 12,
                                m0 * (length**2 + height**2) / 12, p["J0"]])
    link1_transverse = m1 * (3 * rho1**2 + p["l1"] ** 2) / 12
    platform_box = U.Geometry(box=U.Box(size=np.array([length, width, height])))
    rod1 = U.Geometry(cylinder=U.Cylinder(radius=rho1, length=p["l1"]))
    rod2 = U.Geometry(cylinder=U.Cylinder(radius=rho2, length=p["l2"]))
    links = [
        U.Link(name="world"),
        U.Link(name="base_x"),
        U.Link(name="base_y"),
        _solid("platform", "platform_box", platform_box, _pose((0, 0, -height / 2)),
               U.Inertial(origin=np.eye(4), mass=m0, inertia=platform_inertia)),
        _solid("link1", "link1_rod", rod1, _pose((0, 0, p["l1"] / 2)),
               U.Inertial(origin=_pose((0, 0, p["r1"])), mass=m1,
                          inertia=np.diag([link1_transverse, link1_transverse, p["J1"]]))),
        _solid("link2", "link2_rod", rod2, _pose((p["l2"] / 2, 0, 0), (0, math.pi / 2, 0)),
               U.Inertial(origin=_pose((p["r2"], 0, 0)), mass=m2, inertia=p["J2"] * np.eye(3))),
        U.Link(name="ee", visuals=[
            _visual("ee_ball", U.Geometry(sphere=U.Sphere(radius=1.5 * rho2)), np.eye(4), "ee")]),
    ]
    joints = [
        _joint("x", "prismatic", "world", "base_x", np.eye(4), (1, 0, 0), params.limits["x"]),
        _joint("y", "prismatic", "base_x", "base_y", np.eye(4), (0, 1, 0), params.limits["y"]),
        _joint("phi", "revolute", "base_y", "platform", np.eye(4), (0, 0, 1), params.limits["phi"]),
        _joint("theta1", "revolute", "platform", "link1", np.eye(4), (0, 0, 1),
               params.limits["theta1"]),
        _joint("theta2", "revolute", "link1", "link2", _pose((0, 0, p["l1"])), (0, -1, 0),
               params.limits["theta2"]),
        _joint("ee_fixed", "fixed", "link2", "ee", _pose((p["l2"], 0, 0))),
    ]
    wheel = U.Geometry(cylinder=U.Cylinder(radius=p["r"], length=wheel_width))
    for side, sign in (("right", -1.0), ("left", 1.0)):
        disc = _pose((0, 0, 0), (math.pi / 2, 0, 0))
        links.append(U.Link(
            name=f"{side}_wheel", inertial=wheels.inertial(),
            visuals=[_visual(f"{side}_wheel_disc", wheel, disc, "wheel")],
            collisions=[U.Collision(name=f"{side}_wheel_disc", geometry=wheel, origin=disc)]))
        origin = _pose((-p["d"], sign * half_track, wheel_z))
        joints.append(_joint(f"{side}_wheel_joint", "continuous", "platform", f"{side}_wheel",
                             origin, (0, 1, 0)) if wheels.jointed else
                      _joint(f"{side}_wheel_fixed", "fixed", "platform", f"{side}_wheel", origin))
    caster_radius = p["r"] / 2
    links.append(U.Link(name="caster", visuals=[
        _visual("caster_ball", U.Geometry(sphere=U.Sphere(radius=caster_radius)), np.eye(4),
                "wheel")]))
    joints.append(_joint("caster_fixed", "fixed", "platform", "caster",
                         _pose((length / 2 - caster_radius, 0, wheel_z - p["r"] + caster_radius))))
    robot = yourdfpy.URDF(robot=U.Robot(name="paper_wmm", links=links, joints=joints),
                          build_scene_graph=False, load_meshes=False)
    if not robot.validate():
        raise AssertionError(f"generated URDF does not validate: {robot.errors}")
    return robot


def paper_urdf_string(params: PaperParameters | None = None, wheels: Wheels | None = None) -> str:
    """The URDF text of the paper's robot (default parameters: ``urdf/paper_wmm.toml``)."""
    tree = paper_robot_description(params or load_parameters(), wheels).write_xml()
    return etree.tostring(tree, pretty_print=True, xml_declaration=True, encoding="utf-8").decode()


def write_paper_urdf(param_file: str | Path, out: str | Path) -> Path:
    """``wmm urdf PARAMS -o FILE``: generate the URDF from a parameter file, atomically."""
    return write_text_atomic(out, paper_urdf_string(load_parameters(param_file)))
