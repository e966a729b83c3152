"""Real URDFs' quirks: rounded wheel angles, the floor, passive joints, base kinds that do not fit.

Truth from outside the code under test: the URDF's own numbers (rpy = −1.57 is 0.0456° off
−π/2; wheel centres at the root's height, radius 0.1 m: the floor 0.1 m below; the URDF masses
summed by hand), the robot without the quirk (the same file with exact angles or without the
planar root) to 1e-12, and the refusals' messages.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.files.data import data_dir, robots_dir
from wmm.model.description import share_dirs

TOL = 1e-12
BASE = (data_dir() / "rover_base.urdf").read_text()
DESCRIPTION = """[robot]
urdf = "{urdf}"
ee_frame = "base_link"
[base]
wheels = "{wheels}"
"""


def _rover_base(folder: Path, text: str = BASE, wheels: str = "joints",
                name: str = "base") -> wmm.Robot:
    urdf = folder / f"{name}.urdf"
    urdf.write_text(text)
    path = folder / f"{name}.toml"
    path.write_text(DESCRIPTION.format(urdf=urdf, wheels=wheels))
    return wmm.Robot.from_config(path)


def test_rounded_wheel_angles_are_aligned_with_a_note(tmp_path: Path) -> None:
    rounded = _rover_base(tmp_path)
    deviation = math.degrees(math.pi / 2 - 1.57)  # 0.0456°
    for joint in ("right_wheel_joint", "left_wheel_joint"):
        assert f"wheel joint '{joint}' turns {deviation:.3g}° off the axle" in "\n".join(
            rounded.notes)
    exact = _rover_base(tmp_path, BASE.replace('rpy="-1.57 0 0"', f'rpy="{-math.pi / 2!r} 0 0"'),
                        name="exact")
    assert not any("off the axle" in note for note in exact.notes)
    assert rounded.wheel_signs == exact.wheel_signs == (1.0, 1.0)
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = rounded.random_configuration(rng)
        v = rng.normal(size=rounded.n_reduced)
        assert np.abs(rounded.constraint_matrix(q) @ rounded.null_space(q)).max() < TOL
        # the aligned model is the exact-angle one (the wheel inertia turned by 0.0456° about x
        # is a disc's: the same about its axle, and the transverse moments equal)
        for f in ("mass_matrix", "constraint_matrix", "null_space", "gravity"):
            assert np.abs(getattr(rounded, f)(q) - getattr(exact, f)(q)).max() < TOL, f
        qdot = rounded.null_space(q) @ v
        assert np.abs(rounded.coriolis_matrix(q, qdot)
                      - exact.coriolis_matrix(q, qdot)).max() < TOL


def test_wheel_axis_further_off_is_refused(tmp_path: Path) -> None:
    """rpy = −1.56: 0.62° off, 1 − cos = 5.8e-5 > 1e-6; the locked-wheel model still loads."""
    text = BASE.replace('rpy="-1.57 0 0"', 'rpy="-1.56 0 0"')
    with pytest.raises(wmm.InputError, match="wheel joint 'right_wheel_joint' must turn about "
                                             "the axle"):
        _rover_base(tmp_path, text)
    assert _rover_base(tmp_path, text, wheels="locked", name="locked").n_constraints == 1


def test_the_floor_from_the_wheel_contacts(tmp_path: Path, robot: wmm.Robot) -> None:
    rover = _rover_base(tmp_path)
    assert rover.floor_height == 0.0
    assert any("the root 0.1 m above the floor (the wheel contacts): z = 0 is the floor" in note
               for note in rover.notes)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rover.random_configuration(rng)
        pin.framesForwardKinematics(rover.model, rover.data, q)
        for frame in rover.wheel_ids:  # the wheel centres stand r above the floor
            assert abs(rover.data.oMf[frame].translation[2] - 0.1) < 1e-15
        assert abs(rover.task(q)[2] - 0.1) < 1e-15  # ee frame = base_link, the root
    # the paper's URDF has its own planar joints: its floor is where its wheels touch,
    # z = −height/2 − r = −0.1 − 0.15 (urdf/paper_wmm.toml), and z_A stays the paper's
    assert robot.floor_height == pytest.approx(-0.25, abs=1e-15)
    assert wmm.Robot.from_config("paper").floor_height == robot.floor_height
    assert wmm.Robot.from_config("tiago").floor_height == 0.0  # base_footprint is on the floor


def test_passive_casters_are_locked_and_their_mass_kept(tmp_path: Path) -> None:
    rover = _rover_base(tmp_path)
    assert "caster_swivel_joint" not in rover.joint_names
    assert any(note == "passive joints locked: caster_swivel_joint (a caster), "
               "caster_wheel_joint (a caster)" for note in rover.notes)
    # platform 30, wheels 2 × 1.5, caster swivel 0.5 and wheel 0.3 kg (rover_base.urdf)
    assert pin.computeTotalMass(rover.model) == pytest.approx(33.8, abs=1e-12)


def test_a_planar_odom_root_is_locked(tmp_path: Path) -> None:
    text = BASE.replace('<link name="base_link">', '<link name="odom"/><joint name="odom_joint" '
                        'type="planar"><parent link="odom"/><child link="base_link"/>'
                        '<axis xyz="0 0 1"/></joint><link name="base_link">')
    planar = _rover_base(tmp_path, text, name="planar")
    plain = _rover_base(tmp_path)
    assert any("odom_joint (a planar joint (wmm's planar base x, y, phi replaces it))" in note
               for note in planar.notes)
    assert planar.joint_names == plain.joint_names
    q = plain.random_configuration(np.random.default_rng(1))
    assert np.abs(planar.mass_matrix(q) - plain.mass_matrix(q)).max() < TOL


def test_unactuated_wheels_and_four_driven_wheels(tmp_path: Path) -> None:
    third = BASE.replace("</robot>", '<link name="front_wheel_link"/><joint name="front_wheel_'
                         'joint" type="continuous"><parent link="base_link"/><child link="front_'
                         'wheel_link"/><origin xyz="0.25 0 -0.05"/><axis xyz="0 1 0"/></joint>'
                         "</robot>")
    with pytest.raises(wmm.InputError, match=r"the URDF has 3 driven wheel joints \['right_wheel"
                                             r"_joint', 'left_wheel_joint', 'front_wheel_joint'\];"
                                             " a differential drive has two"):
        _rover_base(tmp_path, third, name="third")
    transmissions = "".join(
        f'<transmission name="{side}_transmission"><type>SimpleTransmission</type>'
        f'<joint name="{side}_wheel_joint"/></transmission>' for side in ("right", "left"))
    unactuated = _rover_base(tmp_path, third.replace("</robot>", transmissions + "</robot>"),
                             name="transmitted")
    assert "front_wheel_joint" not in unactuated.joint_names
    assert any("front_wheel_joint (an unactuated wheel (no transmission))" in note
               for note in unactuated.notes)


def test_tiago_pro_is_not_a_differential_drive(tmp_path: Path) -> None:
    urdf = "package://example-robot-data/robots/tiago_pro_description/robots/tiago_pro.urdf"
    assert (share_dirs()[0] / urdf.removeprefix("package://")).is_file()
    for wheels in ('wheel_joints = ["wheel_front_right_joint", "wheel_front_left_joint"]', ""):
        path = tmp_path / "pro.toml"
        path.write_text(f'[robot]\nurdf = "{urdf}"\nee_frame = "arm_left_tool_link"\n'
                        f'[base]\nkind = "differential"\n{wheels}\n')
        with pytest.raises(wmm.InputError, match="the URDF has 4 driven wheel joints"):
            wmm.Robot.from_config(path)


def test_base_kind_must_be_known(tmp_path: Path) -> None:
    path = tmp_path / "kind.toml"
    path.write_text((robots_dir() / "tiago.toml").read_text().replace(
        "[base]\n", '[base]\nkind = "tracked"\n'))
    with pytest.raises(wmm.InputError, match="base.kind must be one of"):
        wmm.Robot.from_config(path)


def test_a_naive_merge_names_the_parser_cause(tmp_path: Path) -> None:
    """An arm pasted into the base's file without a joint to it: urdfdom's own reason."""
    panda = (share_dirs()[0] / "example-robot-data/robots/panda_description/urdf/panda.urdf"
             ).read_text()
    body = panda[panda.index(">", panda.index("<robot")) + 1:panda.rindex("</robot>")]
    with pytest.raises(wmm.InputError, match=r"malformed URDF \(Failed to find root link: Two "
                                             r"root links found: \[base_link\] and "
                                             r"\[panda_link0\]\)"):
        _rover_base(tmp_path, BASE.replace("</robot>", body + "</robot>"), name="naive")


def test_the_viewer_draws_the_floor_at_the_wheel_contacts(tmp_path: Path) -> None:
    """Wheels and caster without visuals: the lowest visual point is the platform's underside,
    0.05 m above the floor (0.1 m axle height − 0.05 m), but the floor is drawn at z = 0."""
    import re

    from wmm.viewer import server as ms
    from wmm.viewer.scene import RobotScene

    text = re.sub(r"<visual>(?:(?!</visual>).)*?<cylinder.*?</visual>", "", BASE, flags=re.S)
    assert text.count("<visual>") == 1
    rover = _rover_base(tmp_path, text, name="bare")
    q = np.zeros(rover.nq)
    with ms.MeshcatServer(port=0) as server:
        scene = RobotScene.of(rover, server.visualizer)
        lowest = scene.geometry_corners(q)[:, 2].min()
        scene.draw(q)
    assert lowest == pytest.approx(0.05, abs=1e-12)
    assert scene.floor == rover.floor_height == 0.0
