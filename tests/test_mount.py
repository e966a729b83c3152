"""[[mount]]: an arm from example-robot-data composed onto a base (robots/rover_panda.toml).

Truth from outside the code under test (wmm.model.mount, pin.appendModel):
* the same robot written as ONE URDF by hand (the Panda's names prefixed by text replacement, a
  fixed joint from base_link to its root), parsed by Pinocchio's URDF parser: every matrix
  equal to 1e-12 (entries O(10), round-off of a different order of the same sums);
* mimic joints: the model with the mimic tag removed (two independent fingers) and the
  mimic map G (q̇_finger2 = q̇_finger1): M = Gᵀ M₂ G, h = Gᵀ h₂ and the task equal, to 1e-12;
* the property checks (A S = 0, M SPD, Ṁ − 2C skew and J by finite differences) run on the
  composed robot in tests/test_wheels.py (the ``jointed`` fixture); here it reaches its goal.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.files.data import data_dir, robots_dir
from wmm.model.description import share_dirs

TOL = 1e-12
ROVER_TOML = (robots_dir() / "rover_panda.toml").read_text()
PANDA = share_dirs()[0] / "example-robot-data/robots/panda_description/urdf/panda.urdf"


@pytest.fixture(scope="module")
def rover() -> wmm.Robot:
    return wmm.Robot.from_config("rover_panda")


def _description(folder: Path, text: str, name: str = "robot.toml") -> Path:
    path = folder / name
    path.write_text(text.replace("../urdf/", f"{data_dir()}/"))
    return path


def _one_urdf(folder: Path, mimic: bool = True) -> Path:
    """rover_base.urdf and panda.urdf merged by hand: the Panda's names prefixed "arm_", its
    root fixed to base_link at (0.15, 0, 0.15)."""
    base = (data_dir() / "rover_base.urdf").read_text()
    panda = PANDA.read_text()
    body = panda[panda.index(">", panda.index("<robot")) + 1:panda.rindex("</robot>")]
    body = re.sub(r'(name|link|joint)="panda_', r'\1="arm_panda_', body)
    if not mimic:
        body = re.sub(r"<mimic[^>]*/>", "", body)
    mount = ('<joint name="mount" type="fixed"><parent link="base_link"/>'
             '<child link="arm_panda_link0"/><origin xyz="0.15 0 0.15" rpy="0 0 0"/></joint>')
    path = folder / f"one_{mimic}.urdf"
    path.write_text(base.replace("</robot>", body + mount + "</robot>"))
    return path


def _without_mount(folder: Path, urdf: Path, lock: str = 'prefixes = ["arm_panda_finger"]'
                   ) -> wmm.Robot:
    text = ROVER_TOML[:ROVER_TOML.index("\n[[mount]]")] + "\n[lock]\n" + lock + "\n"
    text = text.replace("../urdf/rover_base.urdf", str(urdf))
    return wmm.Robot.from_config(_description(folder, text, f"{urdf.stem}.toml"))


def _states(robot: wmm.Robot, n: int = 10) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(5)
    return [(robot.random_configuration(rng), rng.normal(size=robot.n_reduced))
            for _ in range(n)]


def test_the_composed_robot_and_what_was_found(rover: wmm.Robot) -> None:
    assert (rover.nq, rover.n_constraints, rover.n_reduced) == (12, 3, 9)
    assert rover.arm_joint_names == [f"arm_panda_joint{i}" for i in range(1, 8)]
    assert rover.ee_frame == "arm_panda_hand_tcp"
    notes = "\n".join(rover.notes)
    assert "mounted panda.urdf on base_link (prefix 'arm_', 8 coordinates)" in notes
    assert rover.visual_model.ngeoms == 3 + 1 + 11  # platform, wheels, caster; Panda's 11


def test_composition_equals_one_hand_merged_urdf(tmp_path: Path, rover: wmm.Robot) -> None:
    """Same joints, bodies and frames; the URDF parser orders the wheel and arm joints in
    another depth-first order, so q is compared through the name permutation."""
    merged = _without_mount(tmp_path, _one_urdf(tmp_path))
    order = [rover.joint_names.index(name) for name in merged.joint_names]
    assert sorted(order) == list(range(rover.nq)) and order != list(range(rover.nq))
    assert merged.arm_joint_names == rover.arm_joint_names  # v and τ: the same order
    assert merged.axle == rover.axle and merged.floor_height == rover.floor_height
    rows = np.ix_(order, order)
    for q, v in _states(rover):
        qm, qdot = q[order], rover.null_space(q) @ v
        assert np.abs(merged.mass_matrix(qm) - rover.mass_matrix(q)[rows]).max() < TOL
        assert np.abs(merged.coriolis_matrix(qm, qdot[order])
                      - rover.coriolis_matrix(q, qdot)[rows]).max() < TOL
        assert np.abs(merged.gravity(qm) - rover.gravity(q)[order]).max() < TOL
        assert np.abs(merged.constraint_matrix(qm)
                      - rover.constraint_matrix(q)[:, order]).max() < TOL
        for f in ("null_space", "input_matrix"):
            assert np.abs(getattr(merged, f)(qm) - getattr(rover, f)(q)[order]).max() < TOL, f
        for f in ("task", "task_jacobian"):
            assert np.abs(getattr(merged, f)(qm) - getattr(rover, f)(q)).max() < TOL, f
        assert np.abs(merged.task_drift(qm, v) - rover.task_drift(q, v)).max() < TOL


def test_mimic_fingers_are_one_coordinate(tmp_path: Path) -> None:
    text = ROVER_TOML.replace('prefixes = ["arm_panda_finger"]', "prefixes = []")
    kept = wmm.Robot.from_config(_description(tmp_path, text))
    two = _without_mount(tmp_path, _one_urdf(tmp_path, mimic=False), "prefixes = []")
    assert kept.nq == 13 and two.nq == 14
    assert "arm_panda_finger_joint2" not in kept.joint_names  # the mimic joint: no coordinate
    # q₂ = G q: each joint by name (the two models order them differently), the second
    # finger copying the first (multiplier 1, offset 0 in panda.urdf)
    G = np.zeros((14, 13))
    for row, name in enumerate(two.joint_names):
        G[row, kept.joint_names.index(name.replace("finger_joint2", "finger_joint1"))] = 1.0
    first, second = (two.joint_names.index(f"arm_panda_finger_joint{i}") for i in (1, 2))
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, qdot = kept.random_configuration(rng), rng.normal(size=13)
        q2, qdot2 = G @ q, G @ qdot
        assert q2[second] == q2[first]
        assert np.abs(kept.mass_matrix(q) - G.T @ two.mass_matrix(q2) @ G).max() < TOL
        h = pin.rnea(kept.model, kept.data, q, qdot, np.zeros(13))
        h2 = pin.rnea(two.model, two.data, q2, qdot2, np.zeros(14))
        assert np.abs(h - G.T @ h2).max() < TOL
        assert np.abs(kept.task(q) - two.task(q2)).max() < TOL


@pytest.mark.parametrize(("edit", "message"), [
    (('parent = "base_link"', 'parent = "deck"'),
     "mount parent link 'deck' is not a frame of the robot so far"),
    (("xyz = [0.15, 0.0, 0.15]", "xyz = [0.15, 0.0]"), r"mount 1: xyz must be 3 finite numbers"),
    (("rpy = [0.0, 0.0, 0.0]", 'rpy = "up"'), r"mount 1: rpy must be numbers"),
    (('prefix = "arm_"', 'prefix = 3'), "mount 1: prefix must be a string"),
    (('prefix = "arm_"', 'pose = 3'), "unknown key mount.pose"),
    (('urdf = "package://example-robot-data/robots/panda', 'urdf = "package://nothere/x'),
     "not found in"),
    (('prefixes = ["arm_panda_finger"]', 'prefixes = ["arm_panda_finger_joint2"]'),
     "joint 'arm_panda_finger_joint2' mimics 'arm_panda_finger_joint1': lock both or neither"),
    (('prefix = "arm_"', 'prefix = "arm_"\n[[mount]]\nurdf = "package://example-robot-data/'
      'robots/panda_description/urdf/panda.urdf"\nparent = "base_link"\nprefix = "arm_"'),
     r"mounted panda.urdf has names already in the robot \['arm_panda_finger_joint1'"),
    (('prefix = "arm_"', 'prefix = ""'), "unknown end-effector frame 'arm_panda_hand_tcp'"),
])
def test_mount_errors(tmp_path: Path, edit: tuple[str, str], message: str) -> None:
    assert edit[0] in ROVER_TOML
    with pytest.raises(wmm.InputError, match=message):
        wmm.Robot.from_config(_description(tmp_path, ROVER_TOML.replace(*edit)))


def test_mount_rotated_and_a_second_part(tmp_path: Path, rover: wmm.Robot) -> None:
    """A yaw of 90° turns the arm about the mount's z axis; a second part (a sensor mast, here
    a second Panda) hangs from a link of the first."""
    turned = wmm.Robot.from_config(_description(tmp_path, ROVER_TOML.replace(
        "rpy = [0.0, 0.0, 0.0]", "rpy = [0.0, 0.0, 90.0]"), "turned.toml"))
    q = np.zeros(rover.nq)
    straight, side = rover.task(q), turned.task(q)
    mount = np.array([0.15, 0.0, 0.25])  # (0.15, 0, 0.15) above the root, itself 0.1 m up
    reach = straight[:3] - mount
    assert np.abs(side[:3] - mount - [-reach[1], reach[0], reach[2]]).max() < TOL
    two = wmm.Robot.from_config(_description(tmp_path, ROVER_TOML.replace(
        '[lock]', '[[mount]]\nurdf = "package://example-robot-data/robots/panda_description/'
        'urdf/panda.urdf"\nparent = "arm_panda_link0"\nxyz = [-0.3, 0.0, 0.0]\n'
        'prefix = "mast_"\n[lock]\nvalues = { mast_panda_joint4 = -90.0 }\n'), "two.toml"))
    # the mast: 7 arm joints and one finger coordinate (its second finger a mimic joint),
    # joint 4 locked by value
    assert two.nq == rover.nq + 7
    assert np.abs(two.task(np.zeros(two.nq)) - straight).max() < TOL


def test_rover_panda_reaches_its_goal(tmp_path: Path) -> None:
    from wmm.cli import main

    assert main(["simulate", "--robot", "rover_panda", "--out", str(tmp_path / "out"),
                 "--no-replay"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["final_position_error_m"] < 0.01 and summary["time_to_goal_s"] < 120
    assert abs(summary["final_task_error"]["phi"]) < 0.01
    assert summary["max_lyapunov_increase"] <= 0.0
    with np.load(tmp_path / "out" / "results.npz") as arrays:
        assert arrays["residual"].max() < 1e-12  # |A q̇|, the three rows
