"""A scenario, run end to end: its controller, the simulation and every output file.

The controller is the one the scenario asks for (Scenario.controller: the APF law, obstacle
repulsion, the limit QP, or a plan and its tracking; wmm.scenario.controller). Every run records
the constraint forces ``lam`` (wmm.dynamics.kkt), for a robot with a support polygon the ground
contact at every sample (wmm.dynamics.contact, μ from ``[limits] friction``), and writes
results.npz, results.csv, summary.json, the figures, and replay.html (wmm.viewer) into one
folder: the files of output_files(), each atomically (a failed write raises
wmm.errors.OutputError naming the file).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wmm.control.controller import controller_report
from wmm.control.limits import violations
from wmm.dynamics.contact import DEFAULT_FRICTION, contact_history
from wmm.errors import InputError, OutputError
from wmm.files.paths import check_output_folder
from wmm.model.robot import Robot
from wmm.output.contact import contact_summary
from wmm.output.plots import FIGURES, write_plots
from wmm.output.results import write_no_path, write_results
from wmm.planning.roadmap import NoPath
from wmm.scenario.controller import planned_path
from wmm.scenario.limits import parse_limits
from wmm.scenario.scenario import Scenario
from wmm.simulation.simulate import SimulationResult, simulate

RESULT_FILES = ("results.npz", "results.csv", "summary.json",
                *(f"{name}.png" for name in FIGURES))
"""The files every run writes into its folder (wmm.output.results, wmm.output.plots), in the
order written; then REPLAY_FILE (wmm.viewer.replay) unless asked not to."""
REPLAY_FILE = "replay.html"


def output_files(replay: bool = True) -> tuple[str, ...]:
    """The names a run writes into its folder (checked before the run, wmm.files.paths)."""
    return (*RESULT_FILES, REPLAY_FILE) if replay else RESULT_FILES


EXCESS_TOLERANCE = 1e-6
"""Excess over a limit (N m, N, m/s, rad/s, m, rad) below which it counts as held."""


def limit_excess(robot: Robot, scenario: Scenario, arrays: dict[str, np.ndarray]
                 ) -> dict[str, Any]:
    """``limits_exceeded`` for summary.json: every torque, speed or joint range of the robot's
    limits (the scenario's [limits], else the defaults: wmm.scenario.limits) that the run went
    beyond at any integrator step (``arrays``: the run's extremes), with the worst excess —
    whichever controller ran, so a command no motor gives is never reported silently. None
    when the robot's URDF states no limits."""
    try:
        limits = scenario.limits if scenario.limits is not None else parse_limits({}, robot)
    except InputError:
        return {"limits_exceeded": None}
    excess = violations(robot, limits, arrays)
    return {"limits_exceeded": {name: value for name, value in excess.items()
                                if value > EXCESS_TOLERANCE and name != "distance_margin"}}


def friction_coefficient(scenario: Scenario) -> float:
    """μ of the tyres: the scenario's ``[limits] friction``, else DEFAULT_FRICTION."""
    return scenario.limits.friction if scenario.limits is not None else DEFAULT_FRICTION


def record_contact(robot: Robot, scenario: Scenario, result: SimulationResult) -> None:
    """Add the ground contact's arrays at every sample to ``result.arrays`` (a robot with a
    support polygon; wmm.dynamics.contact): before the summary, whose outcome reads them."""
    if robot.support is not None:
        result.arrays.update(contact_history(robot, result.arrays,
                                             friction_coefficient(scenario)))


def summary_extras(robot: Robot, scenario: Scenario, report: dict[str, Any],
                   result: SimulationResult) -> dict[str, Any]:
    """What summary.json adds to wmm.output.results.summarize: ``report`` (the controller's:
    limit QP statistics, plan; or the optimal-control solver's), the limits exceeded over every
    step (:func:`limit_excess`) and the ground contact over every sample (wmm.output.contact,
    after :func:`record_contact`)."""
    names = robot.support.names if robot.support is not None else ()
    return {**report, **limit_excess(robot, scenario, result.extremes),
            **contact_summary(result.arrays, friction_coefficient(scenario), names)}


@dataclass
class Run:
    """A finished run: the simulation result and its summary.json content."""

    result: SimulationResult | None
    """None when the run never started (a planned run with no path: summary outcome no_path)."""
    summary: dict[str, Any]
    replay: Path | None


def run_scenario(robot: Robot, scenario: Scenario, out: str | Path, replay: bool = True,
                 progress: Callable[[float, float], None] | None = None,
                 on_sample: Callable[[float, np.ndarray], None] | None = None,
                 announce: Callable[[str], None] | None = None,
                 stop: Callable[[], str | None] | None = None,
                 on_plan: Callable[[np.ndarray], None] | None = None) -> Run:
    """Simulate ``scenario`` and write every output into ``out`` (atomically, file by file).

    ``out`` is checked first (wmm.files.paths.check_output_folder); ``stop`` ends the run early
    (wmm.simulation.simulate), the files are written all the same; ``announce(message)`` is
    told when the simulation ends and the files are being written; ``on_plan(q_k)`` is given
    a planned run's path before it starts (the live view draws it).
    """
    out = check_output_folder(out, output_files(replay))
    try:
        controller = scenario.controller(robot)
    except NoPath as exc:
        return Run(None, write_no_path(out, scenario.goal_X, str(exc)), None)
    plan = planned_path(controller)
    if plan is not None and on_plan is not None:
        on_plan(plan)
    result = simulate(robot, controller, scenario.start_configuration(robot),
                      options=scenario.options, progress=progress, on_sample=on_sample,
                      stop=stop)
    report = controller_report(controller, robot, result.arrays, result.extremes)
    return _write_outputs(out, robot, scenario, result, report, replay, plan, announce)


def _write_outputs(out: Path, robot: Robot, scenario: Scenario, result: SimulationResult,
                   extra: dict[str, Any], replay: bool, path_shown: np.ndarray | None,
                   announce: Callable[[str], None] | None) -> Run:
    """Write every file of output_files(replay) for a finished run (summary.json with
    ``extra``, limits_exceeded and the contact; replay.html showing ``path_shown``, if any)."""
    if announce is not None:
        announce("writing results, plots"
                 f"{' and replay.html' if replay else ''} to {out}/ ...")
    record_contact(robot, scenario, result)
    try:
        summary = write_results(out, robot, result, scenario.goal_X,
                                summary_extras(robot, scenario, extra, result))
        write_plots(out, robot, result.arrays, scenario.goal_X,
                    scenario.options.singularity_threshold)
        path = None
        if replay:
            from wmm.viewer import Trajectory, write_replay
            from wmm.viewer.contact import contact_shapes
            from wmm.viewer.obstacles import obstacle_shapes

            a = result.arrays
            path = write_replay(out, robot, Trajectory(a["t"], a["q"], scenario.goal_X,
                                                       path_shown),
                                [*obstacle_shapes(scenario.world, a["t"]),
                                 *contact_shapes(robot, a)])
    except OutputError as exc:
        names = output_files(replay)
        failed = Path(exc.path).name
        done = names[:names.index(failed)] if failed in names else ()
        raise OutputError(f"{exc}; written before it: {', '.join(done) or 'none'}, the other "
                          "files are untouched", exc.path) from None
    return Run(result, summary, path)


def optimize_scenario(robot: Robot, scenario: Scenario, out: str | Path,
                      horizon: float | None = None, replay: bool = True,
                      progress: Callable[[float, float], None] | None = None,
                      announce: Callable[[str], None] | None = None) -> Run:
    """Solve the scenario's reach by optimal control (wmm.optimal.open_loop.optimize: the
    [optimal_control] section, ``horizon`` replacing its T) and write the same files as
    run_scenario for its replay with the solver's gains, the solver's report and both replays'
    errors in summary.json (``optimal_control``, ``open_loop_replay``, ``feedback_replay``);
    replay.html draws the optimized path as the planned one."""
    from wmm.optimal.open_loop import optimize

    out = check_output_folder(out, output_files(replay))
    optimized = optimize(robot, scenario, horizon, progress)
    return _write_outputs(out, robot, scenario, optimized.result, optimized.report, replay,
                          optimized.solution.xs[:, :robot.nq], announce)


def warm_caches() -> None:
    """Compile and cache the numba kernels once (the compiled closed loop, its DOP853, the
    limit QP's active-set solver, the obstacle distances and force, the planner's validity
    check and the planned stack) with four short paper runs, so that the first ``wmm simulate``
    loads them (~0.2 s) instead of compiling (8–14 s; the obstacle force ~9 s more, the
    planned stack as much). The Makefile's install step calls it."""
    from wmm.model.robot import load_paper_robot
    from wmm.scenario.scenario import parse_scenario

    robot = load_paper_robot()
    short: dict[str, Any] = {"simulation": {"t_final": 0.2}}
    ball = {"obstacles": [{"shape": "sphere", "size": 0.3, "position": [1.0, 1.0, 2.0]}]}
    for raw in (short, {**short, "limits": {}}, {**short, **ball},
                {**short, **ball, "planner": {"method": "plan"}}):
        scenario = parse_scenario(raw, robot, "cache warm-up")
        simulate(robot, scenario.controller(robot), scenario.start_configuration(robot),
                 options=scenario.options)
