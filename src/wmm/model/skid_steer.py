"""The skid-steer base (four wheels, two per side) as a differential drive about its ICR line.

Kinematics after Kozłowski & Pazderski (2004, "Modeling and control of a 4-wheel skid-steering
mobile robot"): the platform (body frame at C, v_x forward, v_y lateral, ω yaw rate) turns
about an instantaneous centre of rotation (ICR) whose body-frame x coordinate is held at a
constant x_ICR, so

    v_y + x_ICR ω = 0                                  (the nonholonomic constraint)

which is eq. (1)–(2) of the paper with the axle offset p_x = x_ICR: the lateral velocity of
the point P = C + (x_ICR, p_y) is zero. The wheels of one side turn together (they are geared
or belted together, or commanded the same), and do not slip forward: r ψ̇_side = v_x ∓ b_side ω
(right: −y). Each wheel then slips sideways at ω (x_i − x_ICR), the skid, resisted by the
constraint force λ (ideal: no friction law, no limit on λ; that is the model's assumption, as
is x_ICR constant — in Kozłowski & Pazderski x_ICR is chosen, commonly 0 for a symmetric
robot, and in reality varies with the load and the ground).

So a skid-steer base is the differential-drive model (wmm.model.base) with one virtual wheel
per side at (x_ICR, mean y of the side's wheels), wheel-centre height, radius r: frames added to
the platform body, which the Robot uses as its wheel frames. A side's torque τ_side is the sum
of its two wheels' torques (split equally between them: τ_i = τ_side / 2); a force τ_i / r
along e_f at either wheel of the side has the same generalized force as τ_i / r at the virtual
wheel (the yaw moment of a forward force does not depend on where along x it acts), so
B and Sᵀ B = [[1/r, 1/r], [b/r, −b/r]] ⊕ I are those of the differential drive with
b = the half-track between the sides' mean lateral positions. The wheels are locked (massless
rollers; their links' inertia part of the platform).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wmm.errors import InputError

VIRTUAL_WHEELS = ("skid_right_wheel", "skid_left_wheel")
"""The names of the virtual wheel frames (right, left)."""


def add_virtual_wheels(model: pin.Model, yaw_joint: str, wheel_links: tuple[str, ...],
                       icr_offset: float | None
                       ) -> tuple[tuple[str, str], tuple[tuple[str, ...], tuple[str, ...]],
                                  list[str]]:
    """Add the two virtual wheel frames (right, left) to the platform body, in place; their
    names, the real wheel links of each side (right, left) and notes. ``icr_offset``: x_ICR in
    the platform frame, default the wheels' mean x."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    platform = data.oMi[model.getJointId(yaw_joint)]
    ids = [model.getFrameId(link) for link in wheel_links]
    centres = np.array([platform.actInv(data.oMf[i]).translation for i in ids])
    right, left = centres[centres[:, 1] < 0], centres[centres[:, 1] > 0]
    if len(right) != 2 or len(left) != 2:
        lateral = centres[:, 1].round(4).tolist()
        raise InputError(f"a skid-steer base needs two wheels on each side; the wheels "
                         f"{list(wheel_links)} have lateral positions {lateral} m")
    parents = {model.frames[i].parentJoint for i in ids}
    if len(parents) != 1:
        raise InputError(f"the skid-steer wheels {list(wheel_links)} must all be fixed to the "
                         "platform (one body)")
    parent = parents.pop()
    x_icr = float(centres[:, 0].mean()) if icr_offset is None else icr_offset
    for name, side in zip(VIRTUAL_WHEELS, (right, left), strict=True):
        point = np.array([x_icr, side[:, 1].mean(), side[:, 2].mean()])
        placement = data.oMi[parent].actInv(platform) * pin.SE3(np.eye(3), point)
        model.addFrame(pin.Frame(name, parent, placement, pin.FrameType.OP_FRAME))
    source = "the wheels' mean x" if icr_offset is None else "base.icr_offset"
    notes = [f"skid steer: ICR line at x_ICR = {x_icr:.6g} m ({source}), sides at y = "
             f"{right[:, 1].mean():.6g} and {left[:, 1].mean():.6g} m; the two wheels of a side "
             "turn together, each slips sideways at ω (x_i − x_ICR), the side torque is split "
             "equally"]
    sides = tuple(tuple(link for link, y in zip(wheel_links, centres[:, 1], strict=True)
                        if (y < 0) == right_side) for right_side in (True, False))
    return VIRTUAL_WHEELS, (sides[0], sides[1]), notes
