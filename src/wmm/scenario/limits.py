"""The ``[limits]`` scenario section: defaults, parsing, and the start check.

Keys (scenario units: N m, m/s, degrees): ``torque`` (the wheel inputs, then the arm),
``V_max``, ``W_max`` (eq. 4; an omnidirectional base's |v_x| and |ω|, with ``Vy_max`` its
|v_y|), ``joint_rate`` and ``position`` (per joint), ``alpha_speed``, ``alpha_position``
(CBF gains), ``slack_penalty`` and ``distance_margin``; the ground contact's ``friction`` (μ of
the tyres, also used by every run's friction use), ``hold_friction`` and ``hold_zmp`` (add the
friction-pyramid and ZMP rows, wmm.control.friction_barrier, zmp_barrier) and ``zmp_margin``
(m), ``hold_com`` and ``com_margin`` (m; the centre of mass over the support polygon,
wmm.control.com_barrier). Missing keys take PAPER_LIMITS for the paper's robot, and the
URDF's own limits for any other robot (:func:`urdf_limits`); the result is a
:class:`wmm.control.limits.Limits` in SI units, held by the QP of wmm.control.limits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from wmm.control.friction_barrier import FrictionBarrier
from wmm.control.limits import Limits
from wmm.dynamics.contact import DEFAULT_FRICTION
from wmm.errors import InputError, shown
from wmm.model.robot import Robot

PAPER_JOINTS = ("theta1", "theta2")
"""The paper robot's driven joints: a robot with exactly these takes PAPER_LIMITS as defaults."""
PAPER_LIMITS: dict[str, Any] = {
    "torque": [2.0, 2.0, 3.0, 105.0],
    "V_max": 0.25,
    "W_max": 15.0,
    "joint_rate": {"theta1": 20.0, "theta2": 20.0},
    "position": {"theta2": [10.0, 90.0]},
    "alpha_speed": 2.0,
    "alpha_position": [1.0, 1.0],
    "slack_penalty": 1000.0,
    "distance_margin": 0.05,
    "friction": DEFAULT_FRICTION,
    "hold_friction": False,
    "hold_zmp": False,
    "zmp_margin": 0.02,
    "hold_com": False,
    "com_margin": 0.02,
}
"""Defaults of a [limits] section (scenario units: N m, m/s, degrees): see docs/limits.md.
For robots other than the paper's, torque, V_max, W_max, joint_rate and position default to the
URDF's limits instead (urdf_limits)."""
LIMIT_KEYS = {*PAPER_LIMITS, "Vy_max"}
"""Vy_max: |v_y| of an omnidirectional base (m/s)."""


@dataclass(frozen=True)
class URDFLimits:
    """What a robot's URDF gives, SI units; None or a missing entry: not given.

    A value counts if it is finite and positive (URDF and ros_control read effort or velocity 0
    as "no limit"); a range if both ends are finite (continuous joints built as revolute have
    ±inf, wmm.model.description). The planar joints x, y, φ are not driven and not read.
    """

    wheel_torque: tuple[float | None, ...]
    """Per wheel input (τ_r, τ_l; one per wheel of an omnidirectional base): the wheel joint's
    effort limit; a skid-steer side's is twice the smaller of its two wheels' (split equally)."""
    wheel_speed: float | None
    """ψ̇_max: the smallest of the wheel joints' velocity limits."""
    joint_torque: dict[str, float]
    joint_rate: dict[str, float]
    position: dict[str, tuple[float, float]]

    def base_speeds(self, robot: Robot) -> tuple[float, ...] | None:
        """The bound of each base velocity (v1, v2; v_x, v_y, ω) that the wheels allow while the
        other base velocities are zero: ψ̇_max / max_i |H_ik| for the wheel speeds ψ̇ = H v_base
        (Hᵀ the wheel block of Sᵀ B). A differential drive's are (r ψ̇_max, r ψ̇_max / b); all at
        once can spin a wheel faster (docs/limits.md)."""
        if self.wheel_speed is None:
            return None
        H = robot.axle.reduced_wheel_matrix().T
        return tuple(self.wheel_speed / float(column) for column in np.abs(H).max(axis=0))


def _given(value: float) -> float | None:
    return float(value) if math.isfinite(value) and value > 0 else None


def _wheel_joint_limit(robot: Robot, frame: str) -> tuple[float | None, float | None]:
    """(effort, velocity) of the URDF joint whose child link is the wheel frame (locked wheels
    are no longer in the model, so the URDF itself is read)."""
    if robot.urdf_path is None:
        return None, None
    from wmm.model.description import parse_xml

    found = parse_xml(robot.urdf_path).xpath("/robot/joint[child/@link=$link]/limit",
                                            link=frame)
    if not found:
        return None, None
    limit = found[0]
    return _given(float(limit.get("effort", "0"))), _given(float(limit.get("velocity", "0")))


def _input_limit(robot: Robot, links: Sequence[str]) -> tuple[float | None, list[float | None]]:
    """The torque bound of one wheel input driving ``links`` (split equally: the number of
    wheels times the smallest effort), and the wheels' velocity limits."""
    found = [_wheel_joint_limit(robot, link) for link in links]
    efforts = [effort for effort, _ in found]
    torque = None if None in efforts else len(links) * min(e for e in efforts if e is not None)
    return torque, [velocity for _, velocity in found]


def urdf_limits(robot: Robot) -> URDFLimits:
    """The effort, velocity and position limits of the driven joints (Robot.arm_joint_names,
    from the model) and of the wheel joints (from the URDF file)."""
    model = robot.model
    inputs = [_input_limit(robot, links) for links in robot.base.input_wheel_links]
    speeds = [s for _, velocities in inputs for s in velocities]
    torque, rate, position = {}, {}, {}
    for name, i in zip(robot.arm_joint_names, robot.arm_indices, strict=True):
        effort, velocity = _given(model.effortLimit[i]), _given(model.velocityLimit[i])
        if effort is not None:
            torque[name] = effort
        if velocity is not None:
            rate[name] = velocity
        lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
        if math.isfinite(lo) and math.isfinite(hi) and lo < hi:
            position[name] = (lo, hi)
    wheel_speed = None if None in speeds else min(s for s in speeds if s is not None)
    return URDFLimits(tuple(t for t, _ in inputs), wheel_speed, torque, rate, position)


def _positive(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise InputError(f"{where} must be a positive number (inf: no limit), got {shown(value)}")
    return float(value)


def _joint_table(where: str, value: Any, names: Sequence[str]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise InputError(f"{where} must be a table of joint = value")
    unknown = sorted(set(value) - set(names))
    if unknown:
        raise InputError(f"{where} names unknown joint {shown(unknown[0])}; allowed: "
                         f"{list(names)}")
    return value


def _rates(where: str, value: Any, robot: Robot) -> dict[str, float]:
    """joint_rate in scenario units (deg/s, m/s) → SI."""
    out = {}
    for name, rate in _joint_table(where, value, robot.arm_joint_names).items():
        rate = _positive(f"{where}.{name}", rate)
        out[name] = math.radians(rate) if robot.is_revolute(name) else rate
    return out


def _ranges(where: str, value: Any, robot: Robot) -> dict[str, tuple[float, float] | None]:
    """position in scenario units (degrees, m) → SI; [-inf, inf] (None): no range."""
    out: dict[str, tuple[float, float] | None] = {}
    for name, pair in _joint_table(where, value, robot.joint_names).items():
        numbers = isinstance(pair, list) and len(pair) == 2 and all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in pair)
        if numbers and pair[0] == -math.inf and pair[1] == math.inf:
            out[name] = None
            continue
        if not numbers or not all(math.isfinite(x) for x in pair) or not pair[0] < pair[1]:
            raise InputError(f"{where}.{name} must be [lower, upper] with lower < upper "
                             f"(finite, or [-inf, inf]: none), got {shown(pair)}")
        lo, hi = (math.radians(x) if robot.is_revolute(name) else float(x) for x in pair)
        out[name] = (lo, hi)
    return out


def base_speed_keys(robot: Robot) -> tuple[str, ...]:
    """The [limits] keys of the base velocities, in the order of v: V_max, W_max (v1, v2, eq. 4);
    V_max, Vy_max, W_max (v_x, v_y, ω) for an omnidirectional base. W_max in deg/s."""
    return ("V_max", "Vy_max", "W_max") if robot.base_columns == 3 else ("V_max", "W_max")


def _robot_defaults(raw: Mapping[str, Any], robot: Robot, origin: str
                    ) -> tuple[np.ndarray, tuple[float, ...], dict[str, float],
                               dict[str, tuple[float, float] | None]]:
    """Torque, the base speeds (base_speed_keys), rates and ranges (SI) for the keys missing
    from ``raw``: the paper's robot takes PAPER_LIMITS, any other robot its URDF's limits."""
    if tuple(robot.arm_joint_names) == PAPER_JOINTS:
        table = PAPER_LIMITS
        torque = np.array(table["torque"], dtype=float)
        speeds = (float(table["V_max"]), math.radians(table["W_max"]))
        return (torque, speeds, _rates(f"{origin}: limits.joint_rate", table["joint_rate"], robot),
                _ranges(f"{origin}: limits.position", table["position"], robot))
    urdf = urdf_limits(robot)
    wheels = urdf.wheel_torque
    if "torque" not in raw and None in wheels:
        raise InputError(f"{origin}: limits.torque is required: the URDF gives no effort limit "
                         f"for the wheel joint(s) of "
                         f"{[list(links) for links in robot.base.input_wheel_links]}")
    base = urdf.base_speeds(robot)
    keys = base_speed_keys(robot)
    missing = [key for key in keys if key not in raw]
    if missing and base is None:
        raise InputError(f"{origin}: limits.{missing[0]} is required: the URDF gives no "
                         "velocity limit for the wheel joints")
    torque = np.array([*(math.inf if w is None else w for w in wheels),
                       *(urdf.joint_torque.get(name, math.inf)
                         for name in robot.arm_joint_names)])
    return torque, base or (math.inf,) * len(keys), urdf.joint_rate, {**urdf.position}


def parse_limits(raw: Mapping[str, Any], robot: Robot, origin: str = "scenario") -> Limits:
    """A [limits] table in SI units, angles given in degrees. Missing keys, and the joints a
    joint_rate or position table does not name, take the robot's defaults (_robot_defaults)."""
    unknown = sorted(set(raw) - LIMIT_KEYS)
    if unknown:
        raise InputError(f"{origin}: unknown key limits.{unknown[0]}; known: {sorted(LIMIT_KEYS)}")
    keys = base_speed_keys(robot)
    if "Vy_max" in raw and "Vy_max" not in keys:
        raise InputError(f"{origin}: limits.Vy_max (the lateral speed) is for omnidirectional "
                         f"bases; this robot's base is {robot.base_kind}")
    table = {**PAPER_LIMITS, **raw}
    names, n, arm = robot.joint_names, robot.n_reduced, robot.arm_joint_names
    torque, speeds, rates, ranges = _robot_defaults(raw, robot, origin)
    if "torque" in raw:
        given, size = raw["torque"], robot.n_inputs
        if not isinstance(given, list) or len(given) != size:
            wheels = ", ".join(f"τ_{name}" for name in robot.wheel_names)
            raise InputError(f"{origin}: limits.torque must be a list of {size} numbers "
                             f"({wheels}, arm)")
        torque = np.array([_positive(f"{origin}: limits.torque[{i}]", t)
                           for i, t in enumerate(given)])
    speed = np.full(n, np.inf)
    speed[:len(keys)] = speeds
    for k, key in enumerate(keys):
        if key in raw:
            value = _positive(f"{origin}: limits.{key}", raw[key])
            speed[k] = math.radians(value) if key == "W_max" else value
    rates = {**rates, **_rates(f"{origin}: limits.joint_rate", raw.get("joint_rate", {}), robot)}
    for name, rate in rates.items():
        speed[robot.base_columns + arm.index(name)] = rate
    ranges = {**ranges, **_ranges(f"{origin}: limits.position", raw.get("position", {}), robot)}
    position = {names.index(name): pair for name, pair in ranges.items() if pair is not None}
    alpha = table["alpha_position"]
    if not isinstance(alpha, list) or len(alpha) != 2:
        raise InputError(f"{origin}: limits.alpha_position must be [α1, α2], got {shown(alpha)}")
    for key in ("hold_friction", "hold_zmp", "hold_com"):
        if not isinstance(table[key], bool):
            raise InputError(f"{origin}: limits.{key} must be true or false, got "
                             f"{shown(table[key])}")
    for key in ("zmp_margin", "com_margin"):
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not (
                0 <= value < math.inf):
            raise InputError(f"{origin}: limits.{key} must be a number ≥ 0 (m), got "
                             f"{shown(value)}")
    if (table["hold_friction"] or table["hold_zmp"] or table["hold_com"]) and (
            robot.support is None):
        raise InputError(f"{origin}: limits.hold_friction / hold_zmp / hold_com need the "
                         "robot's support polygon: give [base] casters in its description")
    if table["hold_friction"]:
        try:
            FrictionBarrier.of(robot, DEFAULT_FRICTION)
        except InputError as error:
            raise InputError(f"{origin}: {error}") from None
    return Limits(torque, speed, position,
                  _positive(f"{origin}: limits.alpha_speed", table["alpha_speed"]),
                  (_positive(f"{origin}: limits.alpha_position[0]", alpha[0]),
                   _positive(f"{origin}: limits.alpha_position[1]", alpha[1])),
                  _positive(f"{origin}: limits.slack_penalty", table["slack_penalty"]),
                  _positive(f"{origin}: limits.distance_margin", table["distance_margin"]),
                  _positive(f"{origin}: limits.friction", table["friction"]),
                  table["hold_friction"], table["hold_zmp"], float(table["zmp_margin"]),
                  table["hold_com"], float(table["com_margin"]))


def check_start(robot: Robot, limits: Limits, q0: np.ndarray, origin: str = "scenario") -> None:
    """The start must lie strictly inside every joint range (h > 0: the barrier holds)."""
    for j, (lo, hi) in limits.position.items():
        if not lo < q0[j] < hi:
            name = robot.joint_names[j]
            scale, unit = (math.degrees(1.0), "°") if robot.is_revolute(name) else (1.0, " m")
            raise InputError(f"{origin}: the start has {name} = {scale * q0[j]:.6g}{unit}, "
                             f"outside limits.position [{scale * lo:.6g}, {scale * hi:.6g}]")
