"""The compiled limit-QP assembly and barrier rows against their readable formulations.

The readable formulations (numpy and LAPACK, the modules' arithmetic before they were
compiled) are kept here as the reference; the compiled code sums in another order, so the two
agree to round-off: 1e-12 on the normalized rows (entries of order 1) and relative 1e-12 on W
and the unnormalized rows (entries up to ~1e2).
"""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pinocchio as pin
import pytest

from wmm import load_paper_robot
from wmm.control.barriers import PositionBarrier, joint_range_measure
from wmm.control.com_barrier import CentreOfMassMeasure
from wmm.control.distance_barrier import DistanceMeasure
from wmm.control.limits import LimitedController, limit_qp
from wmm.control.python_hypot import PORTED
from wmm.dynamics.contact import robot_support
from wmm.dynamics.reduced import solve_spd
from wmm.model.robot import Robot, Terms
from wmm.scenario.limits import parse_limits
from wmm.scenario.scenario import parse_scenario
from wmm.world.proximity import ObstacleDistances

ROBOT = load_paper_robot()
TOL = 1e-12


def _states(count: int, seed: int, robot: Robot = ROBOT):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = robot.random_configuration(rng)
        terms = robot.terms(q, rng.uniform(-0.5, 0.5, robot.n_reduced))
        terms.t = float(rng.uniform(0.0, 5.0))
        yield terms


def readable_limit_qp(robot: Robot, terms: Terms, barriers) -> tuple[np.ndarray, ...]:
    """W, Â, b̂ as limit_qp computed them with numpy and LAPACK."""
    reduced_input, inputs = robot.reduced_input, robot.reduced_input.shape[1]
    rows = [barrier.rows(robot, terms) for barrier in barriers]
    a = np.concatenate([r[0] for r in rows])
    b = np.concatenate([r[1] for r in rows])
    direct = np.concatenate([r[2] if len(r) == 3 else np.zeros((len(r[1]), inputs))
                             for r in rows])
    solved = solve_spd(terms.reduced_mass, np.column_stack((reduced_input, terms.S.T @ terms.h)))
    P, vdot0 = solved[:, :inputs], -solved[:, inputs]
    W = reduced_input.T @ P
    A = a @ P + direct
    scale = np.sqrt(np.einsum("ij,ij->i", A, A))
    scale[scale == 0.0] = 1.0
    return 0.5 * (W + W.T), A / scale[:, None], -(b + a @ vdot0) / scale


def readable_com_measure(measure: CentreOfMassMeasure, robot: Robot, terms: Terms):
    """(h, ∂h/∂q·S, drift) of the centre-of-mass barrier with numpy (its module docstring)."""
    model, data, q, S = robot.model, robot.model.createData(), terms.q, terms.S
    drift_q = robot.null_space_rate(q, terms.v)
    pin.centerOfMass(model, data, q, terms.qdot, drift_q)
    com, velocity, accel = data.com[0][:2], data.vcom[0][:2], data.acom[0][:2]
    jacobian = pin.jacobianCenterOfMass(model, data, q)[:2] @ S
    c, s = math.cos(q[2]), math.sin(q[2])
    normals = measure.normals @ np.array([[c, s], [-s, c]])
    turned = np.column_stack((-normals[:, 1], normals[:, 0]))
    d, d_rate = com - q[:2], velocity - terms.qdot[:2]
    phi_rate = terms.qdot[2]
    h = normals @ d - measure.offsets - measure.margin
    dh = np.outer(turned @ d, S[2]) + normals @ (jacobian - S[:2])
    drift = (-phi_rate ** 2 * (normals @ d) + 2 * phi_rate * (turned @ d_rate)
             + normals @ (accel - drift_q[:2]))
    return h, dh, drift


def _close(fast: np.ndarray, readable: np.ndarray, relative: bool = False) -> None:
    scale = max(1.0, float(np.abs(readable).max(initial=0.0))) if relative else 1.0
    assert fast.shape == readable.shape
    assert np.abs(fast - readable).max(initial=0.0) <= TOL * scale


def test_limit_qp_equals_the_readable_assembly():
    """Speed, joint-range and centre-of-mass rows (every kind of row of a planned run but the
    distances, tested in test_limits.py) through the compiled assembly."""
    limits = dataclasses.replace(parse_limits({}, ROBOT), hold_com=True)
    controller = LimitedController(parse_scenario({}, ROBOT).apf(), ROBOT, limits)
    for terms in _states(50, 7):
        problem = limit_qp(ROBOT, terms, controller.barriers)
        W, A, b = readable_limit_qp(ROBOT, terms, controller.barriers)
        _close(problem.W, W, relative=True)
        _close(problem.A, A)
        _close(problem.b, b, relative=True)
        assert np.array_equal(problem.W, problem.W.T)


def test_limit_qp_refuses_a_mass_matrix_that_is_not_positive_definite():
    terms = next(_states(1, 2))
    terms.reduced_mass = -terms.reduced_mass
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        limit_qp(ROBOT, terms, [])


def test_com_rows_equal_the_readable_formula():
    measure = CentreOfMassMeasure(ROBOT, 0.02)
    assert robot_support(ROBOT).edges[0].shape[0] == measure.size
    barrier = PositionBarrier(measure, measure.size, (1.0, 2.0))
    for terms in _states(50, 11):
        h, dh, drift, rate = measure(ROBOT, terms)
        h_ref, dh_ref, drift_ref = readable_com_measure(measure, ROBOT, terms)
        _close(h, h_ref)
        _close(dh, dh_ref)
        _close(drift, drift_ref, relative=True)
        assert not rate.any()
        a, b = barrier.rows(ROBOT, terms)
        _close(a, dh_ref)
        _close(b, drift_ref + 3.0 * (dh_ref @ terms.v) + 2.0 * h_ref, relative=True)


def test_joint_range_rows_equal_the_readable_formula():
    """h = [q_j − lo_j, hi_j − q_j], rows [S_j; −S_j], drift [(Ṡv)_j; −(Ṡv)_j]: the signed
    form is exact (±1 products, a + (−b) = a − b), so the two are bit-identical."""
    index = np.array([3, 4])  # the arm's joints
    lower, upper = np.array([-1.0, 0.3]), np.array([1.5, 1.3])
    measure = joint_range_measure(index, lower, upper)
    for terms in _states(20, 5):
        h, dh, drift, rate = measure(ROBOT, terms)
        q, rows = terms.q[index], terms.S[index]
        nsr = ROBOT.null_space_rate(terms.q, terms.v)[index]
        assert np.array_equal(h, np.concatenate((q - lower, upper - q)))
        assert np.array_equal(dh, np.concatenate((rows, -rows)))
        assert np.array_equal(drift, np.concatenate((nsr, -nsr)))
        assert not rate.any()
        a, b = PositionBarrier(measure, 4, (1.5, 0.5)).rows(ROBOT, terms)
        assert np.array_equal(a, dh)
        _close(b, drift + 2.0 * (dh @ terms.v + rate) + 0.75 * h, relative=True)


class _CountingDistances(ObstacleDistances):
    """Counts coal's collision tests (the measure's: ``within_reach``)."""

    tests = 0

    def within_reach(self, q: np.ndarray, t: float, reach: np.ndarray) -> np.ndarray:
        self.tests += 1
        return super().within_reach(q, t, reach)


def test_distance_pairs_within_reach_are_coals_with_its_test_skipped_where_none_can_be():
    """Along a random walk toward a wall, past a column and a moving ball (0.01 s, 4 ± 10 mm
    forward and ≤ 0.02 rad per step), the pairs the distance barrier finds within reach are
    those of coal's collision test at every state (its bound only skips the test where it would
    find none), and the test was skipped at most states where no pair is within reach."""
    world = parse_scenario({"obstacles": [
        {"shape": "box", "size": [0.2, 3.0, 3.0], "position": [3.2, 0.0, 1.5]},
        {"shape": "cylinder", "size": [0.3, 1.0], "position": [2.0, 1.6, 0.5]},
        {"shape": "sphere", "size": [0.25], "position": [0.5, -2.5, 0.6],
         "velocity": [0.3, 0.0, 0.0]}]}, ROBOT).world
    screened = DistanceMeasure(_CountingDistances(ROBOT, world), 0.05, alpha=1.0, buffer=0.1)
    truth = ObstacleDistances(ROBOT, world)
    rng = np.random.default_rng(4)
    q = np.zeros(ROBOT.nq)
    q[3], q[4] = 0.3, 0.8
    steps, near_states, tests = 400, 0, 0
    forward, jitter = np.r_[0.004, 0.0, 0.0, 0.0, 0.0], np.r_[0.01, 0.01, 0.02, 0.02, 0.02]
    for k in range(steps):
        q = q + forward + rng.uniform(-1, 1, ROBOT.nq) * jitter
        terms = ROBOT.terms(q, rng.uniform(-0.3, 0.3, ROBOT.n_reduced))
        terms.t = 0.01 * k
        before = screened.distances.tests  # type: ignore[attr-defined]
        screened(ROBOT, terms)
        tests += screened.distances.tests - before  # type: ignore[attr-defined]
        reach, near = screened.near(terms)  # the call's pairs (after its forward kinematics)
        assert near == truth.closer_than(terms.q, terms.t, reach)
        near_states += bool(near)
    assert 0 < near_states < steps
    assert tests - near_states < (steps - near_states) // 4  # measured: 7 of 261


def test_the_reach_is_the_readable_formula_with_pythons_hypot_bit_for_bit():
    """reach = margin + (‖v_j‖ + ‖ω_j‖ R_b + ‖ṗ_o‖)/α₁ + δ with the norms by math.hypot on
    Pinocchio's own views of the joints' velocities (the measure's arithmetic before its
    screen read them in bulk), at random states among a wall and a moving ball; to round-off
    on a Python whose math.hypot rounds otherwise than the ported one."""
    world = parse_scenario({"obstacles": [
        {"shape": "box", "size": [0.2, 3.0, 3.0], "position": [1.2, 0.0, 1.5]},
        {"shape": "sphere", "size": [0.25], "position": [0.5, -0.5, 0.6],
         "velocity": [0.3, -0.1, 0.0]}]}, ROBOT).world
    measure = DistanceMeasure(ObstacleDistances(ROBOT, world), 0.05, alpha=0.7, buffer=0.1)
    data, objects = measure.data, measure.distances.geometry.geometryObjects
    for terms in _states(30, 12):
        measure(ROBOT, terms)
        reach, _ = measure.near(terms)
        for k, (body, obstacle) in enumerate(measure.distances.pairs):
            joint = objects[body].parentJoint
            speed = (math.hypot(*data.v[joint].linear.tolist())
                     + math.hypot(*data.v[joint].angular.tolist()) * measure._radius[k]
                     + math.hypot(*world.obstacles[obstacle].velocity(terms.t)))
            expected = 0.05 + speed / 0.7 + 0.1
            assert (reach[k] == expected if sys.version_info[:2] == PORTED  # its hypot
                    else math.isclose(reach[k], expected, rel_tol=1e-15))


def test_the_joint_buffers_are_pinocchios_velocities_and_placements_live():
    """The bulk views (rows: v, ω; a, α; R column by column, o) hold data.v, data.a and
    data.oMi exactly, after every forward kinematics on the Data."""
    from wmm.control.distance_barrier import _joint_buffers

    data, rng = ROBOT.model.createData(), np.random.default_rng(14)
    velocities, accelerations, placements = _joint_buffers(data)
    for terms in _states(5, 13):
        pin.forwardKinematics(ROBOT.model, data, terms.q, terms.qdot, rng.normal(size=ROBOT.nv))
        for j in range(ROBOT.model.njoints):
            assert np.array_equal(velocities[j], data.v[j].vector)
            assert np.array_equal(accelerations[j], data.a[j].vector)
            assert np.array_equal(placements[j, :9].reshape(3, 3).T, data.oMi[j].rotation)
            assert np.array_equal(placements[j, 9:], data.oMi[j].translation)
    assert not any(view.flags.writeable for view in (velocities, accelerations, placements))


def readable_point_drift(data: pin.Data, joint: int, point: np.ndarray) -> np.ndarray:
    """p̈ at v̇ = 0 of a body-fixed point, with numpy (wmm.control.distance_barrier)."""
    R = data.oMi[joint].rotation
    omega, v_o = R @ data.v[joint].angular, R @ data.v[joint].linear
    alpha, a_o = R @ data.a[joint].angular, R @ data.a[joint].linear
    r = point - data.oMi[joint].translation
    return a_o + np.cross(omega, v_o) + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))


def test_normal_drift_equals_the_readable_formula():
    from wmm.control.barrier_kernels import normal_drift

    data, rng = ROBOT.model.createData(), np.random.default_rng(8)
    for terms in _states(20, 9):
        pin.forwardKinematics(ROBOT.model, data, terms.q, terms.qdot,
                              ROBOT.null_space_rate(terms.q, terms.v))
        for joint in range(1, ROBOT.model.njoints):
            point, normal = rng.normal(size=3), rng.normal(size=3)
            placement = np.r_[data.oMi[joint].rotation.T.ravel(), data.oMi[joint].translation]
            fast = normal_drift(normal, placement, data.v[joint].vector, data.a[joint].vector,
                                point)
            readable = normal @ readable_point_drift(data, joint, point)
            assert abs(fast - readable) <= TOL * max(1.0, abs(readable))


def test_the_compiled_feasibility_test_is_numpys() -> None:
    """qp_assembly.nominal_feasible against the readable test (|τ| ≤ τ_max and Â τ ≥ b̂, numpy),
    at random problems placed so that both answers occur, boundary cases and NaN included."""
    from wmm.control.qp_assembly import nominal_feasible

    rng = np.random.default_rng(11)
    answers = set()
    for trial in range(2000):
        n, p = 6, int(rng.integers(0, 12))
        A, tau = rng.normal(size=(p, n)), rng.normal(size=n)
        torque = np.abs(tau) + rng.normal(0.0, 0.3, n)
        b = A @ tau + rng.normal(0.0, 0.3, p)
        if trial % 7 == 0:
            b = A @ tau  # on the rows' boundary
        if trial % 11 == 0:
            tau[int(rng.integers(n))] = np.nan
        readable = bool((np.abs(tau) <= torque).all() and (A @ tau >= b).all())
        assert nominal_feasible(tau, torque, A, b) == readable
        answers.add(readable)
    assert answers == {True, False}


def readable_limit_step(tau_nominal, torque, W, A, b, spin, spin_factor, H, g, G, low,
                        previous, start, working, x):
    """LimitedController._solve_qp's numpy set-up before it was compiled, then the solver."""
    from wmm.control import active_set

    n, p = len(torque), len(b)
    H[:n, :n] = W
    if spin is not None:
        H[:n, :n] += spin_factor * spin
    g[:n] = -W @ tau_nominal
    G[:p, :n] = A
    low[:p] = b
    tau = np.minimum(np.maximum(tau_nominal, -torque), torque)
    slack = b - A @ tau
    start[:n], start[n:] = tau, np.maximum(slack, 0.0)
    working[:p], working[p:2 * p] = slack > 0, slack <= 0
    working[2 * p:2 * p + n], working[2 * p + n:] = tau == -torque, tau == torque
    status, _ = active_set.solve(H, g, G, low, previous, start, working, x, 200)
    previous[:] = working
    return status, np.minimum(np.maximum(x[:n], -torque), torque), np.maximum(x[n:], 0.0)


def _limit_buffers(n: int, p: int, rho: float = 100.0):
    H = np.zeros((n + p, n + p))
    H[n:, n:] = 1e-6 * rho * np.eye(p)
    g = np.zeros(n + p)
    g[n:] = rho
    G = np.zeros((2 * p + 2 * n, n + p))
    G[:p, n:] = G[p:2 * p, n:] = np.eye(p)
    G[2 * p:2 * p + n, :n], G[2 * p + n:, :n] = np.eye(n), -np.eye(n)
    return [H, g, G, np.zeros(2 * p + 2 * n), np.zeros(2 * p + 2 * n, dtype=np.int64),
            np.zeros(n + p), np.zeros(2 * p + 2 * n, dtype=np.int64), np.zeros(n + p)]


def test_the_compiled_limit_step_is_the_readable_set_up_and_solve_bit_for_bit() -> None:
    """qp_assembly.limit_step against the numpy set-up it replaces (then the same solver), along
    sequences of random problems (warm starts carried over), 0 to 9 rows, with and without a
    spin term, τ_nom inside and outside the box: the same status, x, working sets, τ and δ
    (np.array_equal, signs of zeros included), the largest slack δ.max(initial=0), and NOMINAL
    exactly where the readable feasibility test holds."""
    from wmm.control.qp_assembly import NOMINAL, limit_step

    rng = np.random.default_rng(17)
    answers = set()
    for sequence in range(60):
        n, p = 5, int(rng.integers(0, 10))
        torque = rng.uniform(0.5, 3.0, n)
        spin = None
        if sequence % 3 == 0:
            axis = rng.normal(size=(n, 1))
            spin = axis @ axis.T / float((axis.T @ axis)[0, 0])
        mine, readable = _limit_buffers(n, p), _limit_buffers(n, p)
        for _ in range(15):
            root = rng.normal(size=(n, n))
            W = root @ root.T + 0.1 * np.eye(n)
            A = rng.normal(size=(p, n))
            A /= np.linalg.norm(A, axis=1, keepdims=True)
            tau_nominal = rng.normal(0.0, 2.0, n)
            b = A @ tau_nominal + rng.normal(0.0, 0.5, p) - 0.3
            factor = 0.0 if spin is None else 1e-6 * float(np.diag(W).mean())
            tau, slack = np.empty(n), np.empty(p)
            status, largest = limit_step(tau_nominal, torque, W, A, b,
                                         np.zeros((0, 0)) if spin is None else spin, factor,
                                         *mine, 200, tau, slack)
            feasible = bool((np.abs(tau_nominal) <= torque).all() and (A @ tau_nominal >= b).all())
            answers.add(feasible)
            assert (status == NOMINAL) == feasible
            if feasible:
                assert largest == 0.0
                continue
            expected = readable_limit_step(tau_nominal, torque, W, A, b, spin, factor, *readable)
            assert status == expected[0]
            assert largest == float(expected[2].max(initial=0.0))
            pairs = ((tau, expected[1]), (slack, expected[2]), *zip(mine, readable, strict=True))
            for ours, theirs in pairs:
                assert np.array_equal(ours, theirs)
                assert np.array_equal(np.signbit(ours), np.signbit(theirs))
    assert answers == {True, False}
