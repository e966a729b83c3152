"""The omnidirectional base (TIAGo Pro's four mecanum wheels): m = 0, v the base twist, H.

Truth from outside the code under test:
* Pinocchio's own frame velocities: the platform's twist in its frame is v[:3] for q̇ = S v,
  and each wheel centre moves at (v_x − ω y_i, v_y + ω x_i) (1e-12);
* the textbook mecanum kinematics (e.g. Taheri et al. 2015, X layout, l_x, l_y the half
  wheelbase and half track): ψ̇ = (v_x ± v_y ± (l_x + l_y) ω) / r per wheel, with TIAGo Pro's
  URDF numbers l_x = 0.244, l_y = 0.1725 + 0.050675 m, r = 0.0762 m (1e-12);
* finite differences (central, step 1e-6, tolerance 1e-6 as in test_tiago.py) for Ṡ, Ṁ − 2C, J,
  J̇ v; the KKT form of eq. (9) with no constraint rows against the reduced form (1e-9).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.dynamics.kkt import constrained_dynamics
from wmm.dynamics.reduced import configuration_acceleration, reduced_acceleration
from wmm.files.data import robots_dir

FD_STEP, FD_TOL, TOL = 1e-6, 1e-6, 1e-12
LX, LY, R = 0.244, 0.1725 + 0.050675, 0.0762
PRO_TOML = (robots_dir() / "tiago_pro.toml").read_text()
_LOCAL = pin.ReferenceFrame.LOCAL


@pytest.fixture(scope="module")
def pro() -> wmm.Robot:
    return wmm.Robot.from_config("tiago_pro")


@pytest.fixture(scope="module")
def states(pro: wmm.Robot) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(11)
    return [(pro.random_configuration(rng), rng.normal(size=pro.n_reduced)) for _ in range(15)]


def _central(f, q: np.ndarray, direction: np.ndarray) -> np.ndarray:
    return (f(q + FD_STEP * direction) - f(q - FD_STEP * direction)) / (2 * FD_STEP)


def test_sizes_and_what_was_found(pro: wmm.Robot) -> None:
    assert (pro.nq, pro.nv, pro.n_constraints, pro.n_reduced, pro.n_inputs) == (11, 11, 0, 11,
                                                                                12)
    assert pro.base_kind == "omnidirectional" and pro.floor_height == 0.0
    assert pro.arm_joint_names == ["torso_lift_joint", *(f"arm_left_{i}_joint"
                                                         for i in range(1, 8))]
    assert pro.wheel_names == tuple(f"wheel_{side}_link" for side in (
        "front_right", "front_left", "rear_right", "rear_left"))
    assert pro.params["r"] == R
    assert pro.constraint_matrix(np.zeros(11)).shape == (0, 11)
    assert any("roller angles [45.0, -45.0, -45.0, 45.0]°" in note for note in pro.notes)


def test_v_is_the_platform_twist_in_its_own_frame(pro: wmm.Robot, states) -> None:
    model, data = pro.model, pro.data
    yaw = model.getJointId("phi")
    for q, v in states:
        qdot = pro.null_space(q) @ v
        pin.forwardKinematics(model, data, q, qdot)
        pin.updateFramePlacements(model, data)
        twist = pin.getVelocity(model, data, yaw, _LOCAL)
        assert np.abs(twist.linear[:2] - v[:2]).max() < TOL and abs(twist.angular[2] - v[2]) < TOL
        assert np.array_equal(qdot[3:], v[3:])
        yaw_frame = data.oMi[yaw]
        for frame, (x, y) in zip(pro.wheel_ids, pro.axle.positions, strict=True):
            centre = pin.getFrameVelocity(model, data, frame, pin.LOCAL_WORLD_ALIGNED).linear
            local = yaw_frame.rotation.T @ centre
            assert np.abs(local[:2] - [v[0] - v[2] * y, v[1] + v[2] * x]).max() < TOL


def test_wheel_speeds_are_the_mecanum_kinematics(pro: wmm.Robot, states) -> None:
    assert np.abs(np.array(pro.axle.positions)
                  - [(LX, -LY), (LX, LY), (-LX, -LY), (-LX, LY)]).max() < TOL
    for q, v in states:
        vx, vy, w = v[:3]
        textbook = np.array([vx + vy + (LX + LY) * w, vx - vy - (LX + LY) * w,
                             vx - vy + (LX + LY) * w, vx + vy - (LX + LY) * w]) / R
        assert np.abs(pro.wheel_speeds(q, v) - textbook).max() < 1e-10  # entries O(50)


def test_null_space_its_rate_and_the_input(pro: wmm.Robot, states) -> None:
    H = pro.axle.wheel_speed_matrix()
    expected = np.zeros((11, 12))
    expected[:3, :4], expected[3:, 4:] = H.T, np.eye(8)
    assert np.abs(pro.reduced_input_matrix() - expected).max() < TOL
    inverse = pro.reduced_input_inverse
    assert np.abs(pro.reduced_input @ inverse - np.eye(11)).max() < TOL
    spin = np.linalg.svd(H.T)[2][-1]  # the wheel torques that move nothing: (1, −1, −1, 1)/2
    assert np.abs(np.abs(spin) - 0.5).max() < TOL
    for q, v in states:
        S = pro.null_space(q)
        assert np.abs(S.T @ S - np.eye(11)).max() < TOL  # R̃(φ) ⊕ I is orthogonal
        qdot = S @ v
        Sdot = pro.null_space_derivative(q, v)
        assert np.abs(_central(pro.null_space, q, qdot) - Sdot).max() < FD_TOL
        assert np.abs(pro.null_space_rate(q, v) - Sdot @ v).max() < TOL
        B = pro.input_matrix(q)
        assert np.abs(S.T @ B - expected).max() < TOL
        # power: Σ τ_i ψ̇_i = τᵀ Bᵀ q̇ for any wheel torques
        assert np.abs(B[:, :4].T @ qdot - pro.wheel_speeds(q, v)).max() < 1e-10
        # the controllers' torques: the least wheel torques, nothing spent on the spin mode
        tau = inverse @ np.random.default_rng(0).normal(size=11)
        assert abs(tau[:4] @ spin) < TOL


def test_the_shared_constraint_and_input_are_its_own_read_only(pro: wmm.Robot, states) -> None:
    """constraint_and_input (the records' read-only A and B) on the omni base: its no rows and
    its B, not the axle's wheel rows of Robot."""
    for q, _ in states:
        A, B = pro.constraint_and_input(q)
        assert A.shape == (0, pro.nv) and not A.flags.writeable and not B.flags.writeable
        np.testing.assert_array_equal(B, pro.input_matrix(q))


def test_mass_matrix_coriolis_and_task_jacobian(pro: wmm.Robot, states) -> None:
    for q, v in states:
        M = pro.mass_matrix(q)
        assert np.array_equal(M, M.T) and np.linalg.eigvalsh(M).min() > 0
        qdot = pro.null_space(q) @ v
        N = _central(pro.mass_matrix, q, qdot) - 2 * pro.coriolis_matrix(q, qdot)
        assert np.abs(N + N.T).max() < FD_TOL
        J = pro.task_jacobian(q)
        assert J.shape == (4, 11)
        assert np.abs(_central(pro.task, q, qdot) - J @ v).max() < FD_TOL
        Jv_rate = _central(lambda x, v=v: pro.task_jacobian(x) @ v, q, qdot)
        assert np.abs(pro.task_jacobian_rate(q, v) @ v - Jv_rate).max() < FD_TOL
        assert np.abs(pro.task_drift(q, v) - Jv_rate).max() < FD_TOL
        assert np.abs(pro.terms(q, v).J - J).max() < TOL


def test_kkt_form_without_constraints_is_the_reduced_form(pro: wmm.Robot, states) -> None:
    rng = np.random.default_rng(3)
    for q, v in states:
        tau = rng.normal(size=pro.n_inputs)
        terms = pro.terms(q, v)
        reduced = configuration_acceleration(pro, terms, reduced_acceleration(pro, terms, tau))
        motion = constrained_dynamics(pro, q, terms.qdot, tau)
        assert np.asarray(motion.lam).shape == (0,)
        assert np.abs(motion.qddot - reduced).max() < 1e-9


def _description(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "pro.toml"
    path.write_text(text)
    return path


def test_roller_angles_given(tmp_path: Path, pro: wmm.Robot) -> None:
    """The 'O' layout (every roller turned the other way): front right
    ψ̇ = (v_x − v_y + (l_y − l_x) ω) / r, and so on (u_i · d_i / (r cos β_i) by hand)."""
    text = PRO_TOML.replace('"wheel_rear_right_joint", "wheel_rear_left_joint"]',
                            '"wheel_rear_right_joint", "wheel_rear_left_joint"]\n'
                            "roller_angles = [-45.0, 45.0, 45.0, -45.0]")
    flipped = wmm.Robot.from_config(_description(tmp_path, text))
    d = LY - LX
    expected = np.array([[1, -1, d], [1, 1, -d], [1, 1, d], [1, -1, -d]]) / R
    assert np.abs(flipped.axle.wheel_speed_matrix() - expected).max() < 1e-10
    assert flipped.joint_names == pro.joint_names


@pytest.mark.parametrize(("edit", "message"), [
    (("[base]\n", '[base]\nwheels = "joints"\n'),
     "base.kind = 'omnidirectional' takes no base.wheels"),
    (("[base]\n", "[base]\ntrack = 0.5\n"), "base.kind = 'omnidirectional' takes no base.wheels"),
    (("[base]\n", "[base]\nroller_angles = [45.0, 45.0]\n"),
     "roller_angles must be one finite angle"),
    (("[base]\n", "[base]\nroller_angles = [45.0, 45.0, 45.0, 45.0]\n"),
     r"the wheels cannot move the platform in every direction \(their roller geometry has "
     r"rank < 3\)"),
    (("[base]\n", "[base]\nroller_angles = [90.0, 45.0, 45.0, 45.0]\n"),
     "a roller angle of ±90° transmits no rolling"),
    (('kind = "omnidirectional"', 'kind = "differential"'),
     "base.wheel_joints must be a list of 2 names"),
])
def test_description_errors(tmp_path: Path, edit: tuple[str, str], message: str) -> None:
    with pytest.raises(wmm.InputError, match=message):
        wmm.Robot.from_config(_description(tmp_path, PRO_TOML.replace(*edit)))


def test_roller_angles_only_for_omnidirectional_bases(tmp_path: Path) -> None:
    text = (robots_dir() / "tiago.toml").read_text().replace(
        "[base]\n", "[base]\nroller_angles = [45.0, -45.0]\n")
    with pytest.raises(wmm.InputError, match="base.roller_angles is for base.kind = "
                                             "'omnidirectional'"):
        wmm.Robot.from_config(_description(tmp_path, text))


def test_tiago_pro_reaches_its_goal(tmp_path: Path) -> None:
    """`wmm simulate --robot tiago_pro`: the readable closed loop (the kernel knows the
    differential drive only), every sample's V non-increasing."""
    from wmm.cli import main

    assert main(["simulate", "--robot", "tiago_pro", "--out", str(tmp_path / "out"),
                 "--no-replay"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["final_position_error_m"] < 0.01 and summary["time_to_goal_s"] < 60
    assert abs(summary["final_task_error"]["phi"]) < math.radians(1)
    assert summary["max_lyapunov_increase"] <= 0.0
    assert set(summary["max_abs_tau"]) == {
        *(f"tau_wheel_{side}_link" for side in ("front_right", "front_left", "rear_right",
                                                "rear_left")),
        "tau_torso_lift_joint", *(f"tau_arm_left_{i}_joint" for i in range(1, 8))}
    with np.load(tmp_path / "out" / "results.npz") as arrays:
        # the base slid sideways in its own frame (v_y, which a differential drive cannot
        # have: 15 mm/s at most here, the arm doing most of the sideways reach)
        assert np.abs(arrays["v"][:, 1]).max() > 0.01
        assert arrays["v"].shape[1] == 11 and arrays["wheel_speed"].shape[1] == 4


def test_posture_spring_acts_on_the_arm_rates_only(pro: wmm.Robot) -> None:
    """controller.posture on an omnidirectional base: u −= K_p (θ − θ_ref) on v[3:] (the arm
    rates), nothing on v_x, v_y, ω (exact: the same arithmetic otherwise)."""
    import tomllib

    from wmm.scenario.scenario import parse_scenario

    raw = tomllib.loads((robots_dir() / "scenarios" / "tiago_pro_reach.toml").read_text())
    plain = parse_scenario(raw, pro)
    raw["controller"]["posture"] = {"gain": 2.0, "reference": {"arm_left_4_joint": -60.0}}
    sprung = parse_scenario(raw, pro)
    q = plain.start_configuration(pro)
    terms = pro.terms(q, np.random.default_rng(5).normal(size=pro.n_reduced))
    difference = sprung.apf().reduced_force(terms) - plain.apf().reduced_force(terms)
    expected = np.zeros(pro.n_reduced)
    arm_4 = pro.joint_names.index("arm_left_4_joint")
    expected[arm_4] = -2.0 * (q[arm_4] - math.radians(-60.0))  # v index = q index for m = 0
    assert np.abs(difference - expected).max() < 1e-12


def test_tiago_pro_stands_on_its_four_wheels(pro: wmm.Robot) -> None:
    """The support is the four mecanum wheels' contacts, (±l_x, ±l_y) on the floor z = 0."""
    support = pro.support
    assert support is not None and support.floor == 0.0
    assert support.names == pro.wheel_names
    assert np.abs(support.points - [(LX, -LY), (LX, LY), (-LX, -LY), (-LX, LY)]).max() < TOL
