"""Arms (and masts, sensors) mounted on a base: ``[[mount]]`` in a robot description.

A description names the base URDF in ``[robot] urdf`` and any number of parts to bolt onto it::

    [[mount]]
    urdf = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
    parent = "base_link"          # a link of the base (or of an earlier mount, prefixed)
    xyz = [0.1, 0.0, 0.25]        # m, the part's root in the parent link's frame
    rpy = [0.0, 0.0, 90.0]        # degrees, URDF roll-pitch-yaw
    prefix = "arm_"               # prepended to every link and joint name of the part

The prefix is applied to the part's XML before anything is built (links, joints, the joints'
parent/child links, mimic leaders, transmissions), so names cannot clash with the base's
(``base_link`` in both) and the part's own root link (``world`` in many arm URDFs) becomes an
ordinary frame. Each part is built on its own (Pinocchio's URDF parser, its inertias checked)
and composed onto the base with ``pin.appendModel`` at the parent link's frame and the placement
``parent_M_root = (R(rpy), xyz)``: the part's root joints hang from the parent link's joint, its
bodies' inertias in that joint's frame, exactly as if one URDF had held a fixed joint there. Its
visual and collision geometries follow with the same placement. The end-effector frame of the
description may be any frame, a mounted one by its prefixed name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from wmm.errors import InputError, shown
from wmm.files.tomlfile import float_array

MOUNT_KEYS = {"urdf", "parent", "xyz", "rpy", "prefix"}
"""The keys of one ``[[mount]]`` table (all but ``urdf`` and ``parent`` optional)."""


@dataclass(frozen=True)
class Mount:
    """One part to compose onto the base: its URDF, where it goes, and its name prefix."""

    urdf: Path
    parent: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Radians (the description file gives degrees)."""
    prefix: str = ""

    def placement(self) -> pin.SE3:
        """parent_M_root: the URDF rotation Rz(yaw) Ry(pitch) Rx(roll) and the translation."""
        return pin.SE3(pin.rpy.rpyToMatrix(*self.rpy), np.array(self.xyz))


def _triple(where: str, value: Any) -> tuple[float, float, float]:
    array = float_array(where, value)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise InputError(f"{where} must be 3 finite numbers, got {shown(value)}")
    return float(array[0]), float(array[1]), float(array[2])


def read_mounts(value: Any, where: str, resolve: Any) -> tuple[Mount, ...]:
    """The ``[[mount]]`` tables (already checked for unknown keys); ``resolve(reference)`` turns
    a URDF reference into a path (package:// or relative to the description)."""
    if not isinstance(value, list):
        raise InputError(f"{where}: mount must be an array of tables ([[mount]])")
    mounts = []
    for index, table in enumerate(value, start=1):
        at = f"{where}: mount {index}"
        for key in ("urdf", "parent"):
            if not isinstance(table.get(key), str) or not table[key]:
                raise InputError(f"{at}: {key} must be given as a string")
        prefix = table.get("prefix", "")
        if not isinstance(prefix, str):
            raise InputError(f"{at}: prefix must be a string, got {shown(prefix)}")
        rpy = _triple(f"{at}: rpy", table.get("rpy", [0.0, 0.0, 0.0]))
        mounts.append(Mount(resolve(table["urdf"]), table["parent"],
                            _triple(f"{at}: xyz", table.get("xyz", [0.0, 0.0, 0.0])),
                            (math.radians(rpy[0]), math.radians(rpy[1]), math.radians(rpy[2])),
                            prefix))
    return tuple(mounts)


def add_prefix(xml: Any, prefix: str) -> None:
    """Prefix every link and joint name of a URDF tree and every reference to one (in place)."""
    if not prefix:
        return
    for path in ("/robot/link/@name", "/robot/joint/@name", "/robot/joint/parent/@link",
                 "/robot/joint/child/@link", "/robot/joint/mimic/@joint",
                 "/robot/transmission/joint/@name"):
        for attribute in xml.xpath(path):
            attribute.getparent().set(attribute.attrname, prefix + attribute)


def compose(model: pin.Model, geometries: list[pin.GeometryModel | None], part: pin.Model,
            part_geometries: list[pin.GeometryModel | None], mount: Mount,
            where: Path) -> tuple[pin.Model, list[pin.GeometryModel | None]]:
    """``part`` appended to ``model`` at the mount's parent frame (pin.appendModel), and each
    geometry model (visual, collision) with its part's; a side without geometry stays without."""
    if not model.existFrame(mount.parent):
        raise InputError(f"{where}: mount parent link {shown(mount.parent)} is not a frame of "
                         "the robot so far")
    clashes = sorted({name for name in part.names[1:] if model.existJointName(name)}
                     | {frame.name for frame in part.frames[1:] if model.existFrame(frame.name)})
    if clashes:
        raise InputError(f"{where}: mounted {mount.urdf.name} has names already in the robot "
                         f"{shown(clashes[:4])}; give the mount a prefix")
    frame, placement = model.getFrameId(mount.parent), mount.placement()
    composed = []
    for own, theirs in zip(geometries, part_geometries, strict=True):
        composed.append(None if own is None or theirs is None else
                        pin.appendModel(model, part, own, theirs, frame, placement)[1])
    return pin.appendModel(model, part, frame, placement), composed
