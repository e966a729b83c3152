"""Wheels as joints: rolling constraints (m = 3), their null space, and the massless limit.

Truth from outside the code under test:
* kinematics by finite differences (central, step 1e-6, tolerance 1e-6 as in test_tiago.py):
  the velocity of the wheel's material point at the ground contact, Ȧ, Ṡ, Ṁ, J;
* the closed-form kinetic energy of a wheel on its axle, ½ [I_y ψ̇² + φ̇² (I_x sin²ψ + I_z cos²ψ)]
  (its principal axes: x forward, y the axle, z up at ψ = 0), for the reduced mass;
* the massless-wheel model (the committed paper URDF, or the same robot with point-mass wheels
  fixed to the platform), which the jointed model must approach as the wheel inertia ε → 0.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.control.apf import APFController
from wmm.dynamics.kkt import constrained_dynamics, lateral_force
from wmm.dynamics.reduced import configuration_acceleration, reduced_acceleration
from wmm.files.data import data_dir, robots_dir
from wmm.model.params import load_parameters
from wmm.model.robot import paper_base
from wmm.model.urdfgen import Wheels, paper_urdf_string
from wmm.scenario.scenario import load_scenario
from wmm.simulation.simulate import SimulationOptions, simulate

FD_STEP, FD_TOL, TOL = 1e-6, 1e-6, 1e-12
PARAMS = load_parameters().values()
JOINTS = ("right_wheel_joint", "left_wheel_joint")
SHAPE = (0.6, 1.0, 0.5)
"""Wheel principal moments (x, y = axle, z) per unit ε: unequal x and z, so the wheel's energy
depends on ψ and its reduced dynamics have Coriolis terms."""


def jointed_paper_robot(folder: Path, wheels: Wheels, axis_text: str | None = None) -> wmm.Robot:
    """The paper's robot from the generator; ``axis_text`` replaces the right wheel's axis."""
    text = paper_urdf_string(wheels=wheels)
    if axis_text is not None:
        right = text.index('<joint name="right_wheel_joint"')
        text = text[:right] + text[right:].replace('<axis xyz="0.0 1.0 0.0"/>', axis_text, 1)
    path = folder / f"paper_{abs(hash((wheels, axis_text)))}.urdf"
    path.write_text(text)
    base = paper_base(PARAMS)
    if wheels.jointed:
        base = replace(base, wheel_joints=JOINTS)
    return wmm.Robot.from_urdf(path, base, "ee", PARAMS)


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("wheels")


@pytest.fixture(scope="module")
def paper_jointed(folder: Path) -> wmm.Robot:
    return jointed_paper_robot(folder, Wheels(2.0, (0.012, 0.0225, 0.011), jointed=True))


@pytest.fixture(scope="module")
def tiago_wheels() -> wmm.Robot:
    return wmm.Robot.from_config("tiago_wheels")


@pytest.fixture(scope="module", params=["paper", "tiago", "rover_panda"])
def jointed(request, paper_jointed: wmm.Robot, tiago_wheels: wmm.Robot) -> wmm.Robot:
    """The wheels-as-joints robots: generated, TIAGo, and composed ([[mount]], its wheel axes
    aligned from rpy="-1.57 0 0")."""
    if request.param == "rover_panda":
        return wmm.Robot.from_config("rover_panda")
    return paper_jointed if request.param == "paper" else tiago_wheels


def _states(robot: wmm.Robot, n: int = 15) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(q, v, w): seeded configurations, reduced velocities, and any q̇ (not only S v)."""
    rng = np.random.default_rng(17)
    return [(robot.random_configuration(rng), rng.normal(size=robot.n_reduced),
             rng.normal(size=robot.nv)) for _ in range(n)]


def _central(f, q: np.ndarray, direction: np.ndarray) -> np.ndarray:
    return (f(q + FD_STEP * direction) - f(q - FD_STEP * direction)) / (2 * FD_STEP)


def _expected_reduced_input(robot: wmm.Robot) -> np.ndarray:
    r, b = robot.params["r"], robot.params["R"] / 2
    expected = np.eye(robot.n_reduced)
    expected[:2, :2] = [[1 / r, 1 / r], [b / r, -b / r]]
    return expected


# ---- the model --------------------------------------------------------------------------------


def test_default_generator_output_is_the_committed_urdf() -> None:
    assert paper_urdf_string(wheels=Wheels()) == (data_dir() / "paper_wmm.urdf").read_text()


def test_sizes_and_index_maps(paper_jointed: wmm.Robot, tiago_wheels: wmm.Robot) -> None:
    for robot, arm in ((paper_jointed, ["theta1", "theta2"]),
                       (tiago_wheels, ["torso_lift_joint", *(f"arm_{i}_joint"
                                                             for i in range(1, 8))])):
        names = robot.joint_names
        assert robot.nq == robot.nv == 3 + 2 + len(arm)
        assert (robot.n_constraints, robot.n_reduced) == (3, 2 + len(arm))
        wheels = robot.base.wheel_joints
        assert wheels is not None
        assert [names[i] for i in robot.wheel_indices] == list(wheels)
        assert robot.arm_joint_names == arm
        assert robot.wheel_signs == (1.0, 1.0)
        assert np.all(np.isinf(robot.model.upperPositionLimit[list(robot.wheel_indices)]))
    assert tiago_wheels.base.wheel_joints == ("wheel_right_joint", "wheel_left_joint")
    assert any("are joints (rolling constraints, m = 3)" in n for n in tiago_wheels.notes)
    locked = wmm.Robot.from_config("tiago")
    assert (locked.params["r"], locked.params["R"]) == (tiago_wheels.params["r"],
                                                        tiago_wheels.params["R"])


def test_rolling_rows_are_the_contact_point_velocity(jointed: wmm.Robot) -> None:
    """A q̇ = [lateral velocity of P, forward velocity of each wheel's material contact point]:
    the point of the wheel at o_w − r e_z, followed by finite differences of its placement."""
    model, data, r = jointed.model, jointed.data, jointed.params["r"]
    for q, _, qdot in _states(jointed):
        pin.framesForwardKinematics(model, data, q)
        forward = np.array([math.cos(q[2]), math.sin(q[2]), 0.0])
        lateral = np.array([-forward[1], forward[0], 0.0])
        expected = []
        for frame in jointed.wheel_ids:
            placement = data.oMf[frame].copy()
            contact = placement.actInv(placement.translation - [0.0, 0.0, r])

            def point(x, frame=frame, contact=contact):
                pin.framesForwardKinematics(model, data, x)
                return data.oMf[frame].act(contact)

            expected.append(_central(point, q, qdot))
        centres = []
        for frame in jointed.wheel_ids:

            def centre(x, frame=frame):
                pin.framesForwardKinematics(model, data, x)
                return data.oMf[frame].translation.copy()

            centres.append(_central(centre, q, qdot))
        rows = jointed.constraint_matrix(q) @ qdot
        assert abs(rows[0] - lateral @ (centres[0] + centres[1]) / 2) < FD_TOL
        assert abs(rows[0] - lateral @ expected[0]) < FD_TOL  # no slip sideways at each wheel
        assert np.abs(rows[1:] - [forward @ e for e in expected]).max() < FD_TOL


def test_null_space_and_its_rate(jointed: wmm.Robot) -> None:
    for q, v, anything in _states(jointed):
        A, S = jointed.constraint_matrix(q), jointed.null_space(q)
        assert A.shape == (3, jointed.nv) and S.shape == (jointed.nv, jointed.n_reduced)
        assert np.abs(A @ S).max() < TOL
        assert np.linalg.matrix_rank(A) == 3 and np.linalg.matrix_rank(S) == jointed.n_reduced
        qdot = S @ v
        assert np.abs(_central(jointed.null_space, q, qdot)
                      - jointed.null_space_derivative(q, v)).max() < FD_TOL
        assert np.abs(jointed.null_space_rate(q, v)
                      - jointed.null_space_derivative(q, v) @ v).max() < TOL
        assert np.abs(_central(jointed.constraint_matrix, q, anything)
                      - jointed.constraint_matrix_rate(q, anything)).max() < FD_TOL
        # the wheel rows of S: the wheel joints turn at σ_w (v1 ± b v2) / r
        assert np.abs(qdot[list(jointed.wheel_indices)]
                      - np.multiply(jointed.wheel_signs, jointed.wheel_speeds(q, v))).max() < TOL


def test_input_matrix_and_wheel_speeds(jointed: wmm.Robot) -> None:
    expected = _expected_reduced_input(jointed)
    assert np.abs(jointed.reduced_input_matrix() - expected).max() < TOL
    for q, v, _ in _states(jointed):
        B, S = jointed.input_matrix(q), jointed.null_space(q)
        assert np.array_equal(B, jointed.input_matrix(np.zeros(jointed.nq)))  # constant
        assert np.abs(S.T @ B - expected).max() < TOL
        # power: τᵀ (wheel speeds) = τᵀ Bᵀ q̇ for the wheel torques
        assert np.abs(jointed.wheel_speeds(q, v) - B[:, :2].T @ (S @ v)).max() < TOL


def test_mass_matrix_spd_and_coriolis_skew(jointed: wmm.Robot) -> None:
    for q, _, qdot in _states(jointed):
        M = jointed.mass_matrix(q)
        assert np.array_equal(M, M.T) and np.linalg.eigvalsh(M).min() > 0
        N = _central(jointed.mass_matrix, q, qdot) - 2 * jointed.coriolis_matrix(q, qdot)
        assert np.abs(N + N.T).max() < FD_TOL


def test_task_jacobian_and_drift(jointed: wmm.Robot) -> None:
    for q, v, _ in _states(jointed):
        qdot = jointed.null_space(q) @ v
        J = jointed.task_jacobian(q)
        assert J.shape == (4, jointed.n_reduced)
        assert np.abs(_central(jointed.task, q, qdot) - J @ v).max() < FD_TOL
        Jv_rate = _central(lambda x, v=v: jointed.task_jacobian(x) @ v, q, qdot)
        assert np.abs(jointed.task_drift(q, v) - Jv_rate).max() < FD_TOL
        assert np.abs(jointed.terms(q, v).J - J).max() < TOL


def test_inverse_task_keeps_the_wheel_angles(paper_jointed: wmm.Robot) -> None:
    guess = pin.neutral(paper_jointed.model)
    guess[list(paper_jointed.wheel_indices)] = 0.4, -1.3
    X = np.array([1.0, 0.0, 3.732, 0.0])
    q = paper_jointed.inverse_task(X, {"theta1": 0.0}, guess=guess)
    assert np.abs(paper_jointed.task(q) - X).max() < 1e-12
    assert np.array_equal(q[list(paper_jointed.wheel_indices)], [0.4, -1.3])


def test_axis_sign_and_direction(folder: Path, paper_jointed: wmm.Robot) -> None:
    """A right wheel turning about −y: σ_r = −1, ψ_r counts the other way; the reduced dynamics
    are the same at ψ_r ↦ −ψ_r. An axis not along the axle is refused."""
    wheels = Wheels(2.0, (0.012, 0.0225, 0.011), jointed=True)
    flipped = jointed_paper_robot(folder, wheels, '<axis xyz="0.0 -1.0 0.0"/>')
    assert flipped.wheel_signs == (-1.0, 1.0)
    assert np.abs(flipped.reduced_input_matrix() - _expected_reduced_input(flipped)).max() < TOL
    right = paper_jointed.wheel_indices[0]
    for q, v, _ in _states(paper_jointed, 5):
        mirrored = q.copy()
        mirrored[right] = -q[right]
        a, b = paper_jointed.terms(q, v), flipped.terms(mirrored, v)
        assert np.abs(flipped.constraint_matrix(mirrored) @ b.S).max() < TOL
        assert np.abs(a.reduced_mass - b.reduced_mass).max() < TOL
        assert np.abs(a.S.T @ a.h - b.S.T @ b.h).max() < 1e-10
    with pytest.raises(wmm.InputError, match="must turn about the axle"):
        jointed_paper_robot(folder, wheels, '<axis xyz="1.0 0.0 0.0"/>')


# ---- the massless limit -----------------------------------------------------------------------


def _compare(reference: wmm.Robot, robot: wmm.Robot, n: int = 20) -> np.ndarray:
    """Worst |difference| of Sᵀ M S, Sᵀ h and v̇ (same τ) at states of the reference, the
    jointed robot's wheel angles drawn at random."""
    rng = np.random.default_rng(5)
    worst = np.zeros(3)
    for _ in range(n):
        q, v = reference.random_configuration(rng), rng.normal(size=4)
        tau = rng.uniform(-50.0, 50.0, 4)
        q_jointed = robot.random_configuration(rng)
        q_jointed[[robot.joint_names.index(name) for name in reference.joint_names]] = q
        a, b = reference.terms(q, v), robot.terms(q_jointed, v)
        worst = np.maximum(worst, [
            np.abs(a.reduced_mass - b.reduced_mass).max(),
            np.abs(a.S.T @ a.h - b.S.T @ b.h).max(),
            np.abs(reduced_acceleration(reference, a, tau)
                   - reduced_acceleration(robot, b, tau)).max()])
    return worst


@pytest.mark.parametrize("family", ["moments", "whole wheel"])
def test_reduced_dynamics_converge_to_the_massless_wheel_model(folder: Path, robot: wmm.Robot,
                                                               family: str) -> None:
    """moments: wheels of 1 kg with moments ε·SHAPE against point-mass wheels fixed to the
    platform; whole wheel: mass 2ε kg and moments ε·SHAPE against the paper's robot.
    Difference O(ε): Sᵀ M S and Sᵀ h are linear in the inertia, so (difference)/ε is the same
    at ε = 1e-3 and 1e-5 to round-off; v̇ to O(ε). At ε = 0 the models agree to 1e-12."""
    def wheels(eps: float) -> Wheels:
        mass = 1.0 if family == "moments" else 2.0 * eps
        return Wheels(mass, tuple(eps * m for m in SHAPE), jointed=True)

    reference = robot if family == "whole wheel" else jointed_paper_robot(folder, Wheels(1.0))
    at_zero = _compare(reference, jointed_paper_robot(folder, wheels(0.0)))
    assert at_zero.max() <= TOL
    ratios = [_compare(reference, jointed_paper_robot(folder, wheels(eps))) / eps
              for eps in (1e-3, 1e-5)]
    assert np.all(ratios[0] > 1.0)  # not vacuous: the wheels' inertia does matter
    assert np.abs(ratios[0][:2] - ratios[1][:2]).max() <= 1e-6 * ratios[0][:2].max()
    assert abs(ratios[0][2] - ratios[1][2]) <= 1e-2 * ratios[0][2]


def test_wheel_energy_in_the_reduced_mass(folder: Path) -> None:
    """Sᵀ M S of the jointed robot minus that of the fixed point-mass wheels is the wheels'
    rotational energy: Σ_w I_y s_w s_wᵀ + (I_x sin²ψ_w + I_z cos²ψ_w) e2 e2ᵀ, with
    s_w = (1, ±b, 0, 0) / r the wheel's rate per v and e2 picking φ̇ = v2."""
    moments = (0.012, 0.0225, 0.011)
    jointed_robot = jointed_paper_robot(folder, Wheels(2.0, moments, jointed=True))
    fixed = jointed_paper_robot(folder, Wheels(2.0))
    r, b = PARAMS["r"], PARAMS["R"] / 2
    rng = np.random.default_rng(9)
    for _ in range(20):
        q = jointed_robot.random_configuration(rng)
        q_fixed = q[[jointed_robot.joint_names.index(n) for n in fixed.joint_names]]
        expected = np.zeros((4, 4))
        for index, sign in zip(jointed_robot.wheel_indices, (1.0, -1.0), strict=True):
            s = np.array([1.0, sign * b, 0.0, 0.0]) / r
            psi = q[index]
            expected += moments[1] * np.outer(s, s)
            expected[1, 1] += moments[0] * math.sin(psi) ** 2 + moments[2] * math.cos(psi) ** 2
        difference = (jointed_robot.terms(q, np.zeros(4)).reduced_mass
                      - fixed.terms(q_fixed, np.zeros(4)).reduced_mass)
        assert np.abs(difference - expected).max() < TOL


# ---- the multipliers (wmm.dynamics.kkt with m = 3) -----------------------------------------------


def _kkt_states(robot: wmm.Robot, n: int = 15):
    rng = np.random.default_rng(23)
    for q, v, _ in _states(robot, n):
        yield q, v, robot.null_space(q) @ v, rng.uniform(-20.0, 20.0, robot.n_reduced)


def test_kkt_with_rolling_constraints(jointed: wmm.Robot) -> None:
    """q̈ equals the reduced form, satisfies A q̈ + Ȧ q̇ = 0, and λ = [λ_lat, λ_r, λ_l] is the
    residual of eq. (9) along Aᵀ and Newton's law: −λ_lat = m e_l · a_com,
    −(λ_r + λ_l) = m e_f · a_com (tolerance 1e-9 as in test_kkt.py)."""
    model, data = jointed.model, jointed.data
    for q, v, qdot, tau in _kkt_states(jointed):
        motion = constrained_dynamics(jointed, q, qdot, tau)
        terms = jointed.terms(q, v)
        reduced = configuration_acceleration(jointed, terms,
                                             reduced_acceleration(jointed, terms, tau))
        assert np.abs(motion.qddot - reduced).max() <= 1e-9
        A = jointed.constraint_matrix(q)
        assert np.abs(A @ motion.qddot + jointed.constraint_matrix_rate(q, qdot) @ qdot).max() \
            <= 1e-9
        residual = jointed.input_matrix(q) @ tau - pin.rnea(model, data, q, qdot, reduced)
        assert isinstance(motion.lam, np.ndarray) and motion.lam.shape == (3,)
        assert np.abs(residual - A.T @ motion.lam).max() <= 1e-9
        pin.centerOfMass(model, data, q, qdot, reduced)
        forward = np.array([math.cos(q[2]), math.sin(q[2]), 0.0])
        lateral = np.array([-forward[1], forward[0], 0.0])
        mass_acceleration = data.mass[0] * data.acom[0]
        assert abs(motion.lam[0] + lateral @ mass_acceleration) <= 1e-9
        assert abs(motion.lam[1] + motion.lam[2] + forward @ mass_acceleration) <= 1e-9


def test_massless_jointed_wheels_transmit_their_torque(folder: Path, robot: wmm.Robot) -> None:
    """Massless wheels on joints (M singular, the KKT matrix is not): each wheel's equation gives
    the traction λ_w = −τ_w / r, and λ_lat is the massless-wheel model's lateral force."""
    massless = jointed_paper_robot(folder, Wheels(jointed=True))
    assert np.linalg.matrix_rank(massless.mass_matrix(np.zeros(7))) == 5
    r = PARAMS["r"]
    for q_jointed, v, qdot, tau in _kkt_states(massless):
        q = q_jointed[[massless.joint_names.index(name) for name in robot.joint_names]]
        lam = constrained_dynamics(massless, q_jointed, qdot, tau).lam
        assert np.abs(lam[1:] + tau[:2] / r).max() <= 1e-9
        reference = constrained_dynamics(robot, q, robot.null_space(q) @ v, tau).lam
        assert abs(lam[0] - reference) <= 1e-9


# ---- closed loop ------------------------------------------------------------------------------


def _check_run(result) -> None:
    a = result.arrays
    assert result.status == "completed"
    assert a["residual"].max() < 1e-12  # |A q̇|, all three rows
    assert np.diff(a["V"]).max() <= 1e-9 * a["V"][0]
    assert a["V"][-1] < 0.9 * a["V"][0]  # it moved
    assert a["lam"].shape == (len(a["t"]), 3)  # the recorder: [λ_lat, λ_r, λ_l] per sample


def test_paper_robot_with_wheel_joints_simulates(paper_jointed: wmm.Robot) -> None:
    q0 = paper_jointed.inverse_task([1.0, 0.0, 3.732, 0.0], {"theta1": 0.0})
    controller = APFController.create(np.array([3.0, 3.463, 3.0, math.radians(30)]),
                                      np.ones(4), np.array([2.0, 2.0, 2.0, 1.0]))
    result = simulate(paper_jointed, controller, q0, options=SimulationOptions(
        t_final=5.0, sample_dt=0.1), recorders={"lam": lateral_force})
    _check_run(result)
    # the wheel angles integrate the wheel speeds: ψ(t) − ψ(0) = ∫ σ_w ψ̇_w dt
    psi = result.arrays["q"][:, list(paper_jointed.wheel_indices)]
    assert np.abs(psi[-1] - psi[0]).max() > 0.1


def test_tiago_with_wheel_joints_simulates(tiago_wheels: wmm.Robot) -> None:
    scenario = load_scenario(robots_dir() / "scenarios" / "tiago_reach.toml", tiago_wheels)
    options = replace(scenario.options, t_final=5.0, sample_dt=0.25)
    result = simulate(tiago_wheels, scenario.apf(),
                      scenario.start_configuration(tiago_wheels), options=options,
                      recorders={"lam": lateral_force})
    _check_run(result)


# ---- descriptions -----------------------------------------------------------------------------


def _description(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "robot.toml"
    path.write_text(text)
    return path


def test_track_override_moves_the_wheel_joints(tmp_path: Path) -> None:
    text = (robots_dir() / "tiago_wheels.toml").read_text().replace(
        '[base]\n', '[base]\ntrack = 0.5\n')
    robot = wmm.Robot.from_config(_description(tmp_path, text))
    assert robot.params["R"] == pytest.approx(0.5, abs=1e-15)
    for q, _, _ in _states(robot, 3):
        assert np.abs(robot.constraint_matrix(q) @ robot.null_space(q)).max() < TOL
    assert np.abs(robot.reduced_input_matrix() - _expected_reduced_input(robot)).max() < TOL


@pytest.mark.parametrize(("robot_name", "edit", "message"), [
    ("tiago", ('[base]\n', '[base]\nwheels = "free"\n'), "base.wheels must be one of"),
    ("paper", ('[base]\n', '[base]\nwheels = "joints"\n'),
     "wheel joint 'right_wheel_fixed' is fixed; wheels as joints need continuous or revolute"),
])
def test_description_errors(tmp_path: Path, robot_name: str, edit: tuple[str, str],
                            message: str) -> None:
    text = (robots_dir() / f"{robot_name}.toml").read_text().replace(*edit)
    text = text.replace("../urdf/", f"{robots_dir().parent / 'urdf'}/")
    with pytest.raises(wmm.InputError, match=message):
        wmm.Robot.from_config(_description(tmp_path, text))


def test_continuous_wheel_joint_given_to_the_constructor_is_refused(folder: Path) -> None:
    path = folder / "continuous.urdf"
    path.write_text(paper_urdf_string(wheels=Wheels(jointed=True)))
    model = pin.buildModelFromUrdf(str(path))  # RevoluteUnbounded: nq = 2
    with pytest.raises(wmm.InputError, match="must be revolute with one coordinate"):
        wmm.Robot(model, replace(paper_base(PARAMS), wheel_joints=JOINTS), "ee")
