"""Scenario files: start, goal, gains and integration settings, validated before any work.

A scenario is TOML; every key is optional and defaults to the paper's §5 scenario::

    [start]
    X = [1.0, 0.0, 3.732, 0.0]     # x_A, y_A, z_A (m), φ (degrees)
    fixed = { theta1 = 0.0 }       # degrees (revolute) or m: the extra choice that places
                                   # the base, since X does not (Robot.inverse_task)
    [goal]
    X = [3.0, 3.463, 3.0, 30.0]
    [controller]
    K = [1.0, 1.0, 1.0, 1.0]       # diagonal of K (a 4x4 list also works)
    KD = [2.0, 2.0, 2.0, 1.0]      # diagonal of K_D
    joint_damping = 1.0            # optional (redundant robots): D on v, one or n − 1 numbers
    posture = { gain = 1.0, reference = { arm_1_joint = 20.0 } }   # optional: spring on θ
    [simulation]
    t_final = 700.0                # s; see wmm.simulation.simulate.SimulationOptions for the rest
    [limits]                       # optional: torque, speed and joint limits held by a QP;
    V_max = 0.25                   # missing keys: wmm.scenario.limits.PAPER_LIMITS for the paper's
                                   # robot, else the URDF's limits (docs/limits.md)
    [[obstacles]]                  # optional, repeatable: wmm.world.obstacles, docs/obstacles.md
    shape = "sphere"
    size = 0.3
    position = [2.0, 1.5, 3.0]
    [planner]                      # method = "apf" | "vortex", eta, rho0, vortex
    method = "vortex"              # (wmm.control.obstacle_apf)
    [optimal_control]              # optional: wmm optimize and the MPC controller
    horizon = 20.0                 # (wmm.scenario.optimal_control, docs/optimal_control.md)

Any unknown key, wrong shape, NaN, unreachable goal or singular start raises
:class:`~wmm.errors.InputError` with one line naming the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from wmm.control.apf import APFController
from wmm.control.controller import Controller
from wmm.control.limits import Limits
from wmm.control.obstacle_apf import PLANNER_KEYS, Planner, check_world, parse_planner
from wmm.errors import InputError, shown
from wmm.files.data import robots_dir
from wmm.files.paths import given_path
from wmm.files.tomlfile import check_sections, float_array, read_toml
from wmm.model.robot import Robot
from wmm.scenario.limits import LIMIT_KEYS, check_start, parse_limits
from wmm.scenario.optimal_control import (
    OPTIMAL_CONTROL_KEYS,
    OptimalControlOptions,
    parse_optimal_control,
)
from wmm.simulation.simulate import SimulationOptions, check_budget
from wmm.world.obstacles import OBSTACLE_KEYS, World, parse_world

PAPER_START = (1.0, 0.0, 3.732, 0.0)
PAPER_START_FIXED = {"theta1": 0.0}
PAPER_GOAL = (3.0, 3.463, 3.0, 30.0)
PAPER_K = (1.0, 1.0, 1.0, 1.0)
"""The paper's 'K = K1' is not given; K = I is an assumption. The time to the goal is erratic in
K = k·I, since the final θ1 depends on the path (README, 'The gain K')."""
PAPER_KD = (2.0, 2.0, 2.0, 1.0)

_SECTIONS: dict[str, set[str]] = {
    "robot": {"description"},
    "start": {"X", "fixed"},
    "goal": {"X"},
    "controller": {"K", "KD", "joint_damping", "posture"},
    "simulation": {f.name for f in fields(SimulationOptions)},
    "limits": LIMIT_KEYS,
    "obstacles": OBSTACLE_KEYS,
    "planner": PLANNER_KEYS,
    "optimal_control": OPTIMAL_CONTROL_KEYS,
}
_ARRAY_SECTIONS = {"obstacles"}
"""Sections written as arrays of tables ([[obstacles]])."""
_SINGULAR_START = 1e-6
"""Smallest singular value of J below which a start is singular."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: angles in radians from here on."""

    start_X: np.ndarray
    start_fixed: dict[str, float]
    goal_X: np.ndarray
    K: np.ndarray
    KD: np.ndarray
    options: SimulationOptions = field(default_factory=SimulationOptions)
    source: str = "the paper's scenario (§5)"
    limits: Limits | None = None
    """None: no [limits] section, the nominal controller runs unconstrained."""
    world: World = field(default_factory=World)
    planner: Planner = field(default_factory=Planner)
    joint_damping: np.ndarray | None = None
    """Diagonal of D on the reduced velocities (controller.joint_damping); None: off."""
    posture_gain: np.ndarray | None = None
    """Diagonal of K_p on θ = q[robot.arm_indices] (controller.posture.gain); None: off."""
    posture_reference: np.ndarray | None = None
    """θ_ref: controller.posture.reference, the start configuration for joints not named."""
    posture_joints: tuple[int, ...] = ()
    """Where θ sits in q (Robot.arm_indices)."""
    optimal_control: OptimalControlOptions = field(default_factory=OptimalControlOptions)
    """The [optimal_control] section (wmm optimize, the MPC controller: wmm.optimal)."""

    def apf(self) -> APFController:
        """The scenario's APF law alone: attraction to the goal, PD plus gravity (eq. 17–19),
        with its null-space terms (wmm.control.apf); no obstacles, no limits."""
        return APFController.create(self.goal_X, self.K, self.KD, self.joint_damping,
                                    self.posture_gain, self.posture_reference,
                                    self.posture_joints)

    def controller(self, robot: Robot) -> Controller:
        """The controller this scenario asks for: the APF law, with obstacle repulsion when it
        has ``[[obstacles]]``, inside the limit QP when it has ``[limits]``
        (wmm.scenario.controller). Simulate it as is: ``simulate(robot, controller, q0)``."""
        from wmm.scenario.controller import scenario_controller

        return scenario_controller(robot, self)

    def start_configuration(self, robot: Robot) -> np.ndarray:
        """q0 from the start task position and the fixed joints."""
        return robot.inverse_task(self.start_X, self.start_fixed)


def _numbers(where: str, value: Any, size: int | None = None) -> np.ndarray:
    array = np.atleast_1d(float_array(where, value))
    if size is not None and array.shape[0] != size:
        raise InputError(f"{where} must have {size} numbers, got {shown(value)}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"{where} has NaN or infinite values: {shown(value)}")
    return array


def _task(where: str, value: Any) -> np.ndarray:
    X = _numbers(where, value, 4)
    if X.ndim != 1:
        raise InputError(f"{where} must be a list of 4 numbers")
    return np.append(X[:3], math.radians(X[3]))


def _gain(where: str, value: Any) -> np.ndarray:
    gain = _numbers(where, value, 4)
    if gain.ndim == 2 and gain.shape != (4, 4):
        raise InputError(f"{where} must be 4 numbers or a 4x4 matrix")
    return gain


def parse_scenario(raw: dict[str, Any], robot: Robot, origin: str = "scenario") -> Scenario:
    """Validate a scenario table against a robot; defaults are the paper's."""
    check_sections(raw, _SECTIONS, origin, _ARRAY_SECTIONS)
    start, goal = raw.get("start", {}), raw.get("goal", {})
    control, sim = raw.get("controller", {}), raw.get("simulation", {})
    fixed_raw = start.get("fixed", PAPER_START_FIXED if "X" not in start else {})
    if not isinstance(fixed_raw, dict):
        raise InputError(f"{origin}: start.fixed must be a table of joint = value")
    revolute = {name for name in robot.joint_names if robot.is_revolute(name)}
    fixed = {}
    for name, value in fixed_raw.items():
        if name not in robot.joint_names:
            raise InputError(f"{origin}: start.fixed names unknown joint {shown(name)}; "
                             f"joints are {robot.joint_names}")
        number = float(_numbers(f"{origin}: start.fixed.{name}", value, 1)[0])
        fixed[name] = math.radians(number) if name in revolute else number
    try:
        options = SimulationOptions(**sim)
    except TypeError as exc:
        raise InputError(f"{origin}: [simulation] {exc}") from None
    except InputError as exc:
        raise InputError(f"{origin}: {exc}") from None
    scenario = Scenario(
        start_X=_task(f"{origin}: start.X", start.get("X", PAPER_START)),
        start_fixed=fixed,
        goal_X=_task(f"{origin}: goal.X", goal.get("X", PAPER_GOAL)),
        K=_gain(f"{origin}: controller.K", control.get("K", PAPER_K)),
        KD=_gain(f"{origin}: controller.KD", control.get("KD", PAPER_KD)),
        options=options,
        source=origin,
        limits=parse_limits(raw["limits"], robot, origin) if "limits" in raw else None,
        world=parse_world(raw.get("obstacles", []), origin),
        planner=parse_planner(raw.get("planner", {}), origin),
        optimal_control=parse_optimal_control(raw.get("optimal_control", {}), origin),
    )
    scenario.apf()  # validates the gains
    _check_goal(robot, scenario.goal_X, origin)
    _check_start(robot, scenario, origin)
    scenario = _with_null_space_terms(scenario, control, robot, origin)
    if scenario.limits is not None:
        check_start(robot, scenario.limits, scenario.start_configuration(robot), origin)
    check_world(robot, scenario.world, scenario.start_configuration(robot), scenario.goal_X,
                origin)
    try:
        check_budget(robot, scenario.apf(), scenario.start_configuration(robot),
                     scenario.options)
    except InputError as exc:
        raise InputError(f"{origin}: {exc}") from None
    return scenario


def _with_null_space_terms(scenario: Scenario, control: dict[str, Any], robot: Robot,
                           origin: str) -> Scenario:
    """controller.joint_damping (one number or n − 1) and controller.posture (gain: one
    number or one per joint after the base; reference: joint = value, default the start)."""
    joints = robot.arm_joint_names
    damping = None
    if "joint_damping" in control:
        where = f"{origin}: controller.joint_damping"
        damping = _numbers(where, control["joint_damping"])
        damping = _per_entry(where, damping, robot.n_reduced)
    gain = reference = None
    if "posture" in control:
        posture = control["posture"]
        if not isinstance(posture, dict) or set(posture) - {"gain", "reference"} or (
                "gain" not in posture):
            raise InputError(f"{origin}: controller.posture must be a table with gain and "
                             "optionally reference = {joint = value}")
        where = f"{origin}: controller.posture.gain"
        gain = _per_entry(where, _numbers(where, posture["gain"]), len(joints))
        reference = scenario.start_configuration(robot)[list(robot.arm_indices)]
        named = posture.get("reference", {})
        if not isinstance(named, dict) or set(named) - set(joints):
            raise InputError(f"{origin}: controller.posture.reference must name joints of "
                             f"{joints}")
        for name, value in named.items():
            number = float(_numbers(f"{origin}: controller.posture.reference.{name}", value, 1)[0])
            reference[joints.index(name)] = (math.radians(number) if robot.is_revolute(name)
                                             else number)
    scenario = replace(scenario, joint_damping=damping, posture_gain=gain,
                       posture_reference=reference, posture_joints=robot.arm_indices)
    scenario.apf()  # validates the null-space terms
    return scenario


def _per_entry(where: str, values: np.ndarray, size: int) -> np.ndarray:
    """One number for all, or one per entry."""
    if values.ndim != 1 or len(values) not in (1, size):
        raise InputError(f"{where} must be one number or {size} numbers")
    return np.broadcast_to(values, (size,)).copy()


def _check_goal(robot: Robot, goal: np.ndarray, origin: str) -> None:
    """The goal must be reachable: for the paper's robot, z_A ∈ [l1 − l2, l1 + l2]."""
    try:
        robot.inverse_task(goal, {})
    except InputError as exc:
        raise InputError(f"{origin}: goal.X is outside the workspace: {exc}") from None


def _check_start(robot: Robot, scenario: Scenario, origin: str) -> None:
    try:
        q0 = scenario.start_configuration(robot)
    except InputError as exc:
        raise InputError(f"{origin}: start: {exc}") from None
    sigma_min = float(np.linalg.svd(robot.task_jacobian(q0), compute_uv=False)[-1])
    if sigma_min < _SINGULAR_START:
        raise InputError(f"{origin}: the start is singular (J(q0) has smallest singular value "
                         f"{sigma_min:.2g}; q0 = {np.round(q0, 6).tolist()})")


def bundled_scenarios() -> dict[str, Path]:
    """The scenarios shipped with wmm (``robots/scenarios/*.toml``), by name."""
    return {p.stem: p for p in sorted((robots_dir() / "scenarios").glob("*.toml"))}


def scenario_path(name_or_path: str | Path) -> Path:
    """A scenario file's path, or a bundled scenario's name (``tiago_reach``)."""
    path = given_path(name_or_path, "scenario file")
    if path.suffix == ".toml" or path.exists():
        return path
    bundled = bundled_scenarios()
    if str(name_or_path) not in bundled:
        raise InputError(f"unknown scenario '{name_or_path}'; bundled: {sorted(bundled)} "
                         "(or a .toml path)")
    return bundled[str(name_or_path)]


def scenario_robot(path: str | Path) -> str | None:
    """The robot a scenario file names in ``[robot] description`` (a bundled name or a
    description TOML, relative to the scenario file), if any."""
    path = Path(path)
    raw = read_toml(path, "scenario file")
    check_sections(raw, _SECTIONS, str(path), _ARRAY_SECTIONS)
    name = raw.get("robot", {}).get("description")
    if name is None:
        return None
    if not isinstance(name, str) or not name:
        raise InputError(f"{path}: robot.description must be a robot name or a .toml path")
    return str(path.parent / name) if name.endswith(".toml") else name


def load_scenario(path: str | Path | None, robot: Robot) -> Scenario:
    """Read a scenario file, or a bundled one by name (None: the paper's scenario)."""
    if path is None:
        return parse_scenario({}, robot, "the paper's scenario (§5)")
    path = scenario_path(path)
    return parse_scenario(read_toml(path, "scenario file"), robot, str(path))
