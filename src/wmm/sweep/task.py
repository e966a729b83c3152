"""One run of a sweep, as a worker does it: its scenario simulated, its summary as one table row.

The worker parses the run's resolved scenario (wmm.sweep.file.RunSpec) against its robot (loaded
once per worker process and thread), builds the scenario's controller and simulates it on the
fastest honest path: ``simulate`` runs the compiled kernel wherever it knows the controller
(wmm.simulation.compiled; the limit QP and the plan tracker run on the readable loop). The row is
the summary.json content (wmm.output.results.summarize and wmm.run.summary_extras: the same
figures ``wmm simulate`` reports), nested tables flattened to dotted columns
(``max_abs_tau.tau_r``), lists as JSON text. No plot and no replay is written; with a run folder
it writes results.npz, results.csv and summary.json there (wmm.output.results).

Two columns judge the run: ``limits_held`` (no torque, speed or joint range of the robot's limits
exceeded at any sample, wmm.run.limit_excess; None where the URDF states no limits) and
``success`` (outcome ``succeeded`` and the limits not exceeded). A run that fails — any
exception — is a row with its ``error`` text (one line), ``failed_by = "run"`` and
``success = False``: the sweep goes on. Columns that depend on the machine, not on the run, are
TIMING_COLUMNS (they differ between two executions of the same run).
"""

from __future__ import annotations

import copy
import json
import os
import socket
import threading
import time
from pathlib import Path
from typing import Any

from wmm.control.controller import controller_report
from wmm.model.robot import Robot
from wmm.output.results import no_path_summary, summarize, write_no_path, write_results
from wmm.planning.roadmap import NoPath
from wmm.run import record_contact, summary_extras
from wmm.scenario.scenario import parse_scenario
from wmm.simulation.simulate import simulate
from wmm.sweep.file import RunSpec, load_robot

TIMING_COLUMNS = ("wall_time_s", "cpu_time_s", "run_wall_s", "run_cpu_s", "worker")
"""Seconds inside simulate() (wall, CPU), seconds of the whole task (wall, CPU), host:pid."""
FAILED_BY_RUN, FAILED_BY_CLUSTER = "run", "cluster"
"""``failed_by``: the run raised (its error is final), or the cluster lost it (rerun on resume)."""
ERROR_WIDTH = 500
"""The longest error text kept in a row."""

_ROBOTS: dict[tuple[str | None, int], Robot] = {}
"""Robots loaded in this process, per thread (a Robot's Pinocchio data is not shared)."""


def robot_for(spec: str | None) -> Robot:
    """The robot of ``spec`` (wmm.sweep.file.load_robot), loaded once per process and thread."""
    key = (spec, threading.get_ident())
    if key not in _ROBOTS:
        _ROBOTS[key] = load_robot(spec)
    return _ROBOTS[key]


def flatten(summary: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables as dotted columns; lists as JSON text; numbers, strings, None as they are."""
    columns: dict[str, Any] = {}
    for name, value in summary.items():
        if isinstance(value, dict):
            columns.update(flatten(value, f"{prefix}{name}."))
        elif isinstance(value, list | tuple):
            columns[f"{prefix}{name}"] = json.dumps(value)
        else:
            columns[f"{prefix}{name}"] = value
    return columns


def error_text(exc: BaseException) -> str:
    """An exception as one line: its type and message, cut to ERROR_WIDTH characters."""
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return text if len(text) <= ERROR_WIDTH else text[:ERROR_WIDTH - 1] + "…"


def row_head(spec: RunSpec) -> dict[str, Any]:
    """The columns every row starts with: its index in the sweep, its hash, the axes' values."""
    return {"index": spec.index, "run_id": spec.run_id, **spec.axes}


def _summary(spec: RunSpec, folder: str | None) -> dict[str, Any]:
    robot = robot_for(spec.robot)
    scenario = parse_scenario(copy.deepcopy(spec.scenario), robot, spec.origin)
    try:
        controller = scenario.controller(robot)
    except NoPath as exc:
        if folder is not None:
            return write_no_path(Path(folder) / spec.run_id, scenario.goal_X, str(exc))
        return no_path_summary(scenario.goal_X, str(exc))
    result = simulate(robot, controller, scenario.start_configuration(robot),
                      options=scenario.options)
    record_contact(robot, scenario, result)
    extras = summary_extras(
        robot, scenario, controller_report(controller, robot, result.arrays, result.extremes),
        result)
    if folder is not None:
        return write_results(Path(folder) / spec.run_id, robot, result, scenario.goal_X, extras)
    return {**summarize(robot, result, scenario.goal_X), **extras}


def execute(spec: RunSpec, folder: str | None = None) -> dict[str, Any]:
    """Run ``spec`` and return its row; ``folder``: write its result files into
    ``folder/<run_id>/`` (a folder every worker can reach)."""
    started, cpu_started = time.perf_counter(), time.process_time()
    row = row_head(spec)
    try:
        summary = _summary(spec, folder)
        fields = flatten(summary)
        clash = set(fields) & set(spec.axes)
        if clash:
            raise ValueError(f"axis name {sorted(clash)[0]!r} is also a summary field; "
                             "rename the axis (name = ...)")
        exceeded = summary.get("limits_exceeded")  # None: no limits known (or no run: no path)
        held = None if exceeded is None else not exceeded
        row.update(fields, limits_held=held,
                   success=fields["outcome"] == "succeeded" and held is not False,
                   error=None, failed_by=None)
    except Exception as exc:
        row.update(success=False, error=error_text(exc), failed_by=FAILED_BY_RUN)
    return {**row, "worker": f"{socket.gethostname()}:{os.getpid()}",
            "run_wall_s": time.perf_counter() - started,
            "run_cpu_s": time.process_time() - cpu_started}
