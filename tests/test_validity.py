"""The planners' compiled validity check (wmm.planning.validity) against its reference.

Truth from outside the code under test: the reference check of the planners before it,
wmm.dynamics.contact.standing_test (⇔ static_margin ≥ bound, Pinocchio's centre of mass) and
ObstacleDistances.clear (coal's collision test with a security margin); Pinocchio's joint
placements. The same boolean is asserted at every state (no tolerance), near the boundaries
too: margins and tip bounds at a state's own clearance and tip margin and within 1e-7 m of it.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import wmm
from wmm.dynamics.contact import standing_test, static_margin
from wmm.planning import validity
from wmm.planning.base_motion import base_motion
from wmm.planning.configurations import Configurations
from wmm.planning.validity import validity_test
from wmm.world.obstacles import parse_world
from wmm.world.proximity import ObstacleDistances

ROBOTS = {name: wmm.Robot.from_config(name) for name in ("paper", "tiago_pro_boxes", "skid_ur5")}
WORLD = parse_world([
    {"shape": "box", "size": [0.4, 3.0, 2.0], "position": [1.2, 0.0, 1.0]},
    {"shape": "cylinder", "size": [0.2, 1.5], "position": [-0.9, 0.8, 0.75]},
    {"shape": "sphere", "size": [0.3], "position": [0.0, -1.1, 1.2]}], "test")
NEAR = (0.0, 1e-9, -1e-9, 1e-7, -1e-7, 1e-4, -1e-4, 1e-2, -1e-2)
"""Offsets (m) of a tip bound from a state's own tip margin."""
BEYOND_BAND = (3e-5, -3e-5, 1e-4, -1e-4, 1e-2, -1e-2)
WITHIN_BAND = (0.0, 1e-7, -1e-7, 5e-6, -5e-6)
"""Offsets (m) of a margin from a state's own clearance, beyond and within CLEARANCE_BAND.
Within ~1e-6 m of the margin coal's test is no function of q (its GJK starts from the previous
call's guess: the same q answers either way after different calls); there the compiled check
asks it (ASK_CLEARANCE), as the planners did at every state."""


def _states(robot: wmm.Robot, count: int, seed: int) -> list[np.ndarray]:
    """Random postures with the base within 1.5 m of the origin (among the obstacles), any
    heading."""
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(count):
        q = robot.random_configuration(rng)
        q[:2] = rng.uniform(-1.5, 1.5, 2)
        q[2] = rng.uniform(-math.pi, math.pi)
        states.append(q)
    return states


def _outcome(check, q: np.ndarray) -> int:
    return validity._check(q, check.matrices, check.rows, check.indices, check.simplex)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_the_compiled_check_answers_as_the_reference(name: str) -> None:
    """validity_test(q) ⇔ standing_test(q) and clear(q) at 400 random states for margins and
    bounds across the values met (both answers occur), and at 60 states for bounds at the
    state's own tip margin and 1e-9 … 1e-2 m either side (ASK_STANDING occurs: static_margin
    decides), for margins 3e-5 … 1e-2 m either side of its clearance; within the band coal is
    asked (ASK_CLEARANCE)."""
    robot = ROBOTS[name]
    distances = ObstacleDistances(robot, WORLD)
    states = _states(robot, 400, seed=5)
    clearances = np.array([distances.clearance(q, 0.0) for q in states])
    margins = np.array([static_margin(robot, q) for q in states])
    seen: set[int] = set()

    def agree(q: np.ndarray, upright: float, margin: float) -> bool:
        check = validity_test(robot, distances, upright, margin, 0.0)
        assert check is not None
        seen.add(_outcome(check, q))
        expected = standing_test(robot, upright)(q) and distances.clear(q, 0.0, margin)
        return check(q) == expected

    for margin in np.quantile(clearances[clearances > 0], [0.2, 0.5, 0.8]):
        upright = float(np.quantile(margins, 0.3))
        check = validity_test(robot, distances, upright, float(margin), 0.0)
        assert check is not None
        standing = standing_test(robot, upright)
        answers = [check(q) for q in states]
        assert answers == [standing(q) and distances.clear(q, 0.0, float(margin))
                           for q in states]
        assert 0 < sum(answers) < len(answers)
    for q, clearance, margin in list(zip(states, clearances, margins, strict=True))[:60]:
        for offset in NEAR:
            assert agree(q, float(margin) + offset, 0.05)
        if clearance <= 0:
            continue
        for offset in BEYOND_BAND:
            assert agree(q, float(np.min(margins)) - 1.0, float(clearance) + offset)
        for offset in WITHIN_BAND:
            check = validity_test(robot, distances, None, float(clearance) + offset, 0.0)
            assert _outcome(check, q) == validity.ASK_CLEARANCE
    assert seen == {validity.VALID, validity.INVALID, validity.ASK_STANDING,
                    validity.ASK_CLEARANCE}


@pytest.mark.parametrize("name", list(ROBOTS))
def test_the_compiled_kinematics_are_pinocchios(name: str) -> None:
    """ᵒM_i of every joint within 1e-12 of Pinocchio's forwardKinematics (the base within 1.5 m
    of the origin)."""
    robot = ROBOTS[name]
    check = validity_test(robot, ObstacleDistances(robot, WORLD), None, 0.1, 0.0)
    assert check is not None
    first = 1 + check.indices[0, 2]  # after the head and the driven joints
    joints = check.indices[first:first + robot.model.njoints]
    data = robot.model.createData()
    frames = np.tile(np.eye(4), (robot.model.njoints, 1, 1))
    work = np.zeros((2, 4, 4))
    for q in _states(robot, 200, seed=11):
        validity._kinematics(q, joints, check.matrices[:robot.model.njoints],
                             check.rows[1:1 + robot.model.njoints], frames, work)
        pin.forwardKinematics(robot.model, data, q)
        expected = np.array([placement.homogeneous for placement in data.oMi])
        np.testing.assert_allclose(frames, expected, rtol=0.0, atol=1e-12)


def test_robots_out_of_its_reach_keep_the_reference() -> None:
    """A robot with a mesh body (TIAGo's URDF) has no compiled check."""
    tiago = wmm.Robot.from_config("tiago")
    assert validity_test(tiago, ObstacleDistances(tiago, WORLD), None, 0.1, 0.0) is None


def _meeting(check, met: list[np.ndarray]):
    """The check, each configuration it is asked at appended to ``met``."""
    def undecided(q: np.ndarray) -> bool:
        met.append(q)
        return check(q)

    return undecided


def _asking(check, states: np.ndarray, asked: list[int]):
    """The check, each state it is asked at recorded (its row in ``states``) in ``asked``."""
    def undecided(q: np.ndarray) -> bool:
        asked.append(next(k for k in range(len(states)) if np.array_equal(states[k], q)))
        return check(q)

    return undecided


@pytest.mark.parametrize("name", list(ROBOTS))
def test_a_batch_answers_as_the_states_checked_one_at_a_time(name: str) -> None:
    """first_invalid(states, order, undecided) is the first position of the order whose state
    check(q) finds invalid (len(order) if none), the reference asked (``undecided``) exactly
    at the states the compiled check leaves to it, in order, up to the first invalid one;
    planned_test at a planned state (P_x, P_y, φ, θ) is check at its configuration
    (wmm.planning.configurations, bit for bit), the reference asked there exactly where the
    compiled check leaves it. States at tip bounds equal to some states' own margins make the
    reference decide some of them."""
    robot = ROBOTS[name]
    distances = ObstacleDistances(robot, WORLD)
    states = np.array(_states(robot, 120, seed=9))
    margins = [static_margin(robot, q) for q in states]
    rng = np.random.default_rng(2)
    configurations = Configurations(base_motion(robot), states[0], list(robot.arm_indices))
    asked_somewhere = False
    for upright in (float(np.quantile(margins, 0.1)), margins[3], margins[40]):
        check = validity_test(robot, distances, upright, 0.05, 0.0)
        assert check is not None
        outcomes = [_outcome(check, q) for q in states]
        answers = [check(q) for q in states]
        for _ in range(30):
            order = rng.permutation(len(states))[:rng.integers(1, len(states))]
            asked: list[int] = []
            expected = next((i for i, k in enumerate(order.tolist()) if not answers[k]),
                            len(order))
            assert check.first_invalid(states, order, _asking(check, states, asked)) == expected
            reached = order.tolist()[:expected + 1]
            assert asked == [k for k in reached if outcomes[k] >= validity.ASK_STANDING]
            asked_somewhere |= bool(asked)
        values = np.column_stack((np.array([base_motion(robot).point(q) for q in states]),
                                  states[:, 2], states[:, list(robot.arm_indices)]))
        met: list[np.ndarray] = []
        state, test = check.planned_test(values.shape[1], configurations.template,
                                         _meeting(check, met))
        for row in values:
            q = configurations.of_values(row[None])[0]
            state[:] = row
            met.clear()
            assert test() == check(q)
            assert [m.tobytes() for m in met] == (
                [q.tobytes()] if _outcome(check, q) >= validity.ASK_STANDING else [])
    assert asked_somewhere
