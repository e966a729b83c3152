"""How a differential-drive base sits in a Pinocchio model: its joints, axle and wheel joints.

The model's first three joints are the planar base x, y (prismatic) and φ (revolute about z),
coordinates 0, 1, 2 of q. The wheel frames give the axle geometry at the neutral pose (wheel
centres in the platform frame: the axle midpoint P, the half-track b, wmm.model.base.AxleGeometry);
the axle must lie along the platform's y axis, right wheel on −y. Wheel joints, when the wheels are
modelled as joints, must be revolute, carry their wheel frame on the joint axis and turn about
the axle; σ_w = ±1 is the sign of the axis along the platform's y axis. Anything else is an
InputError naming the joint or frame.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from wmm.errors import InputError
from wmm.model.base import AxleGeometry, DiffDriveBase
from wmm.model.omni_base import OmniBase

_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def is_revolute(model: pin.Model, joint: str) -> bool:
    """Whether a joint's coordinate is an angle (its values in scenarios are in degrees)."""
    if not model.existJointName(joint):
        raise InputError(f"unknown joint '{joint}'")
    short = model.joints[model.getJointId(joint)].shortname()
    return "Revolute" in short or short[-2:] in ("RX", "RY", "RZ")


def check_base_joints(model: pin.Model, base: DiffDriveBase | OmniBase) -> None:
    """x, y, φ are the model's first three joints: prismatic x, prismatic y, revolute z."""
    names = (base.x_joint, base.y_joint, base.yaw_joint)
    expected = (("PX", (1, 0, 0)), ("PY", (0, 1, 0)), ("RZ", (0, 0, 1)))
    for index, (name, (kind, _axis)) in enumerate(zip(names, expected, strict=True)):
        if not model.existJointName(name):
            raise InputError(f"unknown base joint '{name}'")
        joint = model.joints[model.getJointId(name)]
        if joint.idx_q != index or joint.idx_v != index or joint.nq != 1:
            raise InputError(f"base joint '{name}' must be joint {index + 1} of the model")
        short = joint.shortname()
        if not short.endswith(kind) and not _is_unaligned(joint, _axis):
            raise InputError(f"base joint '{name}' must be {kind} (got {short})")


def _is_unaligned(joint: pin.JointModel, axis: tuple[int, int, int]) -> bool:
    """Pinocchio names a joint along an axis not X/Y/Z '...Unaligned'; accept our axis."""
    return "Unaligned" in joint.shortname() and np.allclose(joint.extract().axis, axis)


def axle_geometry(model: pin.Model, data: pin.Data, base: DiffDriveBase,
                  wheel_ids: tuple[int, ...]) -> AxleGeometry:
    """Wheel centres in the platform frame (C at the yaw joint) at the neutral pose."""
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    yaw = data.oMi[model.getJointId(base.yaw_joint)]
    right, left = ((yaw.actInv(data.oMf[i])).translation for i in wheel_ids)
    axle = right - left
    if abs(axle[0]) > 1e-9 * max(1.0, abs(axle[1])) or axle[1] >= 0:
        raise InputError("the wheels must sit on a common axle along the platform's y axis, "
                         "right wheel on the -y side")
    radius = base.wheel_radius
    if not (math.isfinite(radius) and radius > 0):
        raise InputError(f"wheel radius must be positive, got {radius}")
    middle = (right + left) / 2
    return AxleGeometry((float(middle[0]), float(middle[1])), float(-axle[1] / 2), radius)


def wheel_joint_axes(model: pin.Model, data: pin.Data, base: DiffDriveBase | OmniBase,
                     wheel_ids: tuple[int, ...]) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """Wheel joints: one coordinate each, carrying their wheel frame on the joint axis,
    the axis along the platform's y axis (σ = ±1)."""
    if base.wheel_joints is None:
        return (), ()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    platform = data.oMi[model.getJointId(base.yaw_joint)].rotation
    indices, signs = [], []
    for name, frame_id in zip(base.wheel_joints, wheel_ids, strict=True):
        if not model.existJointName(name):
            raise InputError(f"unknown wheel joint '{name}'")
        joint_id = model.getJointId(name)
        joint = model.joints[joint_id]
        if joint.nq != 1 or joint.nv != 1 or not is_revolute(model, name):
            raise InputError(f"wheel joint '{name}' must be revolute with one coordinate "
                             f"(got {joint.shortname()}; continuous joints are built as "
                             "revolute by Robot.from_urdf and from_config)")
        frame = model.frames[frame_id]
        axis = pin.getJointJacobian(model, data, joint_id, _WORLD)[3:, joint.idx_v]
        local_axis = data.oMi[joint_id].rotation.T @ axis
        if frame.parentJoint != joint_id or np.linalg.norm(
                np.cross(local_axis, frame.placement.translation)) > 1e-9:
            raise InputError(f"wheel frame '{frame.name}' must sit on the axis of wheel "
                             f"joint '{name}'")
        along = platform.T @ axis
        if abs(abs(along[1]) - 1.0) > 1e-9:
            raise InputError(f"wheel joint '{name}' must turn about the axle (the "
                             f"platform's y axis), its axis is {along.round(6).tolist()}")
        indices.append(joint.idx_v)
        signs.append(math.copysign(1.0, along[1]))
    return tuple(indices), tuple(signs)


AXIS_TOLERANCE = 1e-6
"""How far a wheel joint's axis may be off the axle and still be taken as the axle: 1 − |cos δ|
(δ ≤ 0.081°). URDFs written with rpy="-1.57 0 0" for −π/2 are off by δ = 0.046° (1 − cos δ =
3.2e-7)."""


def align_wheel_axes(model: pin.Model, yaw_joint: str, wheel_joints: tuple[str, ...]) -> list[str]:
    """Turn each wheel joint whose axis is within AXIS_TOLERANCE of the platform's y axis onto
    it exactly (its placement rotated by the smallest rotation that does it, in place), with a
    note of the deviation; a joint further off is left for :func:`wheel_joint_axes` to refuse."""
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    axle = data.oMi[model.getJointId(yaw_joint)].rotation[:, 1]
    notes = []
    for name in wheel_joints:
        joint_id = model.getJointId(name)
        axis = pin.getJointJacobian(model, data, joint_id, _WORLD)[3:, model.joints[joint_id].idx_v]
        cosine = float(axis @ axle)
        if cosine == math.copysign(1.0, cosine) or 1.0 - abs(cosine) > AXIS_TOLERANCE:
            continue
        target = math.copysign(1.0, cosine) * axle
        turn = np.cross(axis, target)
        rotation = pin.exp3(turn / np.linalg.norm(turn) * math.atan2(np.linalg.norm(turn),
                                                                      float(axis @ target)))
        parent = data.oMi[model.parents[joint_id]].rotation
        placement = model.jointPlacements[joint_id]
        placement.rotation = parent.T @ rotation @ parent @ placement.rotation
        model.jointPlacements[joint_id] = placement
        notes.append(f"wheel joint '{name}' turns {math.degrees(math.acos(abs(cosine))):.3g}° "
                     "off the axle (rounded angles in the URDF); aligned with it")
    return notes


def floor_height(model: pin.Model, wheel_frames: tuple[int, ...], radius: float) -> float:
    """The floor's z (world) at the neutral pose: the wheel centres' height less the radius.

    The wheels must stand on one level floor: their centres at the same height (1e-6 m)."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    heights = [float(data.oMf[frame].translation[2]) for frame in wheel_frames]
    if max(heights) - min(heights) > 1e-6:
        names = [model.frames[frame].name for frame in wheel_frames]
        raise InputError(f"the wheels {names} are at different heights {heights} m; they must "
                         "stand on one level floor")
    return sum(heights) / len(heights) - radius
