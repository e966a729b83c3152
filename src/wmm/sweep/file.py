"""Sweep files: a base scenario, its axes, and the runs they resolve to, validated before any run.

A sweep file is strict TOML (wmm.files.tomlfile: an unknown section or key is an error)::

    # K = k·I on the paper's scenario                  (the first comment line: its title)
    [sweep]
    scenario = "tiago_reach"       # optional: a scenario file (relative to this file) or a
                                   # bundled name; default: the robot's default scenario
    robot = "tiago"                # optional: a bundled robot or a description TOML; default:
                                   # the one the scenario names, else the paper's
    combine = "grid"               # "grid": every combination of the axes' values (product);
                                   # "zip": the i-th value of every axis (equal lengths)
    set = { "simulation.t_final" = 1300.0 }   # keys fixed for every run
    retries = 2                    # retries of a run whose task raised (a lost worker's runs
                                   # are rescheduled by Dask anyway)

    [[axis]]                       # repeatable; each axis is one column of the table
    key = "controller.K"           # any scenario key, dotted: section.key[.subkey]
    name = "k"                     # optional column name (default: the key)
    values = [0.5, 1.0, 2.0]       # a list, or range = [start, stop, step] (stop included)
    scale = [1.0, 1.0, 1.0, 1.0]   # optional: the run's value is value · scale (K = k·I)

    [[axis]]
    key = "scenario"               # the base scenario itself: every file of a glob
    files = "../scenarios/random_*.toml"   # relative to the sweep file

    [[axis]]
    key = "world"                  # generated worlds by seed (wmm.sweep.worlds): the base
    generator = "rooms"            # scenario itself, as the ``scenario`` axis' files are;
    range = [200, 299, 1]          # "rooms" or "random"

    [[axis]]
    key = "seed"                   # perturbed starts: seeds of numpy's default_rng
    range = [0, 9, 1]
    perturb = { "start.X" = [0.1, 0.1, 0.0, 5.0] }   # standard deviations, in the key's units

A run's scenario is resolved in this order: the base scenario's tables (of the ``scenario``
axis' file or the ``world`` axis' generated world if there is one), ``set``, the axes' values
in their order, then the perturbation (base value + σ·N(0, 1), the key's base value must be
given in the scenario or ``set``). Values are in the scenario file's units (degrees for
angles). Each run's scenario is parsed (wmm.scenario.scenario.parse_scenario) before any run
starts, so a bad axis — an unknown key, an empty list, a wrong type, a value the scenario
refuses — is one InputError line naming the axis and the run. A run is identified by the hash
of its resolved scenario and robot (:func:`run_id`): the key of resume (wmm.sweep.runner); two
runs with the same hash are an error.
"""

from __future__ import annotations

import copy
import glob
import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wmm.errors import InputError, shown
from wmm.files.paths import given_path
from wmm.files.tomlfile import check_sections, first_comment, is_number, read_toml
from wmm.model.robot import Robot, load_paper_robot
from wmm.scenario.scenario import parse_scenario, scenario_path, scenario_robot

_SECTIONS = {"sweep": {"scenario", "robot", "combine", "set", "retries"},
             "axis": {"key", "name", "values", "range", "scale", "files", "perturb",
                      "generator"}}
COMBINATIONS = ("grid", "zip")
SCENARIO_AXIS, WORLD_AXIS, SEED_AXIS = "scenario", "world", "seed"
"""The axes that are not scenario keys: the base scenario's file, a generated world's seed, the
perturbation seed."""
BASE_AXES = (SCENARIO_AXIS, WORLD_AXIS)
"""The axes that give the base scenario (at most one per sweep)."""
_FIXED_SECTIONS = {"robot", "obstacles"}
"""Scenario sections an axis cannot vary key by key: the sweep's robot is one, obstacles come
as whole world files (the scenario axis)."""
MAX_RUNS = 1_000_000
"""The most runs a sweep may resolve to (a product of axes grows fast)."""


@dataclass(frozen=True)
class Axis:
    """One axis: its scenario key (or SCENARIO_AXIS, SEED_AXIS), column name and values."""

    key: str
    name: str
    values: tuple[Any, ...]
    """As the table shows them: numbers, strings (a world file's stem), lists."""
    settings: tuple[Any, ...]
    """What each value sets: the scenario value (value · scale), a world's (origin, tables),
    a seed."""
    perturb: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class RunSpec:
    """One run, resolved: all a worker needs (plain data, sent to it by Dask)."""

    index: int
    run_id: str
    robot: str | None
    """A bundled robot name or an absolute description path; None: the paper's robot."""
    scenario: dict[str, Any]
    """The resolved scenario tables, as a scenario file would give them."""
    axes: dict[str, Any]
    """Column name → the axis value of this run."""
    origin: str


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: its runs in order."""

    source: str
    title: str
    axes: tuple[Axis, ...]
    combine: str
    runs: tuple[RunSpec, ...]
    retries: int


def run_id(robot: str | None, scenario: dict[str, Any]) -> str:
    """The hash of a run: SHA-256 (16 hex digits) of its robot and resolved scenario tables."""
    try:
        text = json.dumps({"robot": robot, "scenario": scenario}, sort_keys=True,
                          allow_nan=False)
    except (TypeError, ValueError) as exc:  # a TOML date, a NaN the scenario did not check
        raise InputError(f"a run's scenario holds a value that is not a number, string, list "
                         f"or table ({exc})") from None
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def set_key(tables: dict[str, Any], key: str, value: Any, where: str) -> None:
    """tables[section][key]... = value for a dotted scenario key, creating tables on the way."""
    parts = key.split(".")
    if len(parts) < 2 or not all(parts):
        raise InputError(f"{where}: key {shown(key)} must be section.key (e.g. controller.K)")
    if parts[0] in _FIXED_SECTIONS:
        raise InputError(f"{where}: key {shown(key)} cannot be varied by a sweep (the robot is "
                         "[sweep] robot; obstacles come from world files: key = \"scenario\")")
    table = tables
    for part in parts[:-1]:
        table = table.setdefault(part, {})
        if not isinstance(table, dict):
            raise InputError(f"{where}: key {shown(key)}: {part} is not a table")
    table[parts[-1]] = value


def _get_key(tables: dict[str, Any], key: str) -> Any:
    value: Any = tables
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def _range(where: str, spec: Any) -> list[float | int]:
    """[start, stop, step], stop included (within 1e-9 of a step), floats to 12 significant
    digits; integers stay integers."""
    if not (isinstance(spec, list) and len(spec) == 3 and all(map(is_number, spec))):
        raise InputError(f"{where}: range must be [start, stop, step], got {shown(spec)}")
    start, stop, step = spec
    if not (all(map(math.isfinite, spec)) and step > 0 and stop >= start):
        raise InputError(f"{where}: range {shown(spec)} needs a positive step and stop ≥ start")
    count = math.floor((stop - start) / step + 1e-9) + 1
    if count > MAX_RUNS:
        raise InputError(f"{where}: range {shown(spec)} has {count} values (at most {MAX_RUNS})")
    if all(isinstance(x, int) for x in spec):
        return [start + i * step for i in range(count)]
    return [float(f"{start + i * step:.12g}") for i in range(count)]  # no 0.30000000000000004


def _values(where: str, table: dict[str, Any]) -> list[Any]:
    if ("values" in table) == ("range" in table):
        raise InputError(f"{where}: give values = [...] or range = [start, stop, step]")
    values = _range(where, table["range"]) if "range" in table else table["values"]
    if not isinstance(values, list) or not values:
        raise InputError(f"{where}: values must be a non-empty list, got {shown(values)}")
    return values


def _scaled(where: str, values: list[Any], scale: Any) -> list[Any]:
    """value · scale for each (scalar) value: e.g. K = k·I from k and scale = [1, 1, 1, 1]."""
    if not (isinstance(scale, list) and scale and all(map(is_number, scale))):
        raise InputError(f"{where}: scale must be a list of numbers, got {shown(scale)}")
    for value in values:
        if not is_number(value):
            raise InputError(f"{where}: with scale, values must be numbers, got {shown(value)}")
    return [[value * s for s in scale] for value in values]


def _world_files(where: str, pattern: Any, folder: Path) -> list[Path]:
    if not isinstance(pattern, str) or not pattern:
        raise InputError(f"{where}: files must be a glob of scenario files, got {shown(pattern)}")
    files = sorted(Path(f) for f in glob.glob(str(folder / pattern)) if Path(f).is_file())
    if not files:
        raise InputError(f"{where}: files = {shown(pattern)} matches no file (in {folder})")
    return files


def _axis(table: dict[str, Any], number: int, folder: Path) -> Axis:
    where = f"axis {number}"
    key = table.get("key")
    if not isinstance(key, str) or not key:
        raise InputError(f"{where}: key must be a scenario key, {SCENARIO_AXIS!r}, "
                         f"{WORLD_AXIS!r} or {SEED_AXIS!r}, got {shown(key)}")
    where = f"axis {number} ({key})"
    name = table.get("name", key)
    if not isinstance(name, str) or not name:
        raise InputError(f"{where}: name must be a non-empty string, got {shown(name)}")
    allowed = {"key", "name", *({"files"} if key == SCENARIO_AXIS else
                                {"values", "range", "generator"} if key == WORLD_AXIS else
                                {"values", "range", "perturb"} if key == SEED_AXIS else
                                {"values", "range", "scale"})}
    if set(table) - allowed:
        raise InputError(f"{where}: {sorted(set(table) - allowed)[0]} does not apply to this "
                         f"axis (it takes {sorted(allowed - {'key', 'name'})})")
    if key == SCENARIO_AXIS:
        files = _world_files(where, table.get("files"), folder)
        return Axis(key, name, tuple(f.stem for f in files),
                    tuple((str(f), read_toml(f, "scenario file")) for f in files))
    values = _values(where, table)
    if key in (WORLD_AXIS, SEED_AXIS) and not all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in values):
        raise InputError(f"{where}: seeds must be non-negative integers, got {shown(values)}")
    if key == WORLD_AXIS:
        return _generated(where, name, table.get("generator"), values)
    if key == SEED_AXIS:
        perturb = table.get("perturb")
        if not isinstance(perturb, dict) or not perturb:
            raise InputError(f"{where}: perturb = {{ key = [standard deviations] }} is needed "
                             "(a seed alone changes nothing)")
        sigmas = {k: _sigma(f"{where}: perturb.{k}", v) for k, v in perturb.items()}
        return Axis(key, name, tuple(values), tuple(values), sigmas)
    settings = _scaled(where, values, table["scale"]) if "scale" in table else values
    return Axis(key, name, tuple(values), tuple(settings))


def _generated(where: str, name: str, generator: Any, seeds: list[int]) -> Axis:
    """The world axis: each seed's generated world (wmm.sweep.worlds) as (origin, tables)."""
    from wmm.sweep.worlds import GENERATORS

    if generator not in GENERATORS:
        raise InputError(f"{where}: generator must be one of {sorted(GENERATORS)}, got "
                         f"{shown(generator)}")
    robot = load_paper_robot()  # the generators place worlds for the paper's start pose
    worlds = [(f"{generator} world {seed} (wmm.sweep.worlds)",
               tomllib.loads(GENERATORS[generator](robot, seed))) for seed in seeds]
    return Axis(WORLD_AXIS, name, tuple(seeds), tuple(worlds))


def _sigma(where: str, value: Any) -> np.ndarray:
    values = value if isinstance(value, list) else [value]
    if not values or not all(is_number(v) and math.isfinite(v) and v >= 0 for v in values):
        raise InputError(f"{where} must be non-negative numbers, got {shown(value)}")
    return np.array(values, dtype=float)


def _perturbed(tables: dict[str, Any], axis: Axis, seed: int, where: str) -> None:
    rng = np.random.default_rng(seed)
    for key, sigma in axis.perturb.items():
        base = _get_key(tables, key)
        numbers = base if isinstance(base, list) else [base]
        if not (all(map(is_number, numbers)) and len(sigma) in (1, len(numbers))):
            raise InputError(f"{where}: perturb.{key} needs the key's base value (numbers, "
                             f"as many as the deviations) in the scenario or [sweep] set")
        noisy = np.array(numbers, dtype=float) + sigma * rng.standard_normal(len(numbers))
        set_key(tables, key, [float(x) for x in noisy] if isinstance(base, list)
                else float(noisy[0]), where)


def _combinations(axes: Sequence[Axis], combine: str, source: str) -> list[tuple[int, ...]]:
    sizes = [len(axis.values) for axis in axes]
    if combine == "zip":
        if len(set(sizes)) > 1:
            raise InputError(f"{source}: combine = \"zip\" needs axes of equal length, got "
                             f"{dict(zip((a.name for a in axes), sizes, strict=True))}")
        return [(i,) * len(axes) for i in range(sizes[0] if sizes else 1)]
    if math.prod(sizes) > MAX_RUNS:
        raise InputError(f"{source}: the grid has {math.prod(sizes)} runs (at most {MAX_RUNS})")
    return list(itertools.product(*(range(size) for size in sizes)))


def _robot_spec(name: Any, folder: Path, scenario: Path | None) -> str | None:
    """The robot as a worker loads it: a bundled name, an absolute description path, or None
    (the paper's); from [sweep] robot, else the scenario's [robot] description."""
    if name is None:
        name = scenario_robot(scenario) if scenario is not None else None
        return str(Path(name).resolve()) if name is not None and name.endswith(".toml") else name
    if not isinstance(name, str) or not name:
        raise InputError(f"[sweep] robot must be a robot name or a description TOML, got "
                         f"{shown(name)}")
    return str((folder / name).resolve()) if name.endswith(".toml") else name


def _resolve(index: int, choice: tuple[int, ...], axes: Sequence[Axis], base: dict[str, Any],
             origin: str, fixed: dict[str, Any], robot: Robot, robot_spec: str | None,
             source: str) -> RunSpec:
    """Run ``index``: the value ``choice[k]`` of each axis k applied to the base scenario (in
    the order of the module docstring), then parsed against the robot (an InputError naming
    the run and its axis values)."""
    picked = list(zip(axes, choice, strict=True))
    where = f"{source}: run {index} (" + ", ".join(
        f"{a.name} = {shown(a.values[i], 30)}" for a, i in picked) + ")"
    tables, run_origin = copy.deepcopy(base), origin
    for axis, i in picked:
        if axis.key in BASE_AXES:
            run_origin, tables = axis.settings[i][0], copy.deepcopy(axis.settings[i][1])
    tables.pop("robot", None)
    for key, value in fixed.items():
        set_key(tables, key, copy.deepcopy(value), f"{source}: [sweep] set")
    for axis, i in picked:
        if axis.key not in (*BASE_AXES, SEED_AXIS):
            set_key(tables, axis.key, copy.deepcopy(axis.settings[i]), where)
    for axis, i in picked:
        if axis.key == SEED_AXIS:
            _perturbed(tables, axis, axis.settings[i], where)
    parse_scenario(copy.deepcopy(tables), robot, where)
    try:
        identity = run_id(robot_spec, tables)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    return RunSpec(index, identity, robot_spec, tables,
                   {a.name: a.values[i] for a, i in picked}, run_origin)


def load_robot(spec: str | None) -> Robot:
    """The robot of a RunSpec (wmm.model)."""
    return load_paper_robot() if spec is None else Robot.from_config(spec)


def load_sweep(path: str | Path) -> tuple[Sweep, Robot]:
    """Read and validate a sweep file; every run's scenario is parsed against the robot (also
    returned) before anything runs."""
    path = given_path(path, "sweep file")
    raw = read_toml(path, "sweep file")
    check_sections(raw, _SECTIONS, str(path), arrays={"axis"})
    head, folder = raw.get("sweep", {}), path.resolve().parent
    combine = head.get("combine", "grid")
    if combine not in COMBINATIONS:
        raise InputError(f"{path}: [sweep] combine must be one of {COMBINATIONS}, got "
                         f"{shown(combine)}")
    retries = head.get("retries", 2)
    if not (isinstance(retries, int) and not isinstance(retries, bool) and retries >= 0):
        raise InputError(f"{path}: [sweep] retries must be a non-negative integer")
    fixed = head.get("set", {})
    if not isinstance(fixed, dict):
        raise InputError(f"{path}: [sweep] set must be a table of \"section.key\" = value")
    axes_raw = raw.get("axis", [])
    axes_raw = axes_raw if isinstance(axes_raw, list) else [axes_raw]
    if not axes_raw:
        raise InputError(f"{path}: no [[axis]]: a sweep needs at least one axis")
    try:
        axes = tuple(_axis(table, number, folder) for number, table in enumerate(axes_raw, 1))
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    names = [axis.name for axis in axes]
    if len(set(names)) < len(names) or sum(a.key in BASE_AXES for a in axes) > 1:
        raise InputError(f"{path}: two axes with the same name (or two scenario or world "
                         f"axes): {names}")
    base_path = None
    if "scenario" in head:
        name = head["scenario"]
        if not isinstance(name, str) or not name:
            raise InputError(f"{path}: [sweep] scenario must be a file or a bundled name")
        base_path = scenario_path(folder / name if name.endswith(".toml") else name)
    robot_spec = _robot_spec(head.get("robot"), folder, base_path)
    robot = load_robot(robot_spec)
    if base_path is None and robot.default_scenario is not None:
        base_path = scenario_path(robot.default_scenario)
    base = read_toml(base_path, "scenario file") if base_path is not None else {}
    origin = str(base_path) if base_path is not None else "the paper's scenario (§5)"
    runs = [_resolve(index, choice, axes, base, origin, fixed, robot, robot_spec, str(path))
            for index, choice in enumerate(_combinations(axes, combine, str(path)))]
    seen: dict[str, int] = {}
    for run in runs:
        if run.run_id in seen:
            raise InputError(f"{path}: runs {seen[run.run_id]} and {run.index} resolve to the "
                             "same scenario (an axis that changes nothing?)")
        seen[run.run_id] = run.index
    return Sweep(str(path), first_comment(path) or path.stem, axes, combine, tuple(runs),
                 retries), robot
