"""Planned states made configurations a batch at a time (wmm.planning.configurations) and the
shortcutter's legs and turns (wmm.planning.shortcut.Shortcutter) as arrays.

Truth from outside the code under test: the formulation the planners used a float at a time
before — q from the template's list, (x, y) = BaseMotion.platform(P_x, P_y, φ) in Python floats,
a leg's states ax + tx·w, j + d·w at the fractions w of np.linspace, a turn's at its headings.
Asserted bit for bit (no tolerance): the planners' answers are kept for q's exact bytes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import wmm
from wmm.planning.base_motion import base_motion
from wmm.planning.configurations import LEG, TURN, Configurations
from wmm.planning.shortcut import Shortcutter

ROBOTS = {name: wmm.Robot.from_config(name) for name in ("paper", "skid_ur5", "omni_ur5",
                                                          "tiago_pro_boxes")}


def _one_at_a_time(robot: wmm.Robot, template: np.ndarray, px: float, py: float, phi: float,
                   joints: list[float] | None) -> np.ndarray:
    """The planners' former q: platform in Python floats, the driven joints set one by one."""
    values = template.tolist()
    values[0], values[1] = base_motion(robot).platform(px, py, phi)
    values[2] = phi
    for index, value in zip(robot.arm_indices, joints or [], strict=False):
        values[index] = value
    return np.array(values)


def _bits(q: np.ndarray) -> list[int]:
    return np.ascontiguousarray(q).view(np.int64).ravel().tolist()


@pytest.mark.parametrize("name", list(ROBOTS))
def test_a_batch_of_planned_states_is_the_configurations_made_one_at_a_time(name: str) -> None:
    """500 random planned states (headings over ±4π, points over ±20 m), the arm free and held
    (no joints: the template's), bit for bit; one at a time (``of_state``) as in a batch."""
    robot = ROBOTS[name]
    rng = np.random.default_rng(7)
    template = robot.random_configuration(rng)
    arm = list(robot.arm_indices)
    configurations = Configurations(base_motion(robot), template, arm)
    points = rng.uniform(-20.0, 20.0, (500, 2))
    headings = rng.uniform(-4 * math.pi, 4 * math.pi, 500)
    joints = rng.uniform(-3.0, 3.0, (500, len(arm)))
    free = configurations(points, headings, joints)
    held = configurations.of_values(np.column_stack((points, headings)))
    for rows, batch in ((np.column_stack((points, headings, joints)), free),
                        (np.column_stack((points, headings)), held)):
        assert _bits(np.array([configurations.of_state(row) for row in rows])) == _bits(batch)
    for k in range(500):
        (px, py), phi = points[k].tolist(), float(headings[k])
        assert _bits(free[k]) == _bits(_one_at_a_time(robot, template, px, py, phi,
                                                      joints[k].tolist()))
        assert _bits(held[k]) == _bits(_one_at_a_time(robot, template, px, py, phi, None))


@pytest.mark.parametrize("name", list(ROBOTS))
def test_the_planned_points_of_configurations_are_base_motions_points(name: str) -> None:
    """Configurations.points at 500 random configurations (headings over ±4π, the base over
    ±20 m) is BaseMotion.point of each (Python floats), bit for bit."""
    robot = ROBOTS[name]
    rng = np.random.default_rng(8)
    motion = base_motion(robot)
    q = np.array([robot.random_configuration(rng) for _ in range(500)])
    q[:, :2] = rng.uniform(-20.0, 20.0, (500, 2))
    q[:, 2] = rng.uniform(-4 * math.pi, 4 * math.pi, 500)
    points = Configurations(motion, q[0], list(robot.arm_indices)).points(q)
    assert _bits(points) == _bits(np.array([motion.point(state) for state in q]))


@pytest.mark.parametrize("name", list(ROBOTS))
def test_legs_and_turns_are_the_configurations_made_one_at_a_time(name: str) -> None:
    """A leg's states are P = a + w (b − a), θ = θ_a + w (θ_b − θ_a) at w of np.linspace(0, 1),
    a turn's P and θ fixed at np.linspace(start, end) (and turns of none), as many as the
    former formulas give (n = max(1, ⌈max(|b − a| / resolution, max |θ_b − θ_a| /
    angle_step)⌉) + 1 by numpy, n = max(1, ⌈|end − start| / angle_step⌉) + 1): the
    configurations of 200 random ones (Python floats; one leg that does not move), bit for
    bit, three parts at a time, all 600 in one batch, and a tenth of its states alone."""
    robot = ROBOTS[name]
    rng = np.random.default_rng(3)
    template = robot.random_configuration(rng)
    arm = list(robot.arm_indices)
    cutter = Shortcutter(lambda q, order: len(order),
                         Configurations(base_motion(robot), template, arm), 0.7, 0.01)
    everything, expected = [], []
    for trial in range(200):
        a, b = rng.uniform(-5.0, 5.0, (2, 2))
        ja, jb = rng.uniform(-2.0, 2.0, (2, len(arm)))
        if trial == 0:
            b, jb = a, ja
        heading, start, end = rng.uniform(-7.0, 7.0, 3).tolist()
        parts = np.array([np.r_[LEG, a, b, heading, heading, ja, jb],
                          np.r_[TURN, a, a, start, end, ja, ja],  # a turn
                          np.r_[TURN, a, a, start, start, ja, ja]])  # none: linspace's step 0
        leg_count = max(1, math.ceil(max(np.hypot(*(b - a)) / cutter.resolution,
                                         np.abs(jb - ja).max(initial=0.0) / cutter.angle_step)))
        turn_count = max(1, math.ceil(abs(end - start) / cutter.angle_step))
        fractions = np.linspace(0.0, 1.0, leg_count + 1).tolist()
        (ax, ay), (tx, ty) = a.tolist(), (b - a).tolist()
        made = [np.array([_one_at_a_time(
            robot, template, ax + tx * w, ay + ty * w, heading,
            [j + d * w for j, d in zip(ja.tolist(), (jb - ja).tolist(), strict=True)])
            for w in fractions])]
        for stop, count in ((end, turn_count + 1), (start, 2)):
            made.append(np.array([_one_at_a_time(robot, template, ax, ay, phi, ja.tolist())
                                  for phi in np.linspace(start, stop, count).tolist()]))
        q, counts = cutter.states(parts)
        assert counts.tolist() == [len(states) for states in made]
        assert _bits(q) == _bits(np.vstack(made))
        everything.append(parts)
        expected += made
    parts = np.vstack(everything)
    q, counts = cutter.states(parts)
    assert _bits(q) == _bits(np.vstack(expected))
    which = np.flatnonzero(rng.uniform(size=len(q)) < 0.1)
    assert _bits(cutter.configurations.legs_and_turns(parts, counts, which)) == _bits(q[which])
