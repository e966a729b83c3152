"""The limit QP on an omnidirectional base (TIAGo Pro): wheel torques, body twist, ranges.

Truth from outside the code under test:
* the URDF read by yourdfpy (wheel efforts and velocities) and the textbook mecanum layout
  (test_omni.py's l_x, l_y, r) for the default limits;
* Pinocchio's forward dynamics (pin.aba on the full model: S is square and orthogonal for m = 0,
  so v̇ = Sᵀ (q̈ − Ṡ v)) for the QP's rows and metric W, to 1e-10 relative;
* a hand-computed optimum for the wheels' spin mode: nominal wheel torques (0.07, −0.01, 0.03,
  0.03) N m (front right, front left, rear right, rear left; orthogonal to the spin mode
  (1, 1, −1, −1)/2 of the textbook mecanum matrix) under a 0.06 N m box give the same reduced
  force with the least spin as (0.06, −0.02, 0.04, 0.04) N m (to the spin weight's order,
  1e-7 N m), and the QP's answer is the weighted problem's optimum from its KKT system (1e-12);
* the plain APF run of the same scenario (it breaks every limit the limited run holds).
Closed-loop tolerance 1e-8 as in tests/test_limits.py.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import wmm
from wmm.control.limits import SPIN_WEIGHT, LimitedController, Limits, limit_qp, violations
from wmm.files.data import robots_dir
from wmm.output.results import time_to_goal
from wmm.scenario.limits import parse_limits
from wmm.scenario.scenario import load_scenario
from wmm.simulation.simulate import simulate

LX, LY, R = 0.244, 0.1725 + 0.050675, 0.0762
ROW_TOL, LOOP_TOL = 1e-10, 1e-8
SCENARIO = robots_dir() / "scenarios" / "tiago_pro_reach_limits.toml"
WHEELS = [f"wheel_{side}_joint" for side in ("front_right", "front_left", "rear_right",
                                             "rear_left")]


@pytest.fixture(scope="module")
def pro() -> wmm.Robot:
    return wmm.Robot.from_config("tiago_pro")


@pytest.fixture(scope="module")
def scenario(pro: wmm.Robot):
    return load_scenario(SCENARIO, pro)


def test_defaults_are_the_urdf_limits(pro: wmm.Robot) -> None:
    joints = yourdfpy.URDF.load(str(pro.urdf_path), build_scene_graph=False,
                                load_meshes=False).joint_map
    limits = parse_limits({}, pro)
    arm = pro.arm_joint_names
    assert np.array_equal(limits.torque, [*(joints[w].limit.effort for w in WHEELS),
                                          *(joints[j].limit.effort for j in arm)])
    wheel_rate = min(joints[w].limit.velocity for w in WHEELS)  # 13.12 rad/s
    # |ψ̇| = |v_x ± v_y ± (l_x + l_y) ω| / r ≤ ψ̇_max with the other two zero
    assert limits.speed[:3] == pytest.approx([R * wheel_rate, R * wheel_rate,
                                              R * wheel_rate / (LX + LY)], rel=1e-14)
    assert np.array_equal(limits.speed[3:], [joints[j].limit.velocity for j in arm])
    assert limits.position == {pro.joint_names.index(j): (joints[j].limit.lower,
                                                          joints[j].limit.upper) for j in arm}
    given = parse_limits({"V_max": 0.5, "Vy_max": 0.2, "W_max": 30.0}, pro)
    assert np.array_equal(given.speed[:3], [0.5, 0.2, math.radians(30.0)])


@pytest.mark.parametrize(("raw", "message"), [
    ({"torque": [1.0] * 11}, r"limits.torque must be a list of 12 numbers "
                             r"\(τ_wheel_front_right_link, τ_wheel_front_left_link, "),
    ({"Vy_max": -1.0}, "limits.Vy_max must be a positive number"),
])
def test_bad_omni_limits(pro: wmm.Robot, raw: dict, message: str) -> None:
    with pytest.raises(wmm.InputError, match=message):
        parse_limits(raw, pro)


def test_lateral_speed_is_for_omnidirectional_bases() -> None:
    with pytest.raises(wmm.InputError, match="limits.Vy_max .* is for omnidirectional bases; "
                                             "this robot's base is differential"):
        parse_limits({"Vy_max": 0.1}, wmm.Robot.from_config("tiago"))


def _aba_acceleration(robot: wmm.Robot, q: np.ndarray, v: np.ndarray,
                      tau: np.ndarray) -> np.ndarray:
    """v̇ from Pinocchio's ABA: q̈ = M⁻¹ (B τ − C q̇ − G), v̇ = Sᵀ (q̈ − Ṡ v) (S orthogonal)."""
    S = robot.null_space(q)
    qddot = pin.aba(robot.model, robot.model.createData(), q, S @ v, robot.input_matrix(q) @ tau)
    return S.T @ (qddot - robot.null_space_rate(q, v))


def test_rows_and_metric_are_the_forward_dynamics(pro: wmm.Robot, scenario) -> None:
    """Â τ − b̂ is each barrier's expression (through ABA's v̇) over its row's norm in τ, and
    W = Dᵀ (SᵀMS) D with D the columns v̇(e_i) − v̇(0): ‖τ‖²_W = ‖Δv̇‖² in the energy metric."""
    limits = scenario.limits
    controller = LimitedController(scenario.apf(), pro, limits)
    a1, a2 = limits.alpha_position
    bounded = np.flatnonzero(np.isfinite(limits.speed))
    ranges = sorted(limits.position)
    rng = np.random.default_rng(21)
    for _ in range(6):
        q = scenario.start_configuration(pro) + rng.normal(scale=0.05, size=pro.nq)
        v = rng.uniform(-0.05, 0.05, pro.n_reduced)
        terms = pro.terms(q, v)
        problem = limit_qp(pro, terms, controller.barriers)

        def barrier(tau: np.ndarray, q=q, v=v) -> np.ndarray:
            vdot = _aba_acceleration(pro, q, v, tau)
            c, vk = limits.speed[bounded], v[bounded]
            qddot = pro.null_space(q) @ vdot + pro.null_space_rate(q, v)
            qdot = pro.null_space(q) @ v
            lo, hi = (np.array([limits.position[j][side] for j in ranges]) for side in (0, 1))
            return np.concatenate((
                -vdot[bounded] + limits.alpha_speed * (c - vk),
                vdot[bounded] + limits.alpha_speed * (c + vk),
                qddot[ranges] + (a1 + a2) * qdot[ranges] + a1 * a2 * (q[ranges] - lo),
                -qddot[ranges] - (a1 + a2) * qdot[ranges] + a1 * a2 * (hi - q[ranges])))

        zero = barrier(np.zeros(pro.n_inputs))
        gradient = np.column_stack([barrier(e) - zero for e in np.eye(pro.n_inputs)])
        norm = np.linalg.norm(gradient, axis=1)
        tau = rng.uniform(-1, 1, pro.n_inputs) * np.minimum(limits.torque, 20.0)
        expected = barrier(tau) / norm
        assert np.abs(problem.A @ tau - problem.b - expected).max() < ROW_TOL * (
            1 + np.abs(expected).max())
        D = np.column_stack([_aba_acceleration(pro, q, v, e) - _aba_acceleration(
            pro, q, v, np.zeros(pro.n_inputs)) for e in np.eye(pro.n_inputs)])
        W = D.T @ terms.reduced_mass @ D
        assert np.abs(problem.W - W).max() < ROW_TOL * np.abs(W).max()
        assert np.linalg.matrix_rank(W, tol=1e-9 * np.abs(W).max()) == pro.n_reduced


class _Constant:
    """A nominal controller that always asks for the same τ."""

    def __init__(self, tau: np.ndarray):
        self.tau = tau

    def torque(self, robot: wmm.Robot, terms) -> np.ndarray:
        return self.tau

    def lyapunov(self, terms) -> float:
        return 0.0

    def error(self, X: np.ndarray) -> np.ndarray:
        return np.zeros(4)


def test_the_qp_uses_the_wheels_spin_mode_within_the_box(pro: wmm.Robot, scenario) -> None:
    k = LX + LY  # the textbook rows ψ̇_i r = v_x ± v_y ± k ω (test_omni.py)
    textbook = np.array([[1, 1, k], [1, -1, -k], [1, -1, k], [1, 1, -k]])
    spin = np.array([1.0, 1.0, -1.0, -1.0]) / 2
    assert np.abs(textbook.T @ spin).max() < 1e-15  # wheel torques that move nothing
    wheels = np.array([0.07, -0.01, 0.03, 0.03])
    assert abs(wheels @ spin) < 1e-17  # as the controllers' least-norm torques (SᵀB)⁺u are
    nominal = np.concatenate((wheels, np.zeros(pro.n_inputs - 4)))
    box = np.concatenate((np.full(4, 0.06), np.full(pro.n_inputs - 4, 100.0)))
    limits = Limits(box, np.full(pro.n_reduced, np.inf), {}, 2.0, (1.0, 1.0), 1e3)
    controller = LimitedController(_Constant(nominal), pro, limits)
    assert controller.barriers == []  # the torque box alone
    q0, v0 = scenario.start_configuration(pro), np.zeros(pro.n_reduced)
    terms = pro.terms(q0, v0)
    solution = controller.solve(pro, terms)
    assert solution.solved and solution.active
    # exactly the optimum of the cost with the spin weight γ ‖Π (τ − τ_nom)‖² (Π = spin spinᵀ on
    # the wheels; W from ABA), its one active row τ_1 ≤ 0.06: τ = τ_nom − μ H⁻¹ e_1
    D = np.column_stack([_aba_acceleration(pro, q0, v0, e) - _aba_acceleration(
        pro, q0, v0, np.zeros(pro.n_inputs)) for e in np.eye(pro.n_inputs)])
    H = D.T @ terms.reduced_mass @ D
    H[:4, :4] += SPIN_WEIGHT * np.diag(H)[:4].mean() * np.outer(spin, spin)
    column = np.linalg.solve(H, np.eye(pro.n_inputs)[0])
    exact = nominal - (nominal[0] - 0.06) / column[0] * column
    assert np.abs(solution.tau - exact).max() < 1e-12
    # which is, to the spin weight's order (here 6e-8 N m on a spin of 0.01 N m), the same reduced
    # force as asked (every acceleration unchanged) with the least spin that fits the box
    assert np.abs(solution.tau[:4] - [0.06, -0.02, 0.04, 0.04]).max() < 1e-7
    assert np.abs(solution.tau[4:]).max() < 1e-7
    force = pro.reduced_input @ (solution.tau - nominal)
    assert np.abs(force).max() < 1e-5 * np.abs(pro.reduced_input @ nominal).max()


def test_tiago_pro_within_tight_limits(pro: wmm.Robot, scenario) -> None:
    """The plain APF breaks a wheel torque, v_x, v_y, ω, a joint rate and a range; the QP holds
    every limit at every integrator step and still reaches the goal."""
    limits = scenario.limits
    q0 = scenario.start_configuration(pro)
    plain = simulate(pro, scenario.apf(), q0, options=scenario.options)
    excess = violations(pro, limits, plain.extremes)
    for name in ("tau_wheel_front_right_link", "tau_wheel_front_left_link", "vx", "vy", "omega",
                 "rate_arm_left_4_joint", "arm_left_2_joint_range"):
        assert excess[name] > 1e-3, (name, excess[name])
    limited = LimitedController(scenario.apf(), pro, limits)
    run = simulate(pro, limited, q0, options=scenario.options, recorders=limited.recorders())
    assert run.status == "completed"
    worst = violations(pro, limits, run.extremes)
    assert max(worst.values()) <= LOOP_TOL, worst
    peak = np.abs(run.extremes["v"]).max(axis=0)
    assert np.all(peak[:3] >= 0.99 * limits.speed[:3])  # v_x, v_y, ω reach their bounds
    arm_2 = pro.joint_names.index("arm_left_2_joint")
    assert run.extremes["q"][0, arm_2] <= limits.position[arm_2][0] + 1e-3
    assert np.abs(run.extremes["tau"][:, :4]).max() >= 0.08 - 1e-9  # a wheel at its bound
    assert limited.statistics.slack_evaluations == 0 and limited.statistics.failures == 0
    arrays = run.arrays
    assert time_to_goal(arrays["t"], arrays["X"], scenario.goal_X, 0.01) is not None
    assert np.linalg.norm(arrays["X"][-1, :3] - scenario.goal_X[:3]) < 0.005


def test_cli_reports_the_omni_limits(tmp_path: Path) -> None:
    """`wmm simulate` with [limits] on TIAGo Pro: the bounds, the worst excess (0) and the QP's
    statistics in summary.json (a short run)."""
    from wmm.cli import main

    text = SCENARIO.read_text().replace("t_final = 60.0", "t_final = 5.0")
    path = tmp_path / "pro_limits.toml"
    path.write_text(text)
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-replay"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    report = summary["limits"]
    assert report["speed"][:3] == [0.08, 0.01, pytest.approx(math.radians(6.0), rel=1e-15)]
    assert report["torque"][:4] == [0.08] * 4
    assert report["qp"]["solves"] > 0 and report["slack_samples"] == 0
    assert max(report["max_violation"].values()) <= LOOP_TOL
    assert summary["limits_exceeded"] == {}


def test_distance_rows_of_the_end_effector_sphere_on_the_omni_base(pro: wmm.Robot,
                                                                    scenario) -> None:
    """The distance barrier's rows in v = [v_x, v_y, ω, θ̇] (through S = R̃(φ) ⊕ I): for the end
    effector's sphere and a ball, ρ = ‖c − o‖ − R − r_A, ∂ρ/∂q·S = nᵀ J, drift = nᵀ J̇ v
    (Pinocchio's classical acceleration of the ee frame: a second route), to 1e-10."""
    from wmm.control.distance_barrier import DistanceMeasure
    from wmm.scenario.scenario import parse_scenario
    from wmm.world.proximity import EE_RADIUS, ObstacleDistances

    ball = {"shape": "sphere", "size": [0.1], "position": [0.98, 0.67, 0.61]}
    raw = tomllib.loads((robots_dir() / "scenarios" / "tiago_pro_reach.toml").read_text())
    world = parse_scenario({**raw, "obstacles": [ball]}, pro).world
    distances = ObstacleDistances(pro, world)
    measure = DistanceMeasure(distances, 0.05, buffer=1e3)  # every pair within reach
    ee = next(k for k, (body, _) in enumerate(distances.pairs)
              if distances.body_names[body] == "ee")
    rng = np.random.default_rng(23)
    for _ in range(4):
        q = scenario.start_configuration(pro) + rng.normal(scale=0.1, size=pro.nq)
        terms = pro.terms(q, rng.normal(scale=0.2, size=pro.n_reduced))
        h, dh, drift, rate = measure(pro, terms)
        offset = terms.X[:3] - np.array(ball["position"])
        n = offset / np.linalg.norm(offset)
        rho = np.linalg.norm(offset) - ball["size"][0] - EE_RADIUS
        assert abs(h[ee] - (rho - 0.05)) <= ROW_TOL
        assert np.abs(dh[ee] - n @ terms.J[:3]).max() <= ROW_TOL
        assert abs(drift[ee] - n @ pro.task_drift(terms.q, terms.v)[:3]) <= ROW_TOL
        assert rate[ee] == 0.0
