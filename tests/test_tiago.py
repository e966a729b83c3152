"""TIAGo from its description file: loading, errors, and the paper robot's property tests.

Truth from outside the code under test: finite differences (step 1e-6, central; truncation
~1e-12·|f'''|, round-off ~1e-16·|f|/1e-6 ≤ 1e-8 for TIAGo's O(50) entries, hence 1e-6), the
algebraic identities A S = 0 and Sᵀ B = the closed form of wmm.model.base (1e-12), and the paper's
robot loaded the old way (from_urdf) against the same robot from ``robots/paper.toml``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import wmm
from wmm.files.data import robots_dir

FD_STEP, FD_TOL, TOL = 1e-6, 1e-6, 1e-12
TIAGO_TOML = (robots_dir() / "tiago.toml").read_text()


@pytest.fixture(scope="module")
def tiago() -> wmm.Robot:
    return wmm.Robot.from_config("tiago")


@pytest.fixture(scope="module")
def tiago_states(tiago: wmm.Robot) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(7)
    return [(tiago.random_configuration(rng), rng.normal(size=tiago.n_reduced))
            for _ in range(20)]


def _central(f, q: np.ndarray, direction: np.ndarray) -> np.ndarray:
    return (f(q + FD_STEP * direction) - f(q - FD_STEP * direction)) / (2 * FD_STEP)


def test_tiago_sizes_and_what_was_found(tiago: wmm.Robot) -> None:
    assert (tiago.nq, tiago.nv, tiago.n_reduced) == (11, 11, 10)
    assert tiago.joint_names == ["x", "y", "phi", "torso_lift_joint",
                                 *(f"arm_{i}_joint" for i in range(1, 8))]
    assert tiago.params["r"] == 0.0985  # the wheel links' collision cylinders
    assert tiago.params["R"] == pytest.approx(2 * 0.2022, abs=1e-15)  # wheel joint origins
    assert tiago.axle.offset == pytest.approx((0.0, 0.0), abs=1e-15)
    assert any("wheel radius 0.0985 m" in note for note in tiago.notes)
    assert tiago.visual_model.ngeoms > 50 and tiago.collision_model.ngeoms > 50


def test_tiago_mass_matrix_spd_and_coriolis_skew(tiago: wmm.Robot, tiago_states) -> None:
    for q, v in tiago_states:
        M = tiago.mass_matrix(q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0
        qdot = tiago.null_space(q) @ v
        Mdot = _central(tiago.mass_matrix, q, qdot)
        N = Mdot - 2 * tiago.coriolis_matrix(q, qdot)
        assert np.abs(N + N.T).max() < FD_TOL


def test_tiago_constraint_null_space_and_input(tiago: wmm.Robot, tiago_states) -> None:
    r, b = tiago.params["r"], tiago.params["R"] / 2
    expected = np.eye(tiago.n_reduced)
    expected[:2, :2] = [[1 / r, 1 / r], [b / r, -b / r]]
    for q, _ in tiago_states:
        S = tiago.null_space(q)
        assert np.abs(tiago.constraint_matrix(q) @ S).max() < TOL
        assert np.linalg.matrix_rank(S) == tiago.n_reduced
        assert np.abs(S.T @ tiago.input_matrix(q) - expected).max() < TOL
    assert np.abs(tiago.reduced_input_matrix() - expected).max() < TOL


def test_tiago_task_jacobian_and_drift_against_finite_differences(tiago: wmm.Robot,
                                                                    tiago_states) -> None:
    for q, v in tiago_states:
        qdot = tiago.null_space(q) @ v
        J = tiago.task_jacobian(q)
        assert J.shape == (4, 10)
        assert np.abs(_central(tiago.task, q, qdot) - J @ v).max() < FD_TOL
        terms = tiago.terms(q, v)
        assert np.abs(terms.J - J).max() < TOL
        # J̇ v: d/dt (J v) at fixed v along q̇ = S v
        Jv_rate = _central(lambda x, v=v: tiago.task_jacobian(x) @ v, q, qdot)
        assert np.abs(tiago.task_jacobian_rate(q, v) @ v - Jv_rate).max() < FD_TOL
        assert np.abs(tiago.task_drift(q, v) - Jv_rate).max() < FD_TOL


def test_paper_robot_from_its_description_is_the_paper_robot(robot: wmm.Robot, states) -> None:
    config = wmm.Robot.from_config("paper")
    assert config.joint_names == robot.joint_names
    assert config.axle == robot.axle
    for q, v in states[:20]:
        qdot = robot.null_space(q) @ v
        for f in ("mass_matrix", "gravity", "constraint_matrix", "null_space", "input_matrix",
                  "task_jacobian"):
            assert np.array_equal(getattr(config, f)(q), getattr(robot, f)(q)), f
        assert np.array_equal(config.coriolis_matrix(q, qdot), robot.coriolis_matrix(q, qdot))


def _description(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "robot.toml"
    path.write_text(text)
    return path


def test_overrides_of_radius_and_track(tmp_path: Path) -> None:
    text = TIAGO_TOML.replace('[base]\n', '[base]\nwheel_radius = 0.1\ntrack = 0.5\n')
    robot = wmm.Robot.from_config(_description(tmp_path, text))
    assert robot.params["r"] == 0.1
    assert robot.params["R"] == pytest.approx(0.5, abs=1e-15)
    assert robot.reduced_input_matrix()[1, 0] == pytest.approx(0.25 / 0.1, rel=1e-14)


def test_lock_values_in_degrees(tmp_path: Path) -> None:
    text = TIAGO_TOML.replace('prefixes = ["hand_", "head_"]',
                              'prefixes = ["hand_", "head_"]\nvalues = { arm_1_joint = 30.0 }')
    robot = wmm.Robot.from_config(_description(tmp_path, text))
    full = wmm.Robot.from_config("tiago")
    assert "arm_1_joint" not in robot.joint_names and robot.n_reduced == 9
    q_full = np.zeros(11)
    q_full[4] = math.radians(30.0)
    q = np.delete(q_full, 4)
    assert np.abs(robot.task(q) - full.task(q_full)).max() < TOL


@pytest.mark.parametrize(("edit", "message"), [
    (('ee_frame = "arm_tool_link"', 'ee_frame = "nose"'), "unknown end-effector frame 'nose'"),
    (('wheel_joints = ["wheel_right_joint", "wheel_left_joint"]', 'wheel_joints = ["a", "b"]'),
     "no wheel joint 'a'"),
    (('wheel_joints = ["wheel_right_joint", "wheel_left_joint"]', ''),
     None),  # found by name: still loads
    (('[base]', '[base]\nspeed = 1'), "unknown key base.speed"),
    (('accept = ["base_antenna_left_link", "base_antenna_right_link"]', ''),
     "base_antenna_left_link': negative principal moment"),
    (('tiago.urdf', 'nothere.urdf'), "not found in"),
])
def test_description_errors(tmp_path: Path, edit: tuple[str, str], message: str | None) -> None:
    path = _description(tmp_path, TIAGO_TOML.replace(*edit))
    if message is None:
        assert wmm.Robot.from_config(path).base.right_wheel_frame == "wheel_right_link"
        return
    with pytest.raises(wmm.InputError, match=message.replace("(", r"\(")):
        wmm.Robot.from_config(path)


def test_no_wheel_joints_found(tmp_path: Path) -> None:
    paper = (robots_dir() / "paper.toml").read_text()
    text = paper.replace('wheel_joints = ["right_wheel_fixed", "left_wheel_fixed"]', "")
    text = text.replace("../urdf/", f"{robots_dir().parent / 'urdf'}/")
    with pytest.raises(wmm.InputError, match="name the two wheel joints"):
        wmm.Robot.from_config(_description(tmp_path, text))


def test_urdf_that_does_not_parse_and_missing_mesh(tmp_path: Path, robot: wmm.Robot) -> None:
    source = robot.urdf_path.read_text()
    broken = tmp_path / "broken.urdf"
    broken.write_text(source[: len(source) // 2])
    paper = (robots_dir() / "paper.toml").read_text()
    with pytest.raises(wmm.InputError, match="malformed URDF"):
        wmm.Robot.from_config(_description(tmp_path, paper.replace("../urdf/paper_wmm.urdf",
                                                                   str(broken))))
    meshless = tmp_path / "meshless.urdf"
    meshless.write_text(source.replace('<sphere radius="0.075"/>',
                                       '<mesh filename="package://nothere/caster.stl"/>'))
    loaded = wmm.Robot.from_config(_description(tmp_path, paper.replace(
        "../urdf/paper_wmm.urdf", str(meshless))))
    assert loaded.visual_model is None
    assert any(note.startswith("no visual geometry: Mesh package://nothere/caster.stl")
               for note in loaded.notes)
    assert loaded.n_reduced == 4
    continuous = tmp_path / "continuous.urdf"
    continuous.write_text(source.replace('<joint name="theta1" type="revolute">',
                                         '<joint name="theta1" type="continuous">'))
    with pytest.raises(wmm.InputError, match="joint 'theta1' has 2 coordinates; lock it"):
        wmm.Robot.from_config(_description(tmp_path, paper.replace(
            "../urdf/paper_wmm.urdf", str(continuous))))


def test_unknown_bundled_robot() -> None:
    with pytest.raises(wmm.InputError, match="unknown robot 'r2d2'"):
        wmm.Robot.from_config("r2d2")


# ---- redundancy: the controller's null-space terms --------------------------------------------

SCENARIO = robots_dir() / "scenarios" / "tiago_reach.toml"


def test_lyapunov_rate_with_joint_damping_and_posture(tiago: wmm.Robot, tiago_states) -> None:
    """dV/dt along the closed loop (central differences of V) = −Ẋᵀ K_D Ẋ − vᵀ D v."""
    from wmm.control.apf import APFController
    from wmm.simulation.simulate import ClosedLoop

    rng = np.random.default_rng(3)
    D = np.diag(rng.uniform(0.5, 2.0, tiago.n_reduced))
    controller = APFController.create(
        np.array([1.0, 0.5, 0.7, 0.3]), np.array([1.0, 2.0, 1.5, 1.0]),
        np.array([2.0, 2.0, 2.0, 1.0]), joint_damping=D,
        posture_gain=rng.uniform(0.5, 2.0, tiago.nq - 3),
        posture_reference=rng.uniform(-1.0, 1.0, tiago.nq - 3))
    loop = ClosedLoop(tiago, controller)
    for q, v in tiago_states:
        y = np.concatenate((q, v))
        ydot = loop(0.0, y)
        rate = _central(lambda s: controller.lyapunov(loop.state_terms(0.0, s)), y, ydot)
        Xdot = tiago.task_jacobian(q) @ v
        expected = -Xdot @ controller.KD @ Xdot - v @ D @ v
        assert abs(rate - expected) < FD_TOL * max(1.0, abs(expected))


def test_tiago_reaches_the_goal_with_monotone_lyapunov(tiago: wmm.Robot) -> None:
    from dataclasses import replace

    from wmm.scenario.scenario import load_scenario
    from wmm.simulation.simulate import simulate

    scenario = load_scenario(SCENARIO, tiago)
    options = replace(scenario.options, sample_dt=0.5)
    result = simulate(tiago, scenario.apf(), scenario.start_configuration(tiago),
                      options=options)
    a = result.arrays
    assert result.status == "completed"
    error = np.linalg.norm(a["X"][:, :3] - scenario.goal_X[:3], axis=1)
    assert error[-1] < 0.01 and abs(a["X"][-1, 3] - scenario.goal_X[3]) < 0.01
    assert np.diff(a["V"]).max() <= 1e-9 * a["V"][0]
    assert a["detJ"].min() > 0.1  # manipulability √det(J Jᵀ): far from singular throughout
    J = tiago.task_jacobian(a["q"][-1])
    assert a["detJ"][-1] == pytest.approx(math.sqrt(np.linalg.det(J @ J.T)), rel=1e-12)


def test_posture_reference_and_scenario_errors(tiago: wmm.Robot) -> None:
    import tomllib

    from wmm.scenario.scenario import parse_scenario

    raw = tomllib.loads(SCENARIO.read_text())
    raw["controller"]["posture"] = {"gain": 2.0, "reference": {"arm_4_joint": 90.0}}
    scenario = parse_scenario(raw, tiago)
    q0 = scenario.start_configuration(tiago)
    expected = q0[3:].copy()
    expected[4] = math.radians(90.0)
    assert np.array_equal(scenario.posture_reference, expected)
    assert np.array_equal(scenario.apf().posture_gain, 2.0 * np.eye(8))
    for key, value, message in [
        ("joint_damping", [1.0, 2.0], "joint_damping must be one number or 10 numbers"),
        ("joint_damping", -1.0, "joint damping must be symmetric positive semi-definite"),
        ("posture", {"reference": {}}, "posture must be a table with gain"),
        ("posture", {"gain": 1.0, "reference": {"x": 1.0}}, "must name joints of"),
    ]:
        bad = tomllib.loads(SCENARIO.read_text())
        bad["controller"][key] = value
        with pytest.raises(wmm.InputError, match=message):
            parse_scenario(bad, tiago)


@pytest.mark.parametrize(("name", "constraints"), [("tiago", 1), ("tiago_wheels", 3)])
def test_cli_simulate_tiago(tmp_path: Path, name: str, constraints: int) -> None:
    import json

    from wmm.cli import main

    short = tmp_path / "short.toml"
    short.write_text(SCENARIO.read_text().replace("t_final = 120.0", "t_final = 2.0"))
    assert main(["simulate", "--robot", name, str(short), "--out", str(tmp_path / "out"),
                 "--no-replay"]) == 0
    robot = wmm.Robot.from_config(name)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert set(summary["final_q"]) == set(robot.joint_names)
    assert set(summary["max_abs_tau"]) == {"tau_r", "tau_l",
                                           *(f"tau_{j}" for j in robot.arm_joint_names)}
    with np.load(tmp_path / "out" / "results.npz") as arrays:
        assert arrays["lam"].reshape(len(arrays["t"]), -1).shape[1] == constraints
    assert main(["simulate", "--robot", "r2d2", str(short)]) == 2


def test_inverse_task_with_free_arm_joints_stays_within_the_limits(tiago: wmm.Robot) -> None:
    """Targets X = task(q) of 20 seeded configurations within the limits, solved with the base
    placed (x, y fixed) and with nothing fixed; the task residual is checked by Pinocchio's
    forward kinematics of the returned q."""
    lower, upper = tiago.model.lowerPositionLimit, tiago.model.upperPositionLimit
    arm = list(tiago.arm_indices)
    rng = np.random.default_rng(0)
    solved = failed = 0
    for _ in range(20):
        q = tiago.random_configuration(rng)
        X = tiago.task(q)
        for fixed in ({"x": q[0], "y": q[1]}, {}):
            try:
                solution = tiago.inverse_task(X, fixed)
            except wmm.InputError as exc:
                assert "unreachable" in str(exc)
                failed += 1
                continue
            assert np.all(lower[arm] <= solution[arm]) and np.all(solution[arm] <= upper[arm])
            assert np.linalg.norm(tiago.task(solution)[:3] - X[:3]) <= 1e-9
            assert solution[2] == X[3]
            solved += 1
    # a local method: 37 of 40 here (the other 3 stop at residuals 0.14–0.74 m, InputError);
    # 195 of 200 over 100 such configurations
    assert solved >= 36, (solved, failed)


def test_inverse_task_reachable_only_outside_a_range_is_an_input_error(
        tiago: wmm.Robot) -> None:
    """With every joint but arm_2 fixed, X = task(q) with arm_2 = -2.0 rad is reached only at
    arm_2 = -2.0, outside [-1.571, 1.091]: without the limits that is a solution."""
    q = tiago.random_configuration(np.random.default_rng(1))
    arm_2 = tiago.joint_names.index("arm_2_joint")
    q[arm_2] = -2.0
    fixed = {name: q[i] for i, name in enumerate(tiago.joint_names)
             if name not in ("arm_2_joint", "phi")}
    with pytest.raises(wmm.InputError, match="unreachable .* within the joint limits"):
        tiago.inverse_task(tiago.task(q), fixed)
    q[arm_2] = -1.2  # inside the range: found again
    solution = tiago.inverse_task(tiago.task(q), fixed)
    assert solution[arm_2] == pytest.approx(-1.2, abs=1e-9)
