"""The compiled tracking law (wmm.control.tracking_kernel) against its readable formulation.

The readable formulation (numpy, tracking.py's arithmetic before it was compiled) is kept here
as the reference; the kernel does the same operations in the same order, so the two agree to
1e-12 (measured: bit for bit), and so do the shared Terms (Sᵀ h, Ṡ v) with their definitions.
"""

from __future__ import annotations

import math

import numpy as np

from wmm import load_paper_robot
from wmm.control.apf import APFController
from wmm.control.tracking import STANDING_SPEED, TrackingController, TrackingGains
from wmm.control.tracking_kernel import (
    REFERENCE_ERROR_JOINTS,
    reference_ahead,
    reference_error,
    reference_point,
    tracking_errors,
    tracking_torque,
)
from wmm.model.robot import Robot, Terms
from wmm.planning.reference import Reference, time_parameterize

ROBOT = load_paper_robot()
TOL = 1e-12


def _axle_pose(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, float]:
    c, s = math.cos(q[2]), math.sin(q[2])
    ox, oy = robot.axle.offset
    return np.array([q[0] + c * ox - s * oy, q[1] + s * ox + c * oy]), float(q[2])


def _readable_errors(robot: Robot, q: np.ndarray, q_ref: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    p, phi = _axle_pose(robot, q)
    p_ref, phi_ref = _axle_pose(robot, q_ref)
    c, s = math.cos(phi), math.sin(phi)
    d = p_ref - p
    base = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], phi_ref - phi])
    return base, (q_ref - q)[list(robot.arm_indices)]


def _readable_torque(robot: Robot, terms: Terms, g: TrackingGains, base: np.ndarray,
                     e_theta: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray) -> np.ndarray:
    (e_x, e_y, e_phi), (v1_ref, v2_ref) = base.tolist(), v_ref[:2].tolist()
    v1_c = v1_ref * math.cos(e_phi) + g.k_x * e_x
    v2_c = v2_ref + g.k_y * v1_ref * e_y + (g.k_phi * abs(v1_ref) + g.k_phi0) * math.sin(e_phi)
    vdot = np.empty(robot.n_reduced)
    vdot[0] = a_ref[0] + g.K_v * (v1_c - terms.v[0])
    vdot[1] = a_ref[1] + g.K_v * (v2_c - terms.v[1])
    vdot[2:] = a_ref[2:] + g.K_D * (v_ref[2:] - terms.v[2:]) + g.K_P * e_theta
    generalized = terms.reduced_mass @ vdot + terms.S.T @ terms.h
    return robot.reduced_input_inverse @ generalized


def test_the_kernel_is_the_readable_law() -> None:
    rng = np.random.default_rng(7)
    gains = TrackingGains(k_x=1.3, k_y=3.5, k_phi=2.2, k_phi0=0.4, K_v=4.5, K_P=3.0, K_D=5.0)
    arm = np.array(ROBOT.arm_indices, dtype=np.int64)
    worst_errors = worst_torque = 0.0
    for _ in range(200):
        q, q_ref = (ROBOT.random_configuration(rng) for _ in range(2))
        terms = ROBOT.terms(q, rng.uniform(-0.5, 0.5, ROBOT.n_reduced))
        v_ref, a_ref = rng.uniform(-1.0, 1.0, (2, ROBOT.n_reduced))
        base, joints = np.empty(3), np.empty(len(arm))
        tracking_errors(q, q_ref, ROBOT.axle.offset, arm, base, joints)
        base_ref, joints_ref = _readable_errors(ROBOT, q, q_ref)
        worst_errors = max(worst_errors, np.abs(base - base_ref).max(),
                           np.abs(joints - joints_ref).max())
        tau = tracking_torque(base, joints, terms.v, v_ref, a_ref, gains.array,
                              terms.reduced_mass, terms.reduced_bias, ROBOT.reduced_input_inverse)
        expected = _readable_torque(ROBOT, terms, gains, base_ref, joints_ref, v_ref, a_ref)
        worst_torque = max(worst_torque, np.abs(tau - expected).max() / np.abs(expected).max())
    assert worst_errors <= TOL
    assert worst_torque <= TOL


def test_the_gains_array_is_in_field_order() -> None:
    gains = TrackingGains(k_x=1.0, k_y=2.0, k_phi=3.0, k_phi0=4.0, K_v=5.0, K_P=6.0, K_D=7.0)
    assert gains.array.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]


def test_the_shared_terms_are_their_definitions() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = ROBOT.random_configuration(rng)
        v = rng.uniform(-0.5, 0.5, ROBOT.n_reduced)
        terms = ROBOT.terms(q, v)
        assert np.abs(terms.reduced_bias - terms.S.T @ terms.h).max() <= TOL
        assert np.abs(terms.drift - ROBOT.null_space_rate(q, v)).max() <= TOL
        Sdot = ROBOT.null_space_derivative(q, v)
        assert np.abs(terms.drift - Sdot @ v).max() <= TOL


def _tracking_two_references() -> tuple[TrackingController, Reference, Reference]:
    """A tracking controller on the first of two timed paths (there and back)."""
    speed, torque = np.full(ROBOT.n_reduced, 0.5), np.full(ROBOT.n_reduced, 20.0)
    path = np.zeros((40, ROBOT.nq))
    path[:, 0], path[:, 2] = np.linspace(0.0, 1.0, 40), np.linspace(0.0, 0.5, 40)
    path[:, list(ROBOT.arm_indices)] = np.linspace(0.0, 0.3, 40)[:, None]
    first = time_parameterize(ROBOT, path, speed, torque)
    second = time_parameterize(ROBOT, path[::-1].copy(), speed, torque)
    final = APFController(goal=np.zeros(4), K=np.eye(4), KD=np.eye(4))
    return TrackingController(ROBOT, first, final), first, second


def test_the_errors_are_the_readable_ones_of_the_interpolated_reference() -> None:
    """TrackingController._errors_at (the reference and the errors in one compiled call) equals
    Reference.at then the readable errors bit for bit along a clock that repeats (RK4's shared
    stage times), runs past the end, and after the reference is replaced (a replanning)."""
    tracking, first, second = _tracking_two_references()
    rng = np.random.default_rng(11)
    clocks = [0.0, 0.05, 0.05, 0.1, 0.1, 0.15, 0.15, 0.2, *rng.uniform(0.0, first.duration, 50),
              first.duration, first.duration + 1.0]
    for reference in (first, second):
        tracking.reference = reference
        for clock in clocks:
            q = reference.at(clock)[0] + rng.normal(0.0, 0.05, ROBOT.nq)
            q_ref, v_ref, a_ref = reference.at(clock)
            expected = (*_readable_errors(ROBOT, q, q_ref), v_ref, a_ref)
            for mine, readable in zip(tracking._errors_at(q, clock), expected, strict=True):
                assert np.array_equal(mine, readable)


def test_the_compiled_segment_point_is_the_references_own() -> None:
    """reference_point(Reference.timing, t, 2.0) equals Reference.segment_point(t) bit for bit
    (tolerance 0; k and the floats' bits) before the start (−0 too), on the knots, between them,
    at and past the end. Among the times are some whose τ·τ differs from τ ** 2 (libm's pow) in
    the last bit, which the kernel must not fold its power into."""
    _, reference, _ = _tracking_two_references()
    rng = np.random.default_rng(23)
    times = [-1.0, -0.0, 0.0, *reference.t, *rng.uniform(0.0, reference.duration, 2000),
             reference.duration, reference.duration + 0.5]
    folded = 0
    for time in map(float, times):
        expected = reference.segment_point(time)
        point = reference_point(reference.timing, time, 2.0)
        assert point[0] == expected[0]
        assert np.array(point[1:]).tobytes() == np.array(expected[1:]).tobytes()
        if 0.0 <= time < reference.duration:
            tau = time - reference.t[expected[0]]
            folded += tau * tau != tau ** 2
    assert folded > 0


def _states_off_the_reference(reference, seed: int, count: int = 200) -> list:
    """Terms at ``count`` random clocks of the reference, q 5 cm / rad off it, v random, t set."""
    rng = np.random.default_rng(seed)
    states = []
    for clock in rng.uniform(0.0, reference.duration, count):
        q = reference.at(clock)[0] + rng.normal(0.0, 0.05, ROBOT.nq)
        terms = ROBOT.terms(q, rng.uniform(-0.5, 0.5, ROBOT.n_reduced))
        terms.t = float(clock)
        states.append(terms)
    return states


def test_the_torque_is_the_law_at_the_errors_cached_or_not() -> None:
    """TrackingController.torque, where the errors are not cached yet (computed with the torque
    in one call, reference_torque) and where they are, equals tracking_torque at _errors_at's
    errors, and caches those errors, bit for bit (tolerance 0)."""
    tracking, reference, _ = _tracking_two_references()
    for terms in _states_off_the_reference(reference, seed=29):
        errors = tracking._errors_at(terms.q, terms.t)
        expected = tracking_torque(*errors[:2], terms.v, *errors[2:], tracking.gains.array,
                                   terms.reduced_mass, terms.reduced_bias,
                                   ROBOT.reduced_input_inverse)
        tracking._last_errors = None
        fresh = tracking.torque(ROBOT, terms)
        cached = tracking._errors(terms)
        assert all(np.array_equal(a, b) for a, b in zip(cached, errors, strict=True))
        assert fresh.tobytes() == expected.tobytes()
        assert tracking.torque(ROBOT, terms).tobytes() == expected.tobytes()
        assert tracking._errors(terms) is cached


def test_each_torque_is_a_new_array_and_the_errors_are_those_of_the_last_state() -> None:
    """Along states that alternate (as RK4's stages and step ends do), every τ that
    TrackingController.torque returned keeps its numbers (a new array each time, as a limit
    QP's Solution keeps it), and after each the cached errors are _errors_at's at that state,
    bit for bit (tolerance 0), the earlier state's recomputed when asked again."""
    tracking, reference, _ = _tracking_two_references()
    states = _states_off_the_reference(reference, seed=31, count=60)
    kept: list[tuple[np.ndarray, bytes]] = []
    for first, second in zip(states[::2], states[1::2], strict=True):
        for terms in (first, second, first):
            tau = tracking.torque(ROBOT, terms)
            kept.append((tau, tau.tobytes()))
            expected = tracking._errors_at(terms.q, terms.t)
            assert all(np.array_equal(a, b)
                       for a, b in zip(tracking._errors(terms), expected, strict=True))
    assert all(tau.tobytes() == bits for tau, bits in kept)
    assert len({id(tau) for tau, _ in kept}) == len(kept)


def test_the_monitored_energy_is_the_readable_one() -> None:
    """lyapunov while tracking, W + ½ ė_θᵀ ė_θ + ½ e_θᵀ K_P e_θ, equals its readable numpy
    formulation bit for bit (tolerance 0) at states off the reference."""
    tracking, reference, _ = _tracking_two_references()
    for terms in _states_off_the_reference(reference, seed=19):
        (e_x, e_y, e_phi), e_theta, v_ref, _ = tracking._errors(terms)
        rate, g = v_ref[2:] - terms.v[2:], tracking.gains
        expected = float(0.5 * (e_x ** 2 + e_y ** 2) + (1 - math.cos(e_phi)) / g.k_y
                         + 0.5 * rate @ rate + 0.5 * g.K_P * e_theta @ e_theta)
        assert tracking.lyapunov(terms) == expected


def _readable_behind(base: np.ndarray, joints: np.ndarray, v_ref: np.ndarray) -> float:
    behind = np.r_[base[0], base[2], joints] * np.sign(v_ref)
    if abs(v_ref[0]) <= STANDING_SPEED:
        behind[0] = abs(base[0])
    return float(behind.max())


def test_how_far_the_reference_is_ahead_is_the_readable_measure() -> None:
    """reference_ahead against e_x, e_φ, e_θ signed by v_ref, the base standing or not and
    v_ref's entries zero, positive or negative (tolerance 0: signs and maxima are exact)."""
    rng = np.random.default_rng(13)
    for _ in range(500):
        base, joints = rng.normal(size=3), rng.normal(size=len(ROBOT.arm_indices))
        v_ref = rng.normal(size=ROBOT.n_reduced) * rng.integers(0, 2, ROBOT.n_reduced)
        if rng.random() < 0.3:
            v_ref[0] = rng.uniform(-STANDING_SPEED, STANDING_SPEED)
        ahead = reference_ahead(base, joints, v_ref, STANDING_SPEED)
        assert ahead == _readable_behind(base, joints, v_ref)


def test_the_reference_error_is_numpys_bit_for_bit() -> None:
    """hypot + Σ|e_θ| as numpy's np.hypot(e_x, e_y) + np.abs(e_θ).sum(), exactly (0 difference),
    for every joint count it takes, magnitudes 1e-8 to 1e3 mixed so that another summation
    order would show (it does at 8 joints, numpy's pairwise sum: checked too)."""
    rng = np.random.default_rng(7)
    for _ in range(20000):
        n = int(rng.integers(0, REFERENCE_ERROR_JOINTS + 1))
        joints = rng.standard_normal(n) * 10.0 ** rng.integers(-8, 4, n)
        base = rng.standard_normal(3) * 10.0 ** rng.integers(-8, 3, 3)
        assert reference_error(base, joints) == float(np.hypot(base[0], base[1]) +
                                                      np.abs(joints).sum())
    joints = rng.standard_normal((2000, REFERENCE_ERROR_JOINTS + 1)) * 10.0 ** rng.integers(
        -8, 4, (2000, REFERENCE_ERROR_JOINTS + 1))
    assert any(reference_error(np.zeros(3), row) != float(np.abs(row).sum()) for row in joints)
