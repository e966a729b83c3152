"""Robot.terms (its products in wmm.model.terms_kernel) against its readable formulation.

The readable formulation (numpy and Pinocchio, Robot.terms before its products were compiled)
is kept here as the reference; the kernel does the same operations in the same order (the
products through the same BLAS routines), so the two agree bit for bit, on every bundled robot:
the paper's, TIAGo (with and without wheel joints), the omnidirectional and skid-steer bases,
and the mounted arm. Independently of numpy, every field is also its definition in Robot's
single-purpose methods to 1e-12 (those methods multiply in other shapes: round-off apart).
The compiled base motion (S, q̇ = S v, Ṡ v on an axle) is also AxleGeometry's readable methods
bit for bit on axles of every offset, over angles of every size, and Robot.terms takes what
Robot's other methods take (lists, other dtypes, strided or read-only arrays) with the same
numbers, and refuses a wrong size with their InputError.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.model.base import AxleGeometry
from wmm.model.robot import Robot, Terms
from wmm.model.terms import LazyTerms
from wmm.model.terms_kernel import axle_motion

NAMES = ("paper", "tiago", "tiago_wheels", "tiago_pro", "skid_ur5", "omni_ur5", "rover_panda")
TOL = 1e-12
_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.fixture(scope="module", params=NAMES)
def robot(request: pytest.FixtureRequest) -> Robot:
    return wmm.Robot.from_config(request.param)


def _states(robot: Robot, n: int = 20) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(7)
    states = []
    for _ in range(n):
        q = robot.random_configuration(rng)
        q[:2], q[2] = rng.normal(size=2), rng.uniform(-4.0, 4.0)
        states.append((q, rng.normal(size=robot.n_reduced)))
    return states


def _readable_terms(robot: Robot, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
    """Robot.terms' fields by numpy's products (its formulation before wmm.model.terms_kernel).
    """
    model, data = robot.model, robot.model.createData()
    S = robot.null_space(q)
    qdot = S @ v
    drift = robot.null_space_rate(q, v)
    M = pin.crba(model, data, q).copy()
    h = pin.rnea(model, data, q, qdot, drift).copy()
    J = np.empty((4, robot.n_reduced))
    J[:3] = pin.computeFrameJacobian(model, data, q, robot.ee_id, _WORLD)[:3] @ S
    J[3] = S[2]
    X = np.append(data.oMf[robot.ee_id].translation, q[2])
    return {"S": S, "qdot": qdot, "drift": drift, "M": M, "h": h,
            "G": pin.computeGeneralizedGravity(model, data, q).copy(), "X": X, "J": J,
            "reduced_mass": S.T @ M @ S, "reduced_bias": S.T @ h}


def test_the_terms_are_the_readable_formulation_bit_for_bit(robot: Robot) -> None:
    for q, v in _states(robot):
        terms = robot.terms(q, v)
        for name, expected in _readable_terms(robot, q, v).items():
            assert np.array_equal(getattr(terms, name), expected), name


def test_the_terms_are_their_definitions(robot: Robot) -> None:
    for q, v in _states(robot, 5):
        terms = robot.terms(q, v)
        M, S = robot.mass_matrix(q), robot.null_space(q)
        qdot = S @ v
        h = (M @ robot.null_space_rate(q, v) + robot.coriolis_matrix(q, qdot) @ qdot
             + robot.gravity(q))
        expected = {"M": M, "h": h, "G": robot.gravity(q), "X": robot.task(q),
                    "J": robot.task_jacobian(q), "reduced_mass": S.T @ M @ S,
                    "reduced_bias": S.T @ h}
        for name, value in expected.items():
            scale = max(1.0, float(np.abs(value).max()))
            assert np.abs(getattr(terms, name) - value).max() < TOL * scale, name


def test_later_terms_leave_earlier_ones_alone(robot: Robot) -> None:
    """Terms are kept by caches (ClosedLoop, the limit QP): no field is a buffer that the next
    call (or another Pinocchio call on the robot's data) writes into."""
    (q, v), (q2, v2) = _states(robot, 2)
    terms = robot.terms(q, v)
    kept = {name: np.copy(getattr(terms, name)) for name in Terms.__slots__
            if isinstance(getattr(terms, name), np.ndarray)}
    robot.terms(q2, v2)
    robot.task_jacobian_rate(q2, v2)
    for name, value in kept.items():
        assert np.array_equal(getattr(terms, name), value), name


def test_later_terms_share_no_memory(robot: Robot) -> None:
    """Every field is its own array: none overlaps another field, the previous Terms' fields or
    the robot's templates (S is filled from a copy of the null-space template)."""
    (q, v), (q2, v2) = _states(robot, 2)
    first, second = robot.terms(q, v), robot.terms(q2, v2)
    fields = [getattr(terms, name) for terms in (first, second) for name in Terms.__slots__
              if name not in ("q", "v") and isinstance(getattr(terms, name), np.ndarray)]
    fields.append(robot._null_space_template)
    for i, field in enumerate(fields):
        assert not any(np.shares_memory(field, other) for other in fields[i + 1:])


def test_gravity_is_computed_at_its_first_read_with_the_same_bits(robot: Robot) -> None:
    """G is made at its first read (Terms.G), on a Data of its own: read after later terms and
    other Pinocchio calls on the robot's Data, it is computeGeneralizedGravity at the Terms' q
    on a fresh Data bit for bit, the same array at every read; LazyTerms reads it the same."""
    (q, v), (q2, v2) = _states(robot, 2)
    terms = robot.terms(q, v)
    assert terms._gravity is None
    robot.terms(q2, v2)
    robot.task_jacobian_rate(q2, v2)
    expected = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
    assert np.array_equal(terms.G, expected)
    assert terms.G is terms.G
    lazy = LazyTerms(robot, q, v, 0.0)
    assert np.array_equal(lazy.G, expected)
    assert np.array_equal(lazy.M, terms.M)


def test_the_compiled_axle_motion_is_the_axle_geometry_bit_for_bit() -> None:
    """axle_motion against AxleGeometry.null_space, numpy's S @ v and AxleGeometry.drift on axles
    of any offset (p_y ≠ 0 too), constant rows of any values, φ from 1e-9 to 1e4 rad, both signs,
    and speeds over six decades."""
    rng = np.random.default_rng(11)
    for _ in range(2000):
        axle = AxleGeometry(tuple(rng.normal(size=2) * 0.3), 0.25, 0.1)
        nv = int(rng.integers(5, 12))
        n = int(rng.integers(2, nv - 1))
        template = np.zeros((nv, n))
        template[3:] = rng.normal(size=(nv - 3, n))
        q = rng.normal(size=nv)
        q[2] = rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-9, 4)
        v = rng.normal(size=n) * 10.0 ** rng.uniform(-3, 3)
        S_expected = axle.null_space(q, template.copy())
        S, qdot, drift = template.copy(), np.empty(nv), np.empty(nv)
        axle_motion(q, v, *axle.offset, S, qdot, drift)
        assert np.array_equal(S, S_expected)
        assert np.array_equal(qdot, S_expected @ v)
        assert np.array_equal(drift, axle.drift(q, v, np.zeros(nv)))


@pytest.mark.filterwarnings("ignore:np.dot\\(\\) is faster on contiguous arrays")
def test_terms_take_what_the_other_methods_take(robot: Robot) -> None:
    """A list, a float32 array, a strided view, a read-only array: the Terms of the float64
    vector _vector makes of them, bit for bit (numba compiles axle_motion for a strided v once,
    and says that np.dot is faster on a contiguous one)."""
    (q, v), = _states(robot, 1)
    q32, v32 = q.astype(np.float32), v.astype(np.float32)
    padded_q, padded_v = np.repeat(q, 2)[::2], np.repeat(v, 2)[::2]
    frozen_q, frozen_v = q.copy(), v.copy()
    frozen_q.flags.writeable = frozen_v.flags.writeable = False
    for given_q, given_v, float_q, float_v in (
            (list(q), list(v), q, v), (q32, v32, q32.astype(float), v32.astype(float)),
            (padded_q, padded_v, q, v), (frozen_q, frozen_v, q, v)):
        terms, expected = robot.terms(given_q, given_v), robot.terms(float_q, float_v)
        for name in Terms.__slots__:
            value = getattr(terms, name)
            if isinstance(value, np.ndarray):
                assert value.dtype == np.float64 and np.array_equal(value,
                                                                    getattr(expected, name))


def test_terms_refuse_a_wrong_size_as_the_other_methods_do(robot: Robot) -> None:
    (q, v), = _states(robot, 1)
    for bad_q, bad_v, message in ((q[:-1], v, "q must have"), (q, np.append(v, 0.0), "v must have"),
                                  (q[:, None], v, "q must have"), ("q", v, "q must be"),
                                  (q, None, "v must")):
        with pytest.raises(wmm.InputError, match=message):
            robot.terms(bad_q, bad_v)
