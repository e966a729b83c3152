"""The distance measure's array path (ObstacleDistances.pair_rows, body_position, the compiled
joint Jacobians and normal drifts) against the readable formulation it replaces: per pair a
Proximity, ``body_placement`` for the sphere's centre and one ``normal_drift`` call; numpy's
(mask ∘ J) S for the joint Jacobians. Bit-identical unless stated."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from wmm import load_paper_robot
from wmm.control.distance_barrier import DistanceMeasure
from wmm.model.robot import Terms
from wmm.scenario.scenario import parse_scenario
from wmm.world.proximity import ObstacleDistances, _joint_jacobians, _supporting_columns

ROBOT = load_paper_robot()
ROOM = [{"shape": "box", "size": [0.2, 3.0, 3.0], "position": [2.5, -2.0, 1.5]},
        {"shape": "cylinder", "size": [0.3, 1.0], "position": [0.5, 1.6, 0.5]},
        {"shape": "sphere", "size": [0.25], "position": [1.75, 2.2, 2.4],
         "velocity": [-0.5, 0.0, 0.0]},
        {"shape": "box", "size": [0.4, 0.4, 0.4],
         "waypoints": [[0.0, 1.0, 0.0, 0.2], [2.0, 1.0, 1.0, 0.2]]}]
"""A wall, a column, a drifting ball and a box on waypoints."""
WORLD = parse_scenario({"obstacles": ROOM}, ROBOT).world


def _states(count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = ROBOT.random_configuration(rng)
        q[4] = rng.uniform(0.3, 1.3)
        terms = ROBOT.terms(q, rng.uniform(-0.3, 0.3, ROBOT.n_reduced))
        terms.t = float(rng.uniform(0.0, 3.0))
        yield terms


@pytest.mark.parametrize("compiled", [True, False])
def test_pair_rows_are_the_proximities(compiled: bool) -> None:
    """Two instances asked in the same order (coal's GJK starts from its last answer)."""
    distances = ObstacleDistances(ROBOT, WORLD, compiled=compiled)
    reference = ObstacleDistances(ROBOT, WORLD, compiled=compiled)
    rng = np.random.default_rng(3)
    for terms in _states(12, 4):
        pairs = sorted(rng.choice(len(distances.pairs), size=7, replace=False).tolist())
        rows = distances.pair_rows(terms.q, terms.t, pairs, terms.S)
        for m, proximity in enumerate(reference.proximities(terms.q, terms.t, pairs=pairs)):
            assert rows.distances[m] == proximity.distance
            for mine, theirs in ((rows.normals, proximity.normal),
                                 (rows.body_points, proximity.body_point),
                                 (rows.obstacle_points, proximity.obstacle_point),
                                 (rows.point_jacobians, proximity.point_jacobian),
                                 (rows.gradients, proximity.gradient)):
                np.testing.assert_array_equal(mine[m], theirs)
            assert rows.rates[m] == proximity.rate


def test_pair_rows_are_the_numpy_formulation() -> None:
    """J_p S = (J S)_v − [p]× (J S)_ω (numpy, from Pinocchio's J of the body's joint),
    gradient nᵀ J_p S, rate −nᵀ ṗ_o: to 1e-12."""
    distances = ObstacleDistances(ROBOT, WORLD)
    model, data = ROBOT.model, ROBOT.model.createData()
    objects = distances.geometry.geometryObjects
    for terms in _states(12, 9):
        pairs = list(range(len(distances.pairs)))
        rows = distances.pair_rows(terms.q, terms.t, pairs)
        pin.computeJointJacobians(model, data, terms.q)
        for m, (body, k) in enumerate(distances.pairs):
            joint = objects[body].parentJoint
            JS = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.WORLD) @ terms.S
            p, n = rows.body_points[m], rows.normals[m]
            point_jacobian = JS[:3] - np.cross(p, JS[3:].T).T
            np.testing.assert_allclose(rows.point_jacobians[m], point_jacobian, rtol=0,
                                       atol=1e-12)
            np.testing.assert_allclose(rows.gradients[m], n @ point_jacobian, rtol=0, atol=1e-12)
            velocity = WORLD.obstacles[k].velocity(terms.t)
            assert abs(rows.rates[m] + n @ velocity) <= 1e-12


def test_body_position_is_the_body_placements_origin() -> None:
    distances = ObstacleDistances(ROBOT, WORLD)
    for terms in _states(20, 5):
        distances.distances(terms.q, terms.t)
        for body in range(len(distances.body_names)):
            np.testing.assert_array_equal(distances.body_position(body),
                                          distances.body_placement(body).translation)


def test_body_positions_are_each_bodys_position() -> None:
    for compiled in (True, False):
        distances = ObstacleDistances(ROBOT, WORLD, compiled=compiled)
        for terms in _states(10, 9):
            distances.distances(terms.q, terms.t)
            positions = distances.body_positions()
            for body in range(len(distances.body_names)):
                np.testing.assert_array_equal(positions[body], distances.body_position(body))


@pytest.mark.parametrize("compiled", [True, False])
def test_within_reach_is_closer_than_with_those_pairs_measured(compiled: bool) -> None:
    """The pairs (some, none or every one within reach) and every field of their rows."""
    fused = ObstacleDistances(ROBOT, WORLD, compiled=compiled)
    apart = ObstacleDistances(ROBOT, WORLD, compiled=compiled)
    rng = np.random.default_rng(10)
    for index, terms in enumerate(_states(18, 11)):
        reach = rng.uniform(0.0, 1.5, len(fused.pairs)) * (index % 3)  # index % 3 == 0: none
        near = fused.within_reach(terms.q, terms.t, reach)
        expected = apart.closer_than(terms.q, terms.t, reach)
        assert near.tolist() == expected
        if expected:
            for mine, theirs in zip(vars(fused._rows(terms.q, near, terms.S)).values(),
                                    vars(apart.pair_rows(terms.q, terms.t, expected,
                                                         terms.S)).values(), strict=True):
                np.testing.assert_array_equal(mine, theirs)


def test_jacobian_center_of_mass_leaves_computejointjacobians_data_j() -> None:
    """After centerOfMass at (q, q̇, a) and jacobianCenterOfMass, data.J is (bit for bit)
    computeJointJacobians' at q, from forwardKinematics(q) or with q: what
    ``kinematics_at(q, jacobians=True)`` takes it for."""
    model = ROBOT.model
    centre, kinematics, own = model.createData(), model.createData(), model.createData()
    for terms in _states(200, 31):
        pin.centerOfMass(model, centre, terms.q, terms.qdot, terms.drift)
        pin.jacobianCenterOfMass(model, centre, True)
        pin.forwardKinematics(model, kinematics, terms.q)
        pin.computeJointJacobians(model, kinematics)
        pin.computeJointJacobians(model, own, terms.q)
        assert np.array_equal(centre.J, kinematics.J) and np.array_equal(centre.J, own.J)
        assert np.any(centre.J != 0.0)


def _assert_same_rows(borrowing: ObstacleDistances, own: ObstacleDistances, terms: Terms,
                      pairs: list[int]) -> None:
    """The pairs' rows at the state of ``terms`` by both instances, bit for bit."""
    for mine, theirs in zip(vars(borrowing.pair_rows(terms.q, terms.t, pairs)).values(),
                            vars(own.pair_rows(terms.q, terms.t, pairs)).values(), strict=True):
        np.testing.assert_array_equal(mine, theirs)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_callers_jacobians_are_its_own(compiled: bool) -> None:
    """With the centre of mass's two calls on ``data`` and ``kinematics_at(q, jacobians=True)``
    the rows at q are those of an instance computing its own data.J (no computeJointJacobians
    of its own); a caller's pass at another q without ``jacobians`` makes it compute them."""
    borrowing = ObstacleDistances(ROBOT, WORLD, compiled=compiled)
    own = ObstacleDistances(ROBOT, WORLD, compiled=compiled)
    model, pairs = ROBOT.model, list(range(len(WORLD.obstacles) * 2))
    states = list(_states(12, 13))
    for terms, other in zip(states, states[1:] + states[:1], strict=True):
        pin.centerOfMass(model, borrowing.data, terms.q, terms.qdot, terms.drift)
        pin.jacobianCenterOfMass(model, borrowing.data, True)
        borrowing.kinematics_at(terms.q, jacobians=True)
        _assert_same_rows(borrowing, own, terms, pairs)
        pin.centerOfMass(model, borrowing.data, other.q, other.qdot, other.drift)
        borrowing.kinematics_at(other.q)  # data.J unknown: computed anew from the placements
        _assert_same_rows(borrowing, own, other, pairs)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_callers_kinematics_are_its_own(compiled: bool) -> None:
    """After centerOfMass at (q, q̇, a) on ``data`` and ``kinematics_at(q)`` the distances,
    rows, clearance and body placements at q are those of an instance running its own
    kinematics; the state measured before stays right after a caller's pass at another q."""
    borrowing = ObstacleDistances(ROBOT, WORLD, compiled=compiled)
    own = ObstacleDistances(ROBOT, WORLD, compiled=compiled)
    model, pairs = ROBOT.model, list(range(len(WORLD.obstacles) * 2))
    states = list(_states(12, 12))
    for terms, other in zip(states, states[1:] + states[:1], strict=True):
        pin.centerOfMass(model, borrowing.data, terms.q, terms.qdot, terms.drift)
        borrowing.kinematics_at(terms.q)
        np.testing.assert_array_equal(borrowing.distances(terms.q, terms.t),
                                      own.distances(terms.q, terms.t))
        pin.centerOfMass(model, borrowing.data, other.q, other.qdot, other.drift)
        borrowing.kinematics_at(other.q)  # a caller's pass elsewhere, then q asked again
        _assert_same_rows(borrowing, own, terms, pairs)
        for body in range(len(own.body_names)):
            np.testing.assert_array_equal(borrowing.body_placement(body).homogeneous,
                                          own.body_placement(body).homogeneous)
        pin.centerOfMass(model, borrowing.data, other.q, other.qdot, other.drift)
        borrowing.kinematics_at(other.q)
        assert borrowing.clearance(other.q, other.t) == own.clearance(other.q, other.t)


def test_joint_jacobians_are_numpys_product() -> None:
    """Bit-identical for the paper robot (exact products, at most two non-zero per entry);
    to 1e-12 relative for dense random matrices."""
    model, data = ROBOT.model, ROBOT.model.createData()
    carried = _supporting_columns(model, list(range(1, model.njoints)))
    for terms in _states(20, 6):
        pin.computeJointJacobians(model, data, terms.q)
        np.testing.assert_array_equal(_joint_jacobians(carried, data.J, terms.S),
                                      (carried * data.J) @ terms.S)
    rng = np.random.default_rng(7)
    J, S = rng.normal(size=(6, model.nv)), rng.normal(size=(model.nv, ROBOT.n_reduced))
    expected = (carried * J) @ S
    np.testing.assert_allclose(_joint_jacobians(carried, J, S), expected, rtol=0,
                               atol=1e-12 * np.abs(expected).max())


def _readable_at(measure: DistanceMeasure, terms) -> tuple[np.ndarray, ...]:
    """DistanceMeasure.at as a loop over Proximity objects (the formulation before the arrays:
    ``body_placement`` for a sphere's centre, one ``normal_drift`` per pair)."""
    from wmm.control.barrier_kernels import normal_drift

    pin.forwardKinematics(ROBOT.model, measure.data, terms.q, terms.qdot, terms.drift)
    reach, near = measure.near(terms)
    distances, objects = measure.distances, measure.distances.geometry.geometryObjects
    h, drift, rate = reach - measure.margin, np.zeros(measure.size), np.zeros(measure.size)
    dh = np.zeros((measure.size, ROBOT.n_reduced))
    for k, proximity in zip(near, distances.proximities(terms.q, terms.t, pairs=near),
                            strict=True):
        body = distances.pairs[k][0]
        point = (distances.body_placement(body).translation
                 if isinstance(objects[body].geometry, coal.Sphere) else proximity.body_point)
        joint = objects[body].parentJoint
        placement = np.r_[measure.data.oMi[joint].rotation.T.ravel(),
                          measure.data.oMi[joint].translation]
        h[k], dh[k], rate[k] = proximity.distance - measure.margin, proximity.gradient, \
            proximity.rate
        drift[k] = normal_drift(proximity.normal, placement, measure.data.v[joint].vector,
                                measure.data.a[joint].vector, point)
    return h, dh, drift, rate


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("buffer", [0.1, 1e3])
def test_the_measures_rows_are_the_readable_loops(buffer: float, compiled: bool) -> None:
    """``buffer`` 1e3: every pair within reach; 0.1: the broad phase's few; on both paths of
    ObstacleDistances (the compiled GJK, coal)."""
    fast = DistanceMeasure(ObstacleDistances(ROBOT, WORLD, compiled=compiled), 0.05,
                           buffer=buffer)
    readable = DistanceMeasure(ObstacleDistances(ROBOT, WORLD, compiled=compiled), 0.05,
                               buffer=buffer)
    rows = 0
    for terms in _states(30, 8):
        for mine, theirs in zip(fast(ROBOT, terms), _readable_at(readable, terms), strict=True):
            np.testing.assert_array_equal(mine, theirs)
        rows = fast.rows_computed
    assert rows > 0


def test_the_kept_world_jacobian_is_pinocchios_data_j_live() -> None:
    """row_arguments' J, the view of data.J kept at construction, holds data.J exactly after
    every computeJointJacobians (with q and from the placements), on both paths."""
    for compiled in (True, False):
        distances = ObstacleDistances(ROBOT, WORLD, compiled=compiled)
        for terms in _states(4, 21):
            distances.distances(terms.q, terms.t)
            J = distances.row_arguments(terms.q, np.zeros(0, dtype=np.int64), terms.S)[1]
            assert np.array_equal(J, distances.data.J) and np.any(J != 0.0)
            pin.computeJointJacobians(ROBOT.model, distances.data, terms.q * 0.5)
            assert np.array_equal(J, distances.data.J)
