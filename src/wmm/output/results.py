"""Writing a run to disk: results.npz, results.csv and summary.json, each atomically.

Array names (the contract of results.npz; CSV columns expand them, e.g. q_theta1):
t, q, v, X, tau, V, detJ, residual, wheel_speed, plus any recorder's (lam, clearance, ...) and,
for a robot with a support polygon, the ground contact's (wmm.dynamics.contact.CONTACT_ARRAYS:
normal_load, wheel_force, friction_use, tip_margin, zmp, force_angle; summarized by
wmm.output.contact).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, Any

import numpy as np

from wmm.dynamics.contact import CONTACT_ARRAYS
from wmm.files.atomic import write_atomic, write_text_atomic
from wmm.model.robot import Robot
from wmm.simulation.simulate import SimulationResult
from wmm.simulation.singularity import singularity_passages
from wmm.world.outcome import outcome, stagnation_time

TASK_NAMES = ("x_A", "y_A", "z_A", "phi")
CORE_ARRAYS = ("t", "q", "v", "X", "tau", "V", "detJ", "residual", "wheel_speed")
"""The arrays every run has; the rest come from recorders (summarized by max |·|)."""


def tyre_labels(robot: Robot) -> list[str]:
    """The tyres' names in columns: r, l for a differential drive, else the wheel links."""
    if robot.support is None:
        return []
    if robot.base_kind == "differential":
        return ["r", "l"]
    return [name.replace(" ", "_") for name in robot.support.names[:robot.support.tyres]]


def column_names(robot: Robot, arrays: dict[str, np.ndarray]) -> list[str]:
    """CSV headers: one column per scalar, named after the array and its component."""
    components = {
        "q": robot.joint_names,
        "v": [*robot.base_velocity_names, *robot.arm_joint_names],
        "X": list(TASK_NAMES),
        "tau": [*robot.wheel_names, *robot.arm_joint_names],
        "wheel_speed": list(robot.wheel_names),
        "normal_load": [name.replace(" ", "_") for name in robot.support.names]
        if robot.support is not None else [],
        "wheel_force": [f"{tyre}_{part}" for tyre in tyre_labels(robot)
                        for part in ("forward", "lateral")],
        "friction_use": tyre_labels(robot),
        "zmp": ["x", "y"],
    }
    names = []
    for key, values in arrays.items():
        if values.ndim == 1:
            names.append(key)
        else:
            labels = components.get(key, [str(i) for i in range(values.shape[1])])
            names.extend(f"{key}_{label}" for label in labels)
    return names


def time_to_goal(t: np.ndarray, X: np.ndarray, goal: np.ndarray, tolerance: float) -> float | None:
    """The first time after which the end effector stays within ``tolerance`` of the goal."""
    outside = np.flatnonzero(np.linalg.norm(X[:, :3] - goal[:3], axis=1) >= tolerance)
    if len(outside) == 0:
        return float(t[0])
    if outside[-1] == len(t) - 1:
        return None
    return float(t[outside[-1] + 1])


def summarize(robot: Robot, result: SimulationResult, goal: np.ndarray) -> dict[str, Any]:
    """The summary.json content."""
    a, options, extremes = result.arrays, result.options, result.extremes or result.arrays
    error = goal - a["X"][-1]
    clearance = float(extremes["clearance"].min()) if "clearance" in extremes else None
    passages = singularity_passages(a["t"], a["detJ"], a["q"], options.singularity_threshold)
    tau_names = column_names(robot, {"tau": a["tau"]})
    return {
        "status": result.status,
        "goal_X": [float(x) for x in goal],
        "message": result.message,
        "t_end": float(a["t"][-1]),
        "final_task_error": dict(zip(TASK_NAMES, map(float, error), strict=True)),
        "final_position_error_m": float(np.linalg.norm(error[:3])),
        "final_q": dict(zip(robot.joint_names, map(float, a["q"][-1]), strict=True)),
        "goal_tolerance_m": options.goal_tolerance,
        "time_to_goal_s": time_to_goal(a["t"], a["X"], goal, options.goal_tolerance),
        "max_abs_tau": dict(zip(tau_names, map(float, np.abs(extremes["tau"]).max(axis=0)),
                                strict=True)),
        "max_abs": {name: float(np.abs(values).max(initial=0.0))
                    for name, values in extremes.items()
                    if name not in CORE_ARRAYS + CONTACT_ARRAYS},
        "extremes_over": f"every integrator step ({result.steps}) and every sample",
        "max_lyapunov_increase": float(np.diff(a["V"]).max(initial=0.0)),
        "max_constraint_residual": float(extremes["residual"].max()),
        "singularity_threshold": options.singularity_threshold,
        "singularity_passages": [vars(p) for p in passages],
        "rhs_evaluations": result.rhs_evaluations,
        "wall_time_s": result.wall_time,
        "cpu_time_s": result.cpu_time,
        "simulation_path": result.path,
        "outcome": outcome(result.status, a, goal, options.goal_tolerance,
                           time_to_goal(a["t"], a["X"], goal, options.goal_tolerance) is not None,
                           clearance),
        "stagnation_time_s": stagnation_time(a, goal, options.goal_tolerance),
        "min_clearance_m": clearance,
    }


def write_results(out: str | Path, robot: Robot, result: SimulationResult,
                  goal: np.ndarray, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Write results.npz, results.csv and summary.json into ``out``; return the summary.

    ``extra`` entries (e.g. the limit statistics of wmm.control.limits) are added to the summary.
    """
    out = Path(out)
    arrays = result.arrays

    def npz(f: IO[bytes]) -> None:
        np.savez(f, allow_pickle=False, **arrays)

    def csv(f: IO[bytes]) -> None:  # streamed: a long run's text is never held in memory
        table = np.column_stack([values.reshape(len(arrays["t"]), -1)
                                 for values in arrays.values()])
        np.savetxt(f, table, delimiter=",", header=",".join(column_names(robot, arrays)),
                   comments="", fmt="%.10g", encoding="utf-8")

    write_atomic(out / "results.npz", npz)
    write_atomic(out / "results.csv", csv)
    summary = {**summarize(robot, result, goal), **(extra or {})}
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def write_no_path(out: str | Path, goal: np.ndarray, message: str) -> dict[str, Any]:
    """summary.json of a planned run that never started: no path was found (outcome
    ``no_path``); no arrays are written."""
    summary = no_path_summary(goal, message)
    write_text_atomic(Path(out) / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def no_path_summary(goal: np.ndarray, message: str) -> dict[str, Any]:
    """The summary of a planned run that never started (outcome ``no_path``)."""
    return {"status": "no_path", "outcome": "no_path", "message": message,
            "goal_X": [float(x) for x in goal]}
