"""The skid-steer base (Kozłowski & Pazderski's ICR constraint): a four-wheel rover + Panda made
here, and the bundled skid_ur5 (urdf/skid_base.urdf, Husky-like, + the UR5 through [[mount]]).

Truth from outside the code under test: Pinocchio's own frame velocities of the four real
wheels (locked, still frames of the model) for q̇ = S v — the platform's lateral velocity obeys
v_y + x_ICR ω = 0, each wheel rolls forward at r ψ̇_side (no longitudinal slip) and slips
sideways at ω (x_i − x_ICR) (1e-12); the generalized force of each real wheel's force
(τ_side / 2) / r e_f at its centre, summed (Pinocchio's Jacobians), against B τ (1e-12); finite
differences for Ṁ − 2C, J and J̇ v (central, step 1e-6, tolerance 1e-6 as in test_tiago.py).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.files.data import data_dir, robots_dir

FD_STEP, FD_TOL, TOL = 1e-6, 1e-6, 1e-12
WHEELS = {"front_right": (0.2, -0.25), "front_left": (0.2, 0.25), "rear_right": (-0.2, -0.25),
          "rear_left": (-0.2, 0.25)}
SKID_UR5_WHEELS = {"front_right": (0.256, -0.2854), "front_left": (0.256, 0.2854),
                   "rear_right": (-0.256, -0.2854), "rear_left": (-0.256, 0.2854)}
"""urdf/skid_base.urdf's wheel joint origins (m; radius 0.1651 m)."""
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _skid_urdf(folder: Path) -> Path:
    """rover_base.urdf with four wheels at (±0.2, ±0.25) m and no caster."""
    text = (data_dir() / "rover_base.urdf").read_text()
    text = text[:text.index('  <link name="caster_swivel_link">')] + "</robot>\n"
    for side in ("right", "left"):
        text = re.sub(rf'  <link name="{side}_wheel_link">.*?</joint>\n', "", text, flags=re.S)
    wheels = "".join(
        f'<link name="{name}_wheel_link"><inertial><mass value="1.5"/><inertia ixx="0.0040625" '
        f'iyy="0.0040625" izz="0.0075" ixy="0" ixz="0" iyz="0"/></inertial><collision><geometry>'
        f'<cylinder radius="0.1" length="0.05"/></geometry></collision></link>'
        f'<joint name="{name}_wheel_joint" type="continuous"><parent link="base_link"/>'
        f'<child link="{name}_wheel_link"/><origin xyz="{x} {y} 0" rpy="-1.57 0 0"/>'
        '<axis xyz="0 0 1"/></joint>' for name, (x, y) in WHEELS.items())
    path = folder / "skid.urdf"
    path.write_text(text.replace("</robot>", wheels + "</robot>"))
    return path


def _skid_robot(folder: Path, base: str = 'kind = "skid_steer"') -> wmm.Robot:
    text = (robots_dir() / "rover_panda.toml").read_text()
    text = text.replace("../urdf/rover_base.urdf", str(_skid_urdf(folder)))
    text = text.replace('kind = "differential"\nwheels = "joints"', base)
    path = folder / "skid.toml"
    path.write_text(text)
    return wmm.Robot.from_config(path)


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("skid")


@pytest.fixture(scope="module", params=["rover", "skid_ur5"])
def skid(request, folder: Path) -> tuple[wmm.Robot, dict[str, tuple[float, float]]]:
    """A skid-steer robot and its wheels' (x, y) in the platform frame."""
    if request.param == "skid_ur5":
        return wmm.Robot.from_config("skid_ur5"), SKID_UR5_WHEELS
    return _skid_robot(folder), WHEELS


@pytest.mark.parametrize("x_icr", [0.0, 0.05])
def test_kinematics_are_kozlowski_pazderski(folder: Path, x_icr: float) -> None:
    skid = _skid_robot(folder, 'kind = "skid_steer"' + (f"\nicr_offset = {x_icr}" if x_icr
                                                          else ""))
    _check_kinematics(skid, WHEELS, x_icr)


def test_skid_ur5_kinematics() -> None:
    skid = wmm.Robot.from_config("skid_ur5")
    assert skid.arm_joint_names == [f"arm_{joint}_joint" for joint in (
        "shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")]
    assert (skid.nq, skid.n_reduced, skid.params["r"], skid.params["R"]) == (9, 8, 0.1651,
                                                                             0.5708)
    assert skid.floor_height == 0.0
    _check_kinematics(skid, SKID_UR5_WHEELS, 0.0)


def _check_kinematics(skid: wmm.Robot, wheels: dict[str, tuple[float, float]],
                      x_icr: float) -> None:
    assert skid.base_kind == "skid_steer" and skid.n_constraints == 1
    assert any(f"ICR line at x_ICR = {x_icr:g} m" in note for note in skid.notes)
    model, data, r = skid.model, skid.data, skid.params["r"]
    rng = np.random.default_rng(8)
    for _ in range(10):
        q, v = skid.random_configuration(rng), rng.normal(size=skid.n_reduced)
        qdot = skid.null_space(q) @ v
        pin.forwardKinematics(model, data, q, qdot)
        pin.updateFramePlacements(model, data)
        yaw = data.oMi[model.getJointId("phi")]
        twist = pin.getVelocity(model, data, model.getJointId("phi"), pin.LOCAL)
        omega = twist.angular[2]
        assert abs(twist.linear[1] + x_icr * omega) < TOL
        right, left = skid.wheel_speeds(q, v)
        for name, (x, y) in wheels.items():
            frame = model.getFrameId(f"{name}_wheel_link")
            u = yaw.rotation.T @ pin.getFrameVelocity(model, data, frame, _LWA).linear
            assert abs(u[0] - r * (right if y < 0 else left)) < TOL  # no longitudinal slip
            assert abs(u[1] - omega * (x - x_icr)) < TOL  # the skid


def test_side_torques_are_the_wheels_forces(skid) -> None:
    skid, wheels = skid
    r, b = skid.params["r"], skid.params["R"] / 2
    expected = np.eye(skid.n_reduced)
    expected[:2, :2] = [[1 / r, 1 / r], [b / r, -b / r]]
    assert b == pytest.approx(abs(wheels["front_left"][1]), abs=1e-15)
    assert np.abs(skid.reduced_input_matrix() - expected).max() < TOL
    model, data = skid.model, skid.data
    rng = np.random.default_rng(9)
    for _ in range(10):
        q, tau = skid.random_configuration(rng), rng.normal(size=skid.n_inputs)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        forward = np.array([math.cos(q[2]), math.sin(q[2]), 0.0])
        force = np.zeros(skid.nv)
        for name, (_, y) in wheels.items():
            J = pin.getFrameJacobian(model, data, model.getFrameId(f"{name}_wheel_link"), _LWA)
            force += J[:3].T @ forward * (tau[0] if y < 0 else tau[1]) / 2 / r
        B = skid.input_matrix(q)
        assert np.abs(B[:, :2] @ tau[:2] - force).max() < TOL
        S = skid.null_space(q)
        assert np.abs(skid.constraint_matrix(q) @ S).max() < TOL
        assert np.abs(S.T @ B - expected).max() < TOL


def test_mass_matrix_coriolis_and_jacobian(skid) -> None:
    skid, _ = skid
    rng = np.random.default_rng(10)
    for _ in range(5):
        q, v = skid.random_configuration(rng), rng.normal(size=skid.n_reduced)
        qdot = skid.null_space(q) @ v
        M = skid.mass_matrix(q)
        assert np.array_equal(M, M.T) and np.linalg.eigvalsh(M).min() > 0
        Mdot = (skid.mass_matrix(q + FD_STEP * qdot) - skid.mass_matrix(q - FD_STEP * qdot)) / (
            2 * FD_STEP)
        N = Mdot - 2 * skid.coriolis_matrix(q, qdot)
        assert np.abs(N + N.T).max() < FD_TOL
        Xdot = (skid.task(q + FD_STEP * qdot) - skid.task(q - FD_STEP * qdot)) / (2 * FD_STEP)
        assert np.abs(skid.task_jacobian(q) @ v - Xdot).max() < FD_TOL
        Jv_rate = (skid.task_jacobian(q + FD_STEP * qdot) @ v
                   - skid.task_jacobian(q - FD_STEP * qdot) @ v) / (2 * FD_STEP)
        assert np.abs(skid.task_jacobian_rate(q, v) @ v - Jv_rate).max() < FD_TOL
        assert np.abs(skid.task_drift(q, v) - Jv_rate).max() < FD_TOL


@pytest.mark.parametrize(("base", "message"), [
    ('kind = "differential"', "the URDF has 4 driven wheel joints"),
    ('kind = "differential"\nicr_offset = 0.1', "base.icr_offset .* for base.kind = 'skid_steer'"),
    ('kind = "skid_steer"\ntrack = 0.4', "base.kind = 'skid_steer' takes no base.wheels"),
    ('kind = "skid_steer"\nwheel_joints = ["front_right_wheel_joint", "front_left_wheel_joint"]',
     "base.wheel_joints must be a list of 4 names"),
])
def test_description_errors(folder: Path, base: str, message: str) -> None:
    with pytest.raises(wmm.InputError, match=message):
        _skid_robot(folder, base)


def test_skid_rover_reaches_the_rover_goal(folder: Path, tmp_path: Path) -> None:
    from wmm.cli import main

    _skid_robot(folder)
    assert main(["simulate", "rover_panda_reach", "--robot", str(folder / "skid.toml"), "--out",
                 str(tmp_path / "out"), "--no-replay"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["final_position_error_m"] < 0.01
    assert summary["max_lyapunov_increase"] <= 0.0 and summary["max_constraint_residual"] < 1e-12
    assert set(summary["max_abs_tau"]) >= {"tau_r", "tau_l"}  # the side torques


def test_skid_ur5_reaches_its_goal(tmp_path: Path) -> None:
    """`wmm simulate --robot skid_ur5`: its default scenario skid_ur5_reach (the compiled
    kernel: a skid steer is a differential drive about its ICR line)."""
    from wmm.cli import main

    assert main(["simulate", "--robot", "skid_ur5", "--out", str(tmp_path / "out"),
                 "--no-replay"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["final_position_error_m"] < 0.01
    assert summary["time_to_goal_s"] < 120
    assert abs(summary["final_task_error"]["phi"]) < math.radians(1)
    assert summary["max_lyapunov_increase"] <= 0.0 and summary["max_constraint_residual"] < 1e-12
    assert summary["limits_exceeded"] == {}  # the URDF's wheel and UR5 limits (every step)


SKID_LIMITS = {"torque": [0.25, 0.25, 150.0, 150.0, 150.0, 28.0, 28.0, 28.0], "V_max": 0.08,
               "W_max": 3.0, "joint_rate": {"arm_shoulder_lift_joint": 2.0},
               "position": {"arm_shoulder_pan_joint": [-35.0, 35.0]}}
"""Tight limits for skid_ur5_reach: the plain APF needs 0.358 N m on the right side, 0.101 m/s,
4.0°/s, 2.7°/s on the shoulder lift and the pan at −37.2°."""


def test_skid_ur5_limits_from_its_urdf_and_held_by_the_qp() -> None:
    """Defaults: a side's torque bound is twice a wheel's effort (the side's torque is split
    equally), V_max = r ψ̇_max, W_max = r ψ̇_max / b (yourdfpy's reading of the URDFs); the limit
    QP holds tight limits at every step where the plain APF breaks them, and still arrives."""
    import tomllib

    import yourdfpy

    from wmm.control.limits import LimitedController, violations
    from wmm.scenario.limits import parse_limits
    from wmm.scenario.scenario import parse_scenario
    from wmm.simulation.simulate import simulate

    skid = wmm.Robot.from_config("skid_ur5")
    base = yourdfpy.URDF.load(str(data_dir() / "skid_base.urdf"), build_scene_graph=False,
                              load_meshes=False).joint_map
    wheel = base["front_right_wheel_joint"].limit
    assert all(base[f"{name}_wheel_joint"].limit.effort == wheel.effort for name in WHEELS)
    defaults = parse_limits({}, skid)
    assert np.array_equal(defaults.torque[:2], [2 * wheel.effort, 2 * wheel.effort])  # 60 N m
    r, b = 0.1651, 0.2854
    assert defaults.speed[:2] == pytest.approx([r * wheel.velocity, r * wheel.velocity / b],
                                               rel=1e-15)
    assert defaults.torque[2:].tolist() == [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]  # the UR5's
    assert defaults.speed[2:].tolist() == [3.15, 3.15, 3.15, 3.2, 3.2, 3.2]
    raw = tomllib.loads((robots_dir() / "scenarios" / "skid_ur5_reach.toml").read_text())
    scenario = parse_scenario({**raw, "limits": SKID_LIMITS}, skid)
    limits = scenario.limits
    assert limits is not None
    q0 = scenario.start_configuration(skid)
    plain = simulate(skid, scenario.apf(), q0, options=scenario.options)
    excess = violations(skid, limits, plain.extremes)
    for name in ("tau_r", "v1", "v2", "rate_arm_shoulder_lift_joint",
                 "arm_shoulder_pan_joint_range"):
        assert excess[name] > 1e-3, (name, excess[name])
    limited = LimitedController(scenario.apf(), skid, limits)
    run = simulate(skid, limited, q0, options=scenario.options, recorders=limited.recorders())
    worst = violations(skid, limits, run.extremes)
    assert max(worst.values()) <= 1e-8, worst
    assert limited.statistics.slack_evaluations == 0 and limited.statistics.failures == 0
    assert np.abs(run.extremes["tau"][:, 0]).max() >= 0.25 - 1e-9  # the right side at its bound
    assert np.linalg.norm(run.arrays["X"][-1, :3] - scenario.goal_X[:3]) < 0.005


def test_skid_ur5_stands_on_its_four_wheels() -> None:
    """The support is the four wheel contacts (urdf/skid_base.urdf's numbers); the static tip
    margin is the centre of mass's distance to the nearest side of that rectangle, by hand."""
    from wmm.dynamics.contact import static_margin

    skid = wmm.Robot.from_config("skid_ur5")
    support = skid.support
    assert support is not None and support.floor == 0.0
    expected = {f"{name}_wheel_link": point for name, point in SKID_UR5_WHEELS.items()}
    assert set(support.names) == set(expected)
    for name, point in zip(support.names, support.points, strict=True):
        assert np.abs(point - expected[name]).max() < TOL
    rng = np.random.default_rng(12)
    for _ in range(10):
        q = skid.random_configuration(rng)
        com = pin.centerOfMass(skid.model, skid.data, q)[:2] - q[:2]
        x, y = (np.array([[math.cos(q[2]), math.sin(q[2])],
                          [-math.sin(q[2]), math.cos(q[2])]]) @ com)
        hand = min(0.256 - x, x + 0.256, 0.2854 - y, y + 0.2854)
        assert abs(static_margin(skid, q) - hand) < TOL


def test_skid_ur5_centre_of_mass_barrier(tmp_path: Path) -> None:
    """[limits] hold_com on the skid steer: the plain APF's static margin dips to 0.137 m, the
    barrier keeps it ≥ com_margin = 0.145 m at every integrator step and the goal is reached."""
    import tomllib

    from wmm.control.limits import LimitedController
    from wmm.dynamics.contact import static_margin
    from wmm.scenario.scenario import parse_scenario
    from wmm.simulation.simulate import simulate

    skid = wmm.Robot.from_config("skid_ur5")
    raw = tomllib.loads((robots_dir() / "scenarios" / "skid_ur5_reach.toml").read_text())
    scenario = parse_scenario({**raw, "limits": {"hold_com": True, "com_margin": 0.145}}, skid)
    assert scenario.limits is not None
    margin = {"static_margin": lambda robot, terms, tau, t: static_margin(robot, terms.q)}
    q0 = scenario.start_configuration(skid)
    plain = simulate(skid, scenario.apf(), q0, options=scenario.options, recorders=margin)
    assert plain.extremes["static_margin"][0] < 0.145 - 5e-3
    limited = LimitedController(scenario.apf(), skid, scenario.limits)
    run = simulate(skid, limited, q0, options=scenario.options,
                   recorders={**limited.recorders(), **margin})
    assert run.extremes["static_margin"][0] >= 0.145 - 1e-8
    assert limited.statistics.slack_evaluations == 0 and limited.statistics.solves > 0
    assert np.linalg.norm(run.arrays["X"][-1, :3] - scenario.goal_X[:3]) < 0.005
