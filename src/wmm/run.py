"""A scenario, run end to end: its controller, the simulation and every output file.

The controller is the one the scenario asks for (Scenario.controller: the APF law, obstacle
repulsion, the limit QP, wmm.scenario.controller). Every run records the constraint forces
``lam`` (wmm.dynamics.kkt) and writes results.npz, results.csv, summary.json, the figures, and
replay.html (wmm.viewer) into one folder.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wmm.control.controller import controller_report
from wmm.model.robot import Robot
from wmm.output.plots import write_plots
from wmm.output.results import write_no_path, write_results
from wmm.planning.roadmap import NoPath
from wmm.scenario.controller import planned_path
from wmm.scenario.scenario import Scenario
from wmm.simulation.simulate import SimulationResult, simulate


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
                 announce: Callable[[str], None] | None = None) -> Run:
    """Simulate ``scenario`` and write every output into ``out`` (atomically, file by file);
    ``announce(message)`` is told when the simulation ends and the files are being written."""
    out = Path(out)
    try:
        controller = scenario.controller(robot)
    except NoPath as exc:
        return Run(None, write_no_path(out, scenario.goal_X, str(exc)), None)
    result = simulate(robot, controller, scenario.start_configuration(robot),
                      options=scenario.options, progress=progress, on_sample=on_sample)
    if announce is not None:
        announce("writing results, plots"
                 f"{' and replay.html' if replay else ''} to {out}/ ...")
    summary = write_results(out, robot, result, scenario.goal_X,
                            controller_report(controller, robot, result.arrays))
    write_plots(out, robot, result.arrays, scenario.goal_X,
                scenario.options.singularity_threshold)
    path = None
    if replay:
        from wmm.viewer import Trajectory, write_replay
        from wmm.viewer.obstacles import obstacle_shapes

        a = result.arrays
        path = write_replay(out, robot, Trajectory(a["t"], a["q"], scenario.goal_X,
                                                   planned_path(controller)),
                            obstacle_shapes(scenario.world, a["t"]))
    return Run(result, summary, path)
