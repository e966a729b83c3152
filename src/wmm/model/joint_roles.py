"""What the joints of a real URDF are for: driven wheels, passive joints, and the base kind.

A URDF written for a real robot has joints that no controller drives and that a wheeled-base
model must not keep free:

* a **planar or floating root** (an ``odom`` joint): wmm adds its own planar base x, y, φ
  (wmm.model.description), so the URDF's is locked at its neutral (identity) pose;
* **caster swivels and caster wheels** (a joint or child link whose name contains "caster" or
  "swivel"): passive rollers, locked at neutral, their links part of the platform (the massless
  contact of the paper's caster);
* **unactuated wheels**: a continuous joint named "*wheel*" without a ``<transmission>``, in a
  URDF that declares transmissions for its actuated joints.

Each is locked with a note naming it and why (:func:`passive_joints`). The driven wheels left
over must fit the base kind (:func:`check_base_kind`): a differential drive has exactly two; a
URDF with four driven wheels (TIAGo Pro's mecanum base, a skid-steer Husky) is refused as one
instead of being loaded with two of its wheels silently locked.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from wmm.errors import InputError, shown

PASSIVE_WORDS = ("caster", "swivel")
"""Words in a joint's or its child link's name that mark a passive roller."""
BASE_KINDS = ("differential", "omnidirectional", "skid_steer")
"""The base kinds wmm models (docs/robots.md)."""


def passive_joints(xml: Any, driven: tuple[str, ...]) -> dict[str, str]:
    """The URDF's passive joints (see the module docstring) with the reason; ``driven``, the
    driven wheel joints, are never among them."""
    transmitted = set(xml.xpath("/robot/transmission/joint/@name"))
    found = {}
    for joint in xml.xpath("/robot/joint"):
        name, kind = joint.get("name") or "", joint.get("type")
        child = "".join(joint.xpath("child/@link"))
        if name in driven:
            continue
        if kind in ("planar", "floating"):
            found[name] = f"a {kind} joint (wmm's planar base x, y, phi replaces it)"
        elif kind in ("continuous", "revolute") and any(
                word in f"{name} {child}".lower() for word in PASSIVE_WORDS):
            found[name] = "a caster"
        elif kind == "continuous" and "wheel" in name and transmitted and (
                name not in transmitted):
            found[name] = "an unactuated wheel (no transmission)"
    return found


def wheel_candidates(xml: Any, passive: dict[str, str]) -> tuple[str, ...]:
    """Continuous or revolute joints named "*wheel*" that are not passive: the driven wheels."""
    return tuple(j.get("name") for j in xml.xpath("/robot/joint")
                 if "wheel" in (j.get("name") or "") and j.get("name") not in passive
                 and j.get("type") in ("continuous", "revolute"))


def check_differential(xml: Any, driven: tuple[str, ...], passive: dict[str, str],
                       where: Path) -> None:
    """The URDF's driven wheels fit a differential drive: ``driven`` (two) and no others."""
    others = [name for name in wheel_candidates(xml, passive) if name not in driven]
    if others:
        raise InputError(f"{where}: the URDF has {len(driven) + len(others)} driven wheel "
                         f"joints {shown([*driven, *others], 200)}; a differential drive has two "
                         "(casters are recognised by 'caster' in their names, unactuated "
                         "wheels by a missing <transmission>)")


def passive_note(passive: dict[str, str]) -> str:
    """One note listing the passive joints locked and why."""
    return "passive joints locked: " + ", ".join(f"{name} ({why})"
                                                 for name, why in passive.items())
