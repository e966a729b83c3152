"""Ground contact (wmm.model.support, wmm.dynamics.contact) against closed forms and Newton–Euler.

Truth from outside the code under test: the static moment balance of three contacts by hand,
Pinocchio's centre-of-mass acceleration (forward kinematics, not the centroidal map), the
Newton–Euler sum over the bodies (each body's m a and I ω̇ + ω × I ω), the KKT multipliers of
eq. (9), the wheel torques by hand (τ / r, τ_side / 2r, the textbook mecanum roller angles ±45°),
and a tipping posture's margin from plane geometry. Tolerances: 1e-9 N (N m) for forces of
O(10³) N, 1e-12 m for lengths.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from wmm.dynamics.contact import (
    contact_map,
    contact_state,
    force_angle,
    lateral_split,
    standing_test,
    static_margin,
)
from wmm.dynamics.kkt import constrained_dynamics
from wmm.dynamics.reduced import configuration_acceleration, reduced_acceleration
from wmm.errors import InputError
from wmm.model.robot import Robot
from wmm.model.support import Support
from wmm.scenario.scenario import parse_scenario
from wmm.simulation.simulate import simulate

FORCE_TOL = 1e-9
LENGTH_TOL = 1e-12
PAPER = Robot.from_config("paper")
TIAGO = Robot.from_config("tiago")
TIAGO_WHEELS = Robot.from_config("tiago_wheels")
SKID = Robot.from_config("skid_ur5")
PRO = Robot.from_config("tiago_pro")
MU = 0.6


def _random_states(robot: Robot, count: int, seed: int
                   ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(q, v, τ) within the joint limits, v ~ U(−1, 1), τ ~ U(−20, 20) (with four mecanum
    wheels τ has a spin part)."""
    rng = np.random.default_rng(seed)
    return [(robot.random_configuration(rng), rng.uniform(-1.0, 1.0, robot.n_reduced),
             rng.uniform(-20.0, 20.0, robot.n_inputs)) for _ in range(count)]


def _state(robot: Robot, q: np.ndarray, v: np.ndarray, tau: np.ndarray):
    terms = robot.terms(q, v)
    vdot = reduced_acceleration(robot, terms, tau)
    return terms, vdot, contact_state(robot, terms, vdot, MU, tau)


def _platform_com(robot: Robot, q: np.ndarray) -> np.ndarray:
    """The centre of mass in the platform frame (x, y from C) and its world height."""
    com = pin.centerOfMass(robot.model, robot.data, q)
    c, s = math.cos(q[2]), math.sin(q[2])
    dx, dy = com[0] - q[0], com[1] - q[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, com[2]])


def test_static_loads_equal_the_closed_form_moment_balance() -> None:
    """Paper robot at rest: wheels (−a, ∓b), caster (x_k, 0). Σ N = W, moments about the axle
    and about the platform's x axis: N_k = W (x_G + a) / (x_k + a), N_l − N_r = W y_G / b."""
    support = PAPER.support
    assert support is not None and support.names[2] == "caster 1"
    a, b, x_k = -support.points[1, 0], support.points[1, 1], support.points[2, 0]
    weight = 80.0 * 9.81
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = PAPER.random_configuration(rng)
        terms = PAPER.terms(q, np.zeros(4))
        state = contact_state(PAPER, terms, np.zeros(4), MU)
        x_g, y_g, _ = _platform_com(PAPER, q)
        caster = weight * (x_g + a) / (x_k + a)
        difference = weight * y_g / b
        right, left = (weight - caster - difference) / 2, (weight - caster + difference) / 2
        assert np.max(np.abs(state.normal_load - [right, left, caster])) <= FORCE_TOL


def _short_paper_run() -> dict[str, np.ndarray]:
    scenario = parse_scenario({"simulation": {"t_final": 3.0}}, PAPER, "test")
    return simulate(PAPER, scenario.apf(), scenario.start_configuration(PAPER),
                    options=scenario.options).arrays


RUN = _short_paper_run()


def _newton_euler(robot: Robot, q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Σ over bodies of (m a_G, I ω̇ + ω × I ω + c × m a_G) minus gravity's, about the world
    origin: the force and moment the ground must supply."""
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q, qdot, qddot)
    force, moment = np.zeros(3), np.zeros(3)
    for joint in range(1, model.njoints):
        inertia = model.inertias[joint]
        body = inertia * data.a[joint] + data.v[joint].cross(inertia * data.v[joint])
        weight = pin.Force(inertia.mass * data.oMi[joint].rotation.T @ model.gravity.linear,
                           np.zeros(3))
        weight.angular = np.cross(inertia.lever, weight.linear)
        world = data.oMi[joint].act(body - weight)
        force += world.linear
        moment += world.angular
    return force, moment


@pytest.mark.parametrize("robot", [PAPER, TIAGO, TIAGO_WHEELS, SKID, PRO], ids=lambda r: r.name)
def test_ground_wrench_is_newton_euler_for_the_whole_robot(robot: Robot) -> None:
    states = _random_states(robot, 20, 5)
    if robot is PAPER:  # and along a simulated run
        states += [(q, v, tau) for q, v, tau in zip(RUN["q"][::20], RUN["v"][::20],
                                                    RUN["tau"][::20], strict=True)]
    for q, v, tau in states:
        terms, vdot, state = _state(robot, q, v, tau)
        qddot = configuration_acceleration(robot, terms, vdot)
        force, moment = _newton_euler(robot, q, terms.qdot, qddot)
        origin = np.array([q[0], q[1], robot.support.floor])
        assert np.max(np.abs(state.force - force)) <= FORCE_TOL
        assert np.max(np.abs(state.moment - (moment - np.cross(origin, force)))) <= FORCE_TOL


@pytest.mark.parametrize("robot", [PAPER, TIAGO], ids=lambda r: r.name)
def test_loads_sum_to_weight_plus_m_az_and_give_the_zmp(robot: Robot) -> None:
    mass = pin.computeTotalMass(robot.model)
    states = _random_states(robot, 30, 7)
    if robot is PAPER:
        states += [(q, v, tau) for q, v, tau in zip(RUN["q"][::20], RUN["v"][::20],
                                                    RUN["tau"][::20], strict=True)]
    for q, v, tau in states:
        terms, vdot, state = _state(robot, q, v, tau)
        qddot = configuration_acceleration(robot, terms, vdot)
        pin.centerOfMass(robot.model, robot.data, q, terms.qdot, qddot)
        a_z = robot.data.acom[0][2]
        assert abs(state.normal_load.sum() - mass * (9.81 + a_z)) <= FORCE_TOL
        points = robot.support.world_points(q)[:, :2]
        centre_of_pressure = state.normal_load @ points / state.normal_load.sum()
        assert np.max(np.abs(centre_of_pressure - state.zmp)) <= LENGTH_TOL


def test_tyre_forces_match_the_kkt_multipliers() -> None:
    """Massless wheels: e_l·F = −λ and e_f·F = (τ_r + τ_l) / r; wheels as joints: the forward
    forces are −λ_r, −λ_l and the lateral sum −λ_lat (eq. 9 by the KKT solve)."""
    for robot in (PAPER, TIAGO_WHEELS):
        r = robot.axle.wheel_radius
        for q, v, tau in _random_states(robot, 30, 9):
            terms, _vdot, state = _state(robot, q, v, tau)
            lam = np.atleast_1d(constrained_dynamics(robot, q, terms.qdot, tau).lam)
            heading = np.array([math.cos(q[2]), math.sin(q[2])])
            lateral = np.array([-heading[1], heading[0]])
            forward = state.wheel_force[:, 0]
            assert abs(lateral @ state.force[:2] + lam[0]) <= FORCE_TOL
            assert abs(state.wheel_force[:, 1].sum() + lam[0]) <= FORCE_TOL
            assert abs(heading @ state.force[:2] - forward.sum()) <= FORCE_TOL
            expected = tau[:2] / r if len(lam) == 1 else -lam[1:]
            assert np.max(np.abs(forward - expected)) <= FORCE_TOL
            # the casters free: the tyres carry the ground's yaw moment about C's vertical
            points = robot.support.points[:2]
            yaw = points[:, 0] @ state.wheel_force[:, 1] - points[:, 1] @ forward
            assert abs(yaw - state.moment[2]) <= FORCE_TOL
            positive = state.normal_load[:2] > 0
            use = (np.linalg.norm(state.wheel_force[positive], axis=1)
                   / (MU * state.normal_load[:2][positive]))
            assert np.allclose(state.friction_use[positive], use, rtol=1e-14)
            assert np.isinf(state.friction_use[~positive]).all()


def _horizontal_newton_euler(robot: Robot, terms, vdot: np.ndarray
                             ) -> tuple[np.ndarray, float]:
    """The ground's horizontal force in the platform frame and its moment about the vertical
    through C, from the Newton–Euler sum."""
    q = terms.q
    force, moment = _newton_euler(robot, q, terms.qdot,
                                  configuration_acceleration(robot, terms, vdot))
    yaw = moment[2] - (q[0] * force[1] - q[1] * force[0])
    c, s = math.cos(q[2]), math.sin(q[2])
    return np.array([c * force[0] + s * force[1], -s * force[0] + c * force[1]]), yaw


def _tyre_wrench(robot: Robot, state) -> tuple[np.ndarray, float]:
    """Σ of the tyre forces (platform frame) and their moment about the vertical through C."""
    points = robot.support.points[:robot.support.tyres]
    forward, lateral = state.wheel_force.T
    return state.wheel_force.sum(axis=0), float(points[:, 0] @ lateral - points[:, 1] @ forward)


def test_mecanum_tyres_push_along_their_rollers() -> None:
    """TIAGo Pro, random states and wheel torques with a spin part: wheel i's force is
    τ_i / (r cos β_i) along its roller axis, β = 45°, −45°, −45°, 45° (front right, front left,
    rear right, rear left; the textbook X layout), and the four carry the Newton–Euler
    horizontal force and yaw moment (1e-9 N, N m); the friction use is |τ_i| / (r cos 45° μ N_i)."""
    r = PRO.axle.wheel_radius
    slopes = np.array([1.0, -1.0, -1.0, 1.0])
    for q, v, tau in _random_states(PRO, 30, 21):
        terms, vdot, state = _state(PRO, q, v, tau)
        assert np.max(np.abs(state.wheel_force[:, 0] - tau[:4] / r)) <= FORCE_TOL
        assert np.max(np.abs(state.wheel_force[:, 1] - slopes * tau[:4] / r)) <= FORCE_TOL
        force, yaw = _horizontal_newton_euler(PRO, terms, vdot)
        total, moment = _tyre_wrench(PRO, state)
        assert np.max(np.abs(total - force)) <= FORCE_TOL and abs(moment - yaw) <= FORCE_TOL
        loaded = state.normal_load > 0
        use = np.abs(tau[:4][loaded]) / (r * math.cos(math.pi / 4) * MU
                                         * state.normal_load[loaded])
        assert np.allclose(state.friction_use[loaded], use, rtol=1e-12)
        assert np.isinf(state.friction_use[~loaded]).all()


def test_skid_steer_tyres_carry_the_icr_constraint_force() -> None:
    """skid_ur5, random states and side torques: each wheel pushes forward with τ_side / 2r;
    the lateral forces add up to −λ of the KKT solve and act on the ICR line x_ICR = 0
    (Σ x_i g_i = 0); all four carry the Newton–Euler horizontal force and yaw moment
    (1e-9 N, N m); each axle's two wheels use the same share of their loads sideways."""
    r = SKID.axle.wheel_radius
    sides = [0 if SKID.support.points[i, 1] < 0 else 1 for i in range(4)]  # right: y < 0
    x = SKID.support.points[:, 0]
    for q, v, tau in _random_states(SKID, 30, 23):
        terms, vdot, state = _state(SKID, q, v, tau)
        forward, lateral = state.wheel_force.T
        assert np.max(np.abs(forward - tau[sides] / (2 * r))) <= FORCE_TOL
        lam = float(np.atleast_1d(constrained_dynamics(SKID, q, terms.qdot, tau).lam)[0])
        assert abs(lateral.sum() + lam) <= FORCE_TOL and abs(x @ lateral) <= FORCE_TOL
        force, yaw = _horizontal_newton_euler(SKID, terms, vdot)
        total, moment = _tyre_wrench(SKID, state)
        assert np.max(np.abs(total - force)) <= FORCE_TOL and abs(moment - yaw) <= FORCE_TOL
        if (state.normal_load > 0).all():
            share = lateral / state.normal_load
            for axle in SKID.support.axles:
                assert abs(share[axle[0]] - share[axle[1]]) <= 1e-12 * np.abs(share).max()


def test_lateral_split_by_hand() -> None:
    """Two axles at x = ∓0.3 m, loads 100, 300 N (rear right, front right) and 200, 400 N:
    g_i = N_i (a + b x_i) with Σ g = 50 N, Σ x g = 6 N m. By hand: Σ N = 1000, Σ N x = 120,
    Σ N x² = 90, so 1000 a + 120 b = 50, 120 a + 90 b = 6: a = 0.05, b = 0. With the rear axle
    unloaded the loads cannot carry the moment: equal weights, g = a + b x with 4 a = 50,
    0.36 b = 6. One axle: in proportion to the loads, equal for Σ N ≤ 0."""
    x = np.array([-0.3, 0.3, -0.3, 0.3])
    loads = np.array([[100.0, 300.0, 200.0, 400.0], [0.0, 300.0, 0.0, 400.0]])
    split = lateral_split(x, loads, np.array([50.0, 50.0]), np.array([6.0, 6.0]))
    assert np.max(np.abs(split[0] - 0.05 * loads[0])) <= 1e-12
    assert np.max(np.abs(split[1] - (12.5 + 6.0 / 0.36 * x))) <= 1e-12
    one = lateral_split(np.zeros(2), np.array([[100.0, 300.0], [-10.0, 5.0]]),
                        np.array([40.0, 40.0]), np.zeros(2))
    assert np.max(np.abs(one - [[10.0, 30.0], [20.0, 20.0]])) <= 1e-12


def test_arm_stretched_over_the_side_tips_with_the_closed_form_margin() -> None:
    """θ1 = 90°, θ2 = 0: link 2 (10 kg) reaches 2 m to the left; the centre of mass is
    (1 m · 10 kg / 80 kg) = 0.125 m left of C, beyond the edge from the left wheel (−0.2, 0.15)
    to the caster (0.225, 0), which crosses x = 0 at y = 0.15 · 0.225 / 0.425."""
    q = np.array([0.3, -0.2, 0.4, math.pi / 2, 0.0])
    terms = PAPER.terms(q, np.zeros(4))
    state = contact_state(PAPER, terms, np.zeros(4), MU)
    wheel, caster = np.array([-0.2, 0.15]), np.array([0.225, 0.0])
    x_g, y_g, z_g = _platform_com(PAPER, q)
    assert abs(x_g) <= LENGTH_TOL and abs(y_g - 0.125) <= LENGTH_TOL
    edge = wheel - caster  # counter-clockwise: the polygon lies to its left
    inward = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
    distance = inward @ (np.array([x_g, y_g]) - wheel)
    assert distance < -0.04 and abs(state.tip_margin - distance) <= LENGTH_TOL
    height = z_g - PAPER.support.floor
    assert abs(state.force_angle - math.atan2(distance, height)) <= LENGTH_TOL
    assert state.normal_load[0] < 0  # the right wheel would have to pull the floor
    # the arm along the platform, ahead: inside, with the same sign in both measures
    q[3] = 0.0
    state = contact_state(PAPER, PAPER.terms(q, np.zeros(4)), np.zeros(4), MU)
    assert state.tip_margin > 0 and state.force_angle > 0 and (state.normal_load > 0).all()


@pytest.mark.parametrize("robot", [PAPER, TIAGO], ids=["paper", "tiago"])
def test_the_standing_test_answers_as_static_margin(robot: Robot) -> None:
    """standing_test(robot, b)(q) ⇔ static_margin(robot, q) ≥ b (no tolerance: the same
    boolean), on 20000 random postures with the base anywhere within ±50 m at any heading,
    for bounds across the margins met (both answers occur), and at the boundary itself: b the
    margin at q (≥ holds) and the next float above it (it does not)."""
    rng = np.random.default_rng(7)
    states = []
    for _ in range(20000):
        q = robot.random_configuration(rng)
        q[:2] = rng.uniform(-50.0, 50.0, 2)
        q[2] = rng.uniform(-4 * math.pi, 4 * math.pi)
        states.append((q, static_margin(robot, q)))
    margins = np.array([m for _, m in states])
    for bound in np.quantile(margins, [0.02, 0.3, 0.5, 0.7, 0.98]):
        test = standing_test(robot, float(bound))
        answers = [test(q) for q, _ in states]
        assert answers == [m >= bound for _, m in states]
        assert 0 < sum(answers) < len(answers)
    for q, margin in states[:500]:
        assert standing_test(robot, margin)(q)
        assert not standing_test(robot, math.nextafter(margin, math.inf))(q)


def test_force_angle_of_a_square_at_rest() -> None:
    """A unit square, the centre of mass 0.2 m from the nearest edge at height 0.5 m."""
    corners = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    angle = force_angle(corners, np.array([0.2, 0.6, 0.5]), np.array([0, 0, 100.0]),
                        np.zeros(3))
    assert abs(angle - math.atan2(0.2, 0.5)) <= LENGTH_TOL


def test_supports_found_in_the_urdf_and_noted() -> None:
    assert TIAGO.support is not None
    assert [name.split("_")[1:3] for name in TIAGO.support.names[2:]] == [
        ["front", "right"], ["front", "left"], ["back", "right"], ["back", "left"]]
    assert TIAGO.support.floor == pytest.approx(0.0, abs=1e-12)
    assert any("caster_front_right_2_link" in note for note in TIAGO.notes)
    assert len(TIAGO.support.hull) == 6  # the wheels stick out beyond the casters


def test_casters_from_the_description(tmp_path: Path) -> None:
    source = (Path(__file__).parents[1] / "robots" / "tiago.toml").read_text()
    path = tmp_path / "tiago3.toml"
    path.write_text(source.replace("[base]\n", "[base]\ncasters = [[-0.2, 0.0]]\n").replace(
        "package://", "package://"))
    robot = Robot.from_config(path)
    assert robot.support is not None and robot.support.names[2:] == ("caster 1",)
    assert np.array_equal(robot.support.points[2], [-0.2, 0.0])
    for bad in ("[[0.1]]", "[]", "[[0.1, true]]", "0.3"):
        path.write_text(source.replace("[base]\n", f"[base]\ncasters = {bad}\n"))
        with pytest.raises(InputError, match="base.casters must be a list of"):
            Robot.from_config(path)


def test_contacts_on_a_line_are_refused() -> None:
    with pytest.raises(InputError, match="do not span a support polygon"):
        Support(("right wheel", "left wheel", "skid"),
                np.array([[0.0, -0.2], [0.0, 0.2], [0.0, 0.0]]), 0.0)


def test_support_tyres_must_fit_its_contacts() -> None:
    points = np.array([[0.2, -0.2], [0.2, 0.2], [-0.2, 0.0]])
    for tyres, angles in ((0, None), (4, None), (2, (0.5,))):
        with pytest.raises(InputError, match="a support needs between 1 and 3 tyres"):
            Support(("a", "b", "c"), points, 0.0, tyres, angles)
    assert Support(("a", "b", "c"), points, 0.0, 3).axles == ((2,), (0, 1))


def test_contact_map_is_affine_in_vdot() -> None:
    """The map the QP rows use gives the wrench of contact_state at any v̇, and the two-sided
    loads Gᵀ(GGᵀ)⁻¹w, which are the loads wherever no contact lifts."""
    support = TIAGO.support
    G = np.vstack((np.ones(6), support.points.T))
    for q, v, tau in _random_states(TIAGO, 10, 13):
        terms, vdot, state = _state(TIAGO, q, v, tau)
        cmap = contact_map(TIAGO, terms)
        x = np.append(vdot, 1.0)
        assert np.max(np.abs(cmap.wrench @ x - np.append(state.force, state.moment))) <= FORCE_TOL
        w = G @ state.normal_load
        assert np.max(np.abs(cmap.loads @ x - np.linalg.pinv(G) @ w)) <= FORCE_TOL


def _enumerated_loads(G: np.ndarray, w: np.ndarray) -> np.ndarray:
    """min ½‖N‖², G N = w, N ≥ 0 by trying every set of loaded contacts (KKT: N = Gᵀμ on the
    set, ≥ 0, and Gᵀμ ≤ 0 on the others)."""
    import itertools

    k = G.shape[1]
    for size in range(3, k + 1):
        for subset in itertools.combinations(range(k), size):
            part = G[:, subset]
            if np.linalg.matrix_rank(part) < 3:
                continue
            mu = np.linalg.solve(part @ part.T, w)
            dual = G.T @ mu
            others = [c for c in range(k) if c not in subset]
            if (dual[list(subset)] >= -1e-9).all() and (dual[others] <= 1e-9).all():
                return np.maximum(dual, 0.0)
    raise AssertionError("no one-sided split")


def test_one_sided_loads_of_six_contacts() -> None:
    """TIAGo at random states and torques (about half tip): wherever the ZMP is inside, the
    loads are ≥ 0 and equal the enumerated optimum (1e-9 N), which carries the wrench; outside,
    some load is negative."""
    support = TIAGO.support
    G = np.vstack((np.ones(6), support.points.T))
    lifted = 0
    for q, v, tau in _random_states(TIAGO, 200, 17):
        _, _, state = _state(TIAGO, q, v, tau)
        c, s = math.cos(q[2]), math.sin(q[2])
        moment = np.array([-state.moment[1], state.moment[0]])  # Σ N_c (p_c − ō), world
        w = np.array([state.force[2], c * moment[0] + s * moment[1],
                      -s * moment[0] + c * moment[1]])
        if state.tip_margin > 0:
            assert (state.normal_load >= 0).all()
            assert np.max(np.abs(state.normal_load - _enumerated_loads(G, w))) <= FORCE_TOL
            lifted += (state.normal_load == 0).any()
        else:
            assert (state.normal_load < 0).any()
    assert lifted >= 40  # the one-sided rule was exercised (57 of the 101 inside)


def test_viewer_draws_the_polygon_under_the_platform_and_the_zmp() -> None:
    from wmm.viewer.contact import contact_shapes

    arrays = {"q": RUN["q"][::50], "zmp": np.array([[0.1, 0.2]] * len(RUN["q"][::50]))}
    arrays["zmp"][0] = np.nan  # no ZMP at that sample: drawn under C
    shapes = contact_shapes(PAPER, arrays)
    edges, ball = shapes[:-1], shapes[-1]
    for k, q in enumerate(arrays["q"]):
        corners = PAPER.support.world_polygon(q)
        for edge, start, end in zip(edges, corners, np.roll(corners, -1, axis=0), strict=True):
            pose = edge.pose(k)
            assert np.max(np.abs(pose[:2, 3] - (start[:2] + end[:2]) / 2)) <= LENGTH_TOL
            half = pose[:3, 0] * edge.size[0] / 2  # the box's long axis along the edge
            assert np.max(np.abs(pose[:3, 3] + half - end - [0, 0, 0.002])) <= LENGTH_TOL
        expected = arrays["q"][0, :2] if k == 0 else [0.1, 0.2]
        assert np.max(np.abs(ball.pose(k)[:2, 3] - expected)) <= LENGTH_TOL
    assert contact_shapes(PAPER, {"q": arrays["q"]}) == []


def test_history_of_a_run_equals_the_state_sample_by_sample() -> None:
    """contact_history (all samples at once) against contact_state at each sample (1e-12
    relative), a non-finite sample left as nan."""
    from wmm.dynamics.contact import CONTACT_ARRAYS, contact_history

    arrays = {name: RUN[name][::10].copy() for name in ("t", "q", "v", "tau")}
    arrays["v"][-1, 0] = np.nan
    history = contact_history(PAPER, arrays, MU)
    for i, (q, v, tau) in enumerate(zip(arrays["q"][:-1], arrays["v"][:-1], arrays["tau"][:-1],
                                        strict=True)):
        state = _state(PAPER, q, v, tau)[2]
        for name in CONTACT_ARRAYS:
            assert np.allclose(history[name][i], getattr(state, name), rtol=1e-12, atol=1e-12)
    assert all(np.isnan(history[name][-1]).all() for name in CONTACT_ARRAYS)


@pytest.mark.parametrize("robot", [SKID, PRO], ids=lambda r: r.name)
def test_history_of_four_tyres_equals_the_state(robot: Robot) -> None:
    """contact_history on random states and torques (a mecanum τ with its spin part) against
    contact_state with the same τ (1e-12 relative, 1e-9 absolute): the history's own route to the
    wrench and its traction, spin included."""
    from wmm.dynamics.contact import CONTACT_ARRAYS, contact_history

    states = _random_states(robot, 12, 37)
    arrays = {name: np.array([state[k] for state in states])
              for k, name in enumerate(("q", "v", "tau"))}
    history = contact_history(robot, arrays, MU)
    assert history["wheel_force"].shape == (12, 4, 2)
    for i, (q, v, tau) in enumerate(states):
        state = _state(robot, q, v, tau)[2]
        for name in CONTACT_ARRAYS:
            assert np.allclose(history[name][i], getattr(state, name), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("robot", [PAPER, SKID, PRO], ids=lambda r: r.name)
def test_tipping_test_is_the_histories_margin(robot: Robot) -> None:
    """tipping_test (one state's Terms, a run's stop at a tip-over) against contact_history's
    tip margin at random states, the torques scaled from 1/20 to 25 times, some tipped
    (1e-12 m)."""
    from wmm.dynamics.contact import contact_history, tipping_test

    states = [(q, v, scale * tau) for (q, v, tau), scale in
              zip(_random_states(robot, 16, 41), np.geomspace(0.05, 25, 16), strict=True)]
    arrays = {name: np.array([state[k] for state in states])
              for k, name in enumerate(("q", "v", "tau"))}
    expected = contact_history(robot, arrays, MU)["tip_margin"]
    margin = tipping_test(robot)
    got = np.array([margin(robot.terms(q, v), tau) for q, v, tau in states])
    assert (expected < 0).any() and (expected > 0).any()
    np.testing.assert_allclose(got, expected, rtol=0, atol=LENGTH_TOL)


def test_the_centroidal_map_is_right_whatever_ran_on_the_robots_data() -> None:
    """contact_map's wrench against Newton–Euler (FORCE_TOL) after Pinocchio calls that leave
    the centre of mass's velocity in robot.data (centerOfMass with q̇, as the CoM barrier does;
    computeAllTerms) and after contact_history: in Pinocchio 4.1 computeCentroidalMapTimeVariation
    is wrong on such a Data (the module docstring), so contact_map must not use it."""
    from wmm.dynamics.contact import contact_history

    (qa, va, _), (q, v, tau) = _random_states(PAPER, 2, 11)
    terms = PAPER.terms(q, v)
    vdot = reduced_acceleration(PAPER, terms, tau)
    qddot = configuration_acceleration(PAPER, terms, vdot)
    force, moment = _newton_euler(PAPER, q, terms.qdot, qddot)
    origin = np.array([q[0], q[1], PAPER.support.floor])
    expected = np.concatenate((force, moment - np.cross(origin, force)))
    qdot_a = PAPER.null_space(qa) @ va
    for stale in (lambda: pin.centerOfMass(PAPER.model, PAPER.data, qa, qdot_a),
                  lambda: pin.computeAllTerms(PAPER.model, PAPER.data, qa, qdot_a),
                  lambda: contact_history(PAPER, {name: RUN[name][::50]
                                                  for name in ("q", "v", "tau")}, MU)):
        stale()
        wrench = contact_state(PAPER, PAPER.terms(q, v), vdot, MU)
        assert np.max(np.abs(np.concatenate((wrench.force, wrench.moment)) - expected)) \
            <= FORCE_TOL


def _history_sample_by_sample(robot: Robot, arrays: dict[str, np.ndarray]
                              ) -> dict[str, np.ndarray]:
    """The contact arrays as the readable loop computes them: per sample Robot.terms, v̇ and q̈
    (wmm.dynamics.reduced), ḣ_G at q̈ and the tyres' forward forces from eq. (9)'s wheel rows
    or D τ / r (two-dimensional products, one state at a time)."""
    from wmm.dynamics.contact import _evaluate, _tyre_maps

    support, model = robot.support, robot.model
    assert support is not None
    data, r = model.createData(), robot.axle.wheel_radius
    shares, spin = _tyre_maps(robot)
    rates, coms, tractions = [], [], []
    for q, v, tau in zip(arrays["q"], arrays["v"], arrays["tau"], strict=True):
        terms = robot.terms(q, v)
        vdot = reduced_acceleration(robot, terms, tau)
        qddot = configuration_acceleration(robot, terms, vdot)
        rates.append(pin.computeCentroidalMomentumTimeVariation(
            model, data, terms.q, terms.qdot, qddot).vector.copy())
        coms.append(data.com[0].copy())
        torque = robot.reduced_input_inverse[:shares.shape[1]] @ np.column_stack(
            (terms.reduced_mass, terms.S.T @ terms.h))
        forward = shares @ torque / r
        for w, (index, sign) in enumerate(zip(robot.wheel_indices, robot.wheel_signs,
                                                  strict=True)):
            forward[w] = (torque[w] - sign * np.append(terms.M[index] @ terms.S,
                                                       terms.h[index])) / r
        tractions.append(forward @ np.append(vdot, 1.0) + spin @ tau)
    rate, com = np.array(rates), np.array(coms)
    force = rate[:, :3] - pin.computeTotalMass(model) * model.gravity.linear
    origin = np.column_stack((arrays["q"][:, :2], np.full(len(rate), support.floor)))
    wrench = np.hstack((force, rate[:, 3:] + np.cross(com - origin, force)))
    return _evaluate(support, arrays["q"], wrench, np.array(tractions), com, MU)


@pytest.mark.parametrize("robot", [PAPER, TIAGO_WHEELS, SKID, PRO], ids=lambda r: r.name)
def test_history_equals_the_sample_by_sample_loop_bit_for_bit(robot: Robot) -> None:
    """contact_history (the reduced dynamics and the tyre maps as stacked products over the
    samples) against the readable per-sample loop it replaces, at 20 random states and
    torques (seed 41): equal bit for bit (each stacked product is its sample's own matmul)."""
    from wmm.dynamics.contact import CONTACT_ARRAYS, contact_history

    states = _random_states(robot, 20, 41)
    arrays = {name: np.array([state[k] for state in states])
              for k, name in enumerate(("q", "v", "tau"))}
    history, reference = contact_history(robot, arrays, MU), _history_sample_by_sample(
        robot, arrays)
    for name in CONTACT_ARRAYS:
        assert np.array_equal(history[name], reference[name], equal_nan=True), name
