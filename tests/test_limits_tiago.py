"""Limits of a robot other than the paper's: the URDF's own, and TIAGo held within them.

Truth from outside the code under test: the URDF read by yourdfpy (not Pinocchio, which
wmm.control.limits reads for the driven joints), and the plain APF run of the same scenario.
Closed-loop tolerance 1e-8 as in tests/test_limits.py (rtol 1e-9 integration of continuous-time
barriers; the torque box is exact).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

import wmm
from wmm import InputError
from wmm.control.limits import LimitedController, violations
from wmm.files.data import robots_dir
from wmm.output.results import time_to_goal
from wmm.scenario.limits import PAPER_LIMITS, parse_limits, urdf_limits
from wmm.scenario.scenario import load_scenario
from wmm.simulation.simulate import simulate

LOOP_TOL = 1e-8
SCENARIO = robots_dir() / "scenarios" / "tiago_reach_limits.toml"


@pytest.fixture(scope="module")
def tiago() -> wmm.Robot:
    return wmm.Robot.from_config("tiago")


def _urdf_joints(robot: wmm.Robot) -> dict[str, yourdfpy.Joint]:
    return yourdfpy.URDF.load(str(robot.urdf_path), build_scene_graph=False,
                              load_meshes=False).joint_map


@pytest.mark.parametrize("name", ["tiago", "tiago_wheels"])
def test_defaults_are_the_urdf_limits(name: str) -> None:
    robot = wmm.Robot.from_config(name)
    joints = _urdf_joints(robot)
    limits = parse_limits({}, robot)
    arm = robot.arm_joint_names
    wheel = joints["wheel_right_joint"].limit
    assert np.array_equal(limits.torque, [wheel.effort, joints["wheel_left_joint"].limit.effort,
                                          *(joints[j].limit.effort for j in arm)])
    r, b = robot.params["r"], robot.params["R"] / 2
    assert limits.speed[0] == pytest.approx(r * wheel.velocity, rel=1e-15)  # 1.0 m/s
    assert limits.speed[1] == pytest.approx(r * wheel.velocity / b, rel=1e-15)
    assert np.array_equal(limits.speed[2:], [joints[j].limit.velocity for j in arm])
    assert limits.position == {robot.joint_names.index(j): (joints[j].limit.lower,
                                                            joints[j].limit.upper) for j in arm}
    assert limits.alpha_speed == PAPER_LIMITS["alpha_speed"]


def test_scenario_keys_override_joint_by_joint(tiago: wmm.Robot) -> None:
    defaults = parse_limits({}, tiago)
    arm_2, arm_3 = (tiago.joint_names.index(j) for j in ("arm_2_joint", "arm_3_joint"))
    limits = parse_limits({"position": {"arm_2_joint": [-80.0, 60.0],
                                        "arm_3_joint": [-math.inf, math.inf]},
                           "joint_rate": {"torso_lift_joint": 0.05}, "W_max": 90.0}, tiago)
    assert limits.position[arm_2] == (math.radians(-80.0), math.radians(60.0))
    assert arm_3 not in limits.position  # [-inf, inf]: no range
    assert {j: r for j, r in limits.position.items() if j not in (arm_2, arm_3)} == {
        j: r for j, r in defaults.position.items() if j not in (arm_2, arm_3)}
    assert limits.speed[2] == 0.05 and np.array_equal(limits.speed[3:], defaults.speed[3:])
    assert limits.speed[0] == defaults.speed[0] and limits.speed[1] == math.radians(90.0)
    with pytest.raises(InputError, match=r"limits.position.arm_2_joint must be \[lower, upper\]"):
        parse_limits({"position": {"arm_2_joint": [-math.inf, 60.0]}}, tiago)


def test_a_urdf_without_wheel_limits_requires_the_keys(tiago: wmm.Robot, tmp_path: Path) -> None:
    text = Path(tiago.urdf_path).read_text()
    for side in ("right", "left"):  # drop the wheel joints' <limit> elements
        start = text.index(f'<joint name="wheel_{side}_joint"')
        limit = text.index("<limit", start)
        text = text[:limit] + text[text.index("/>", limit) + 2:]
    urdf = tmp_path / "tiago.urdf"
    urdf.write_text(text)
    robot = wmm.Robot(tiago.model, tiago.base, tiago.ee_frame, urdf_path=urdf)
    assert urdf_limits(robot).wheel_torque == (None, None)
    assert urdf_limits(robot).joint_torque == urdf_limits(tiago).joint_torque
    torque = [6.0, 6.0, *parse_limits({}, tiago).torque[2:].tolist()]
    with pytest.raises(InputError, match="limits.torque is required: the URDF gives no effort"):
        parse_limits({}, robot)
    with pytest.raises(InputError, match="limits.V_max is required: the URDF gives no velocity"):
        parse_limits({"torque": torque}, robot)
    with pytest.raises(InputError, match="limits.W_max is required"):
        parse_limits({"torque": torque, "V_max": 0.5}, robot)
    limits = parse_limits({"torque": torque, "V_max": 0.5, "W_max": 60.0}, robot)
    assert limits.speed[0] == 0.5 and limits.position == parse_limits({}, tiago).position


def test_tiago_within_its_urdf_ranges(tiago: wmm.Robot) -> None:
    """The plain APF takes arm_2 below its range; the QP holds every limit and still arrives."""
    scenario = load_scenario(SCENARIO, tiago)
    limits = scenario.limits
    assert limits is not None
    q0 = scenario.start_configuration(tiago)
    arm_2 = tiago.joint_names.index("arm_2_joint")
    plain = simulate(tiago, scenario.apf(), q0, options=scenario.options).arrays
    assert plain["q"][:, arm_2].min() < limits.position[arm_2][0] - 0.5  # -2.10 vs -1.571
    limited = LimitedController(scenario.apf(), tiago, limits)
    run = simulate(tiago, limited, q0, options=scenario.options, recorders=limited.recorders())
    assert run.status == "completed"
    worst = violations(tiago, limits, run.arrays)
    assert max(worst.values()) <= LOOP_TOL, worst
    torso = tiago.joint_names.index("torso_lift_joint")
    assert run.arrays["q"][:, torso].max() >= limits.position[torso][1] - 1e-3  # a range binds
    assert limited.statistics.slack_evaluations == 0 and limited.statistics.failures == 0
    arrays = run.arrays
    assert time_to_goal(arrays["t"], arrays["X"], scenario.goal_X, 0.01) is not None
    assert np.linalg.norm(arrays["X"][-1, :3] - scenario.goal_X[:3]) < 1e-3
