"""A scenario, run end to end: the controller stack, the simulation and every output file.

The controller stack a scenario asks for, innermost first:

1. the APF law, PD plus gravity (wmm.control.apf, eq. 17–19);
2. with ``[[obstacles]]``: FIRAS repulsion on the control bodies, optionally a vortex field
   (wmm.control.obstacle_apf), recording ``clearance``;
3. with ``[limits]``: the QP that keeps τ within torque, speed, joint-range and (with
   obstacles) distance barriers (wmm.control.limits, wmm.control.distance_barrier).

Every run records the lateral tyre force ``lam`` (wmm.dynamics.kkt) and writes results.npz,
results.csv, summary.json, the figures, and replay.html (wmm.viewer) into one folder: the files
of output_files(), each atomically (a failed write raises wmm.errors.OutputError naming the file).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wmm.control.controller import Controller, Recorder
from wmm.dynamics.kkt import lateral_force
from wmm.errors import OutputError
from wmm.files.paths import check_output_folder
from wmm.model.robot import Robot
from wmm.output.plots import write_lateral_force, write_plots
from wmm.output.results import write_results
from wmm.scenario.scenario import Scenario
from wmm.simulation.simulate import SimulationResult, simulate

RESULT_FILES = ("results.npz", "results.csv", "summary.json", "wheel_torques.png",
                "link_torques.png", "task.png", "lyapunov.png", "top_view.png",
                "lateral_force.png")
"""The files every run writes into its folder (wmm.output.results, wmm.output.plots), in the
order written; then REPLAY_FILE (wmm.viewer.replay) unless asked not to."""
REPLAY_FILE = "replay.html"


def output_files(replay: bool = True) -> tuple[str, ...]:
    """The names a run writes into its folder (checked before the run, wmm.files.paths)."""
    return (*RESULT_FILES, REPLAY_FILE) if replay else RESULT_FILES


@dataclass
class ControllerStack:
    """The controller to simulate, what it records, and the QP layer if any."""

    controller: Controller
    recorders: dict[str, Recorder] = field(default_factory=dict)
    limited: Any = None
    """The wmm.control.limits.LimitedController, when the scenario has [limits]."""

    def report(self, robot: Robot, arrays: dict[str, np.ndarray]) -> dict[str, Any] | None:
        """The limit statistics for summary.json (None without [limits])."""
        return None if self.limited is None else self.limited.report(robot, arrays)


def controller_stack(robot: Robot, scenario: Scenario) -> ControllerStack:
    """Build the scenario's controller, wrapping the APF law as its sections ask."""
    stack = ControllerStack(scenario.controller(), {"lam": lateral_force})
    barriers = []
    if scenario.world.obstacles:
        from wmm.control.obstacle_apf import ObstacleAPFController

        avoiding = ObstacleAPFController.create(robot, scenario.world, scenario.planner,
                                                scenario.controller())
        stack.controller = avoiding
        stack.recorders.update(avoiding.recorders())
        if scenario.limits is not None:
            from wmm.control.distance_barrier import distance_barrier

            barriers.append(distance_barrier(avoiding.distances, scenario.limits))
    if scenario.limits is not None:
        from wmm.control.limits import LimitedController

        stack.limited = LimitedController(stack.controller, robot, scenario.limits, barriers)
        stack.controller = stack.limited
        stack.recorders.update(stack.limited.recorders())
    return stack


@dataclass
class Run:
    """A finished run: the simulation result and its summary.json content."""

    result: SimulationResult
    summary: dict[str, Any]
    replay: Path | None


def run_scenario(robot: Robot, scenario: Scenario, out: str | Path, replay: bool = True,
                 progress: Callable[[float, float], None] | None = None,
                 on_sample: Callable[[float, np.ndarray], None] | None = None,
                 stop: Callable[[], str | None] | None = None) -> Run:
    """Simulate ``scenario`` and write every output into ``out`` (atomically, file by file).

    ``out`` is checked first (wmm.files.paths.check_output_folder); ``stop`` ends the run early
    (wmm.simulation.simulate), the files are written all the same.
    """
    out = check_output_folder(out, output_files(replay))
    stack = controller_stack(robot, scenario)
    result = simulate(robot, stack.controller, scenario.start_configuration(robot),
                      options=scenario.options, progress=progress, on_sample=on_sample,
                      recorders=stack.recorders, stop=stop)
    try:
        summary = write_results(out, robot, result, scenario.goal_X,
                                stack.report(robot, result.arrays))
        write_plots(out, robot, result.arrays, scenario.goal_X)
        write_lateral_force(out, result.arrays)
        path = None
        if replay:
            from wmm.viewer import Trajectory, write_replay
            from wmm.viewer.obstacles import obstacle_shapes

            a = result.arrays
            path = write_replay(out, robot, Trajectory(a["t"], a["q"], scenario.goal_X),
                                obstacle_shapes(scenario.world, a["t"]))
    except OutputError as exc:
        names = output_files(replay)
        failed = Path(exc.path).name
        done = names[:names.index(failed)] if failed in names else ()
        raise OutputError(f"{exc}; written before it: {', '.join(done) or 'none'}, the other "
                          "files are untouched", exc.path) from None
    return Run(result, summary, path)
