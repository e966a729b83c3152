"""Cost of a planned run's closed loop per right-hand side, as a ratio to one ``pin.aba``.

A planned run ("plan" in bench_obstacles.py) is the global plan tracked inside the limit QP
(wmm.control.limits: speed, joint-range, obstacle-distance and centre-of-mass barriers) on the
readable loop (wmm.simulation.simulate.ClosedLoop, RK4). Its time goes to the right-hand sides
and to the records at every step end; this script runs one world's planned run as
bench_obstacles.py does (at least T_FINAL, SETTLE after its timed reference) and prints
``name=value`` lines:

* ``aba_us``: one ``pin.aba`` on the paper's robot, timed in this process (the baseline);
* ``rhs``, ``steps``, ``wall_s``: the run's right-hand-side evaluations, RK4 steps and wall
  time (simulate only, the planning excluded);
* ``wall_per_rhs_over_aba``: wall_s / (rhs × aba): the run's cost per right-hand side, the
  records included, in ``pin.aba`` calls; ``cpu_per_rhs_over_aba`` the same in CPU time
  (``cpu_s``, the process's; the aba timed in CPU time too), steadier on a shared machine;
* ``qp_rows``: ``stack`` where the limit QP's rows come from one compiled call
  (wmm.control.stack_qp), ``limit_qp`` on the readable path;
* ``outcome``, ``time_to_goal_s``, ``min_clearance_m``: what the run achieved;
* ``lam_kkt_over_aba``, ``lam_over_aba``: one λ record at the run's sampled states, by the KKT
  solve (wmm.dynamics.kkt.constrained_dynamics, the recorder before) and by the recorder
  (``multiplier``, from the Terms), in ``pin.aba`` calls; ``lam_speedup`` their ratio;
* with ``--parts``, ``part.<piece>_over_aba``: the pieces of one RHS and of the records at the
  run's sampled states, in ``pin.aba`` calls (each timed alone, repeatedly): ``terms``
  (Robot.terms), ``stack`` (the limit QP's rows, wmm.control.stack_qp) and of it ``distances``
  (the distance measure, its broad phase included) and ``com`` (the centre of mass's Pinocchio
  calls), ``tracking_errors`` (the reference's interpolation and the errors) and of it
  ``reference_at``, ``tracking_law`` (the compiled law from the errors), ``reduced_dynamics``
  (ẏ = [q̇, v̇] as the loop makes it: wmm.dynamics.reduced.state_derivative), ``lam`` (the λ
  record), ``record_row`` (one readable row of the records, τ given: X, τ, V, detJ, residual,
  wheel_speed and λ, written into the recorder's table).

``--save FILE.npz`` writes the run's arrays and extremes; ``--compare FILE.npz`` prints, per
record, the largest absolute difference from such a file (``diff.<record>=``, 0 when
bit-identical) — the proof that a faster loop computes the same run.

Usage: python benchmarks/bench_planned.py [--world random_03] [--save F] [--compare F] [--parts]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import timeit
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from bench_obstacles import SCENARIOS, SETTLE, T_FINAL, clearance_record

import wmm
from wmm.control.com_barrier import CentreOfMassMotion
from wmm.control.tracking_kernel import tracking_torque
from wmm.dynamics.kkt import constrained_dynamics, lateral_force, multiplier
from wmm.dynamics.reduced import state_derivative
from wmm.model.robot import Terms
from wmm.output.results import summarize
from wmm.run import record_contact
from wmm.scenario.controller import scenario_controller
from wmm.scenario.scenario import parse_scenario
from wmm.simulation.simulate import ClosedLoop, SimulationResult, _Recorder, simulate
from wmm.world.proximity import ObstacleDistances


def planned_run(world: str) -> tuple[SimulationResult, dict, str, Any]:
    """The world's planned run as bench_obstacles.run makes it, its summary, which rows the
    limit QP took (``stack``: wmm.control.stack_qp; ``limit_qp``: the readable path), and its
    controller (wmm.control.limits.LimitedController)."""
    path = SCENARIOS / f"{world}.toml"
    robot = wmm.load_paper_robot()
    raw = tomllib.loads(path.read_text())
    raw.setdefault("planner", {})["method"] = "plan"
    scenario = parse_scenario(raw, robot, path.name)
    scenario = dataclasses.replace(scenario, options=dataclasses.replace(
        scenario.options, t_final=max(scenario.options.t_final, T_FINAL), stop_on_tip=True))
    distances = ObstacleDistances(robot, scenario.world)
    controller = scenario_controller(robot, scenario)
    tracking = controller.nominal  # type: ignore[attr-defined]
    options = dataclasses.replace(scenario.options, t_final=min(
        scenario.options.t_final, tracking.reference.duration + SETTLE))
    result = simulate(robot, controller, scenario.start_configuration(robot), options=options,
                      recorders=clearance_record(controller, distances))
    record_contact(robot, scenario, result)
    rows = "limit_qp" if controller.stack is None else "stack"  # type: ignore[attr-defined]
    return result, summarize(robot, result, scenario.goal_X), rows, controller


def aba_seconds(timer=time.perf_counter) -> float:
    """Best time of one pin.aba on the paper's robot at a generic state (wall, or ``timer``)."""
    robot = wmm.load_paper_robot()
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(0)
    q = pin.randomConfiguration(model) if model.nq != model.nv else rng.normal(size=model.nq)
    qdot = rng.normal(size=model.nv)
    return min(timeit.repeat(lambda: pin.aba(model, data, q, qdot, qdot),
                             number=20000, repeat=7, timer=timer)) / 20000


def lam_seconds(result: SimulationResult, samples: int = 200) -> tuple[float, float]:
    """Best mean time of one λ at the run's first sampled states: (KKT solve, the recorder)."""
    robot = wmm.load_paper_robot()
    arrays = result.arrays
    states = [(robot.terms(arrays["q"][k], arrays["v"][k]), arrays["tau"][k], arrays["t"][k])
              for k in range(min(samples, len(arrays["t"])))]

    def kkt() -> None:
        for terms, tau, _ in states:
            constrained_dynamics(robot, terms.q, terms.qdot, tau)

    def recorder() -> None:
        for terms, tau, t in states:
            lateral_force(robot, terms, tau, t)

    def best(f) -> float:
        return min(timeit.repeat(f, number=5, repeat=5)) / (5 * len(states))

    return best(kkt), best(recorder)


def part_seconds(controller: Any, result: SimulationResult, samples: int = 200
                 ) -> dict[str, float]:
    """Best mean time of each piece of a RHS and of the records (module docstring) at the
    run's first sampled states, on the run's own robot and controller."""
    tracking, stack = controller.nominal, controller.stack
    robot = tracking.robot
    arrays = result.arrays
    count = min(samples, len(arrays["t"]))
    states = []
    for k in range(count):
        terms = robot.terms(arrays["q"][k], arrays["v"][k])
        terms.t = float(arrays["t"][k])
        states.append((terms, arrays["tau"][k]))
    errors = [tracking._errors_at(terms.q, terms.t) for terms, _ in states]
    centre_of_mass = CentreOfMassMotion(robot)
    recorder = _Recorder(ClosedLoop(robot, controller), {"lam": lateral_force}, None)
    recorder.record(arrays["t"][:1], np.concatenate((arrays["q"][:1], arrays["v"][:1]), axis=1))
    row = recorder.records[0]
    pieces: dict[str, Callable[[Terms, np.ndarray, Any], Any]] = {
        "terms": lambda terms, tau, e: robot.terms(terms.q, terms.v),
        "stack": lambda terms, tau, e: stack(robot, terms),
        "distances": lambda terms, tau, e: stack._distances.at(robot, terms, terms.drift),
        "com": lambda terms, tau, e: centre_of_mass(terms, terms.drift),
        "tracking_errors": lambda terms, tau, e: tracking._errors_at(terms.q, terms.t),
        "reference_at": lambda terms, tau, e: tracking.reference.at(tracking._clock(terms.t)),
        "tracking_law": lambda terms, tau, e: tracking_torque(
            e[0], e[1], terms.v, e[2], e[3], tracking.gains.array, terms.reduced_mass,
            terms.reduced_bias, robot.reduced_input_inverse),
        "reduced_dynamics": lambda terms, tau, e: state_derivative(robot, terms, tau),
        "lam": lambda terms, tau, e: multiplier(robot, terms, tau),
        "record_row": lambda terms, tau, e: recorder._fill(row, terms, tau, terms.t),
    }

    def best(piece: Callable[[Terms, np.ndarray, Any], Any]) -> float:
        def run() -> None:
            for (terms, tau), e in zip(states, errors, strict=True):
                piece(terms, tau, e)
        return min(timeit.repeat(run, number=3, repeat=5)) / (3 * count)

    return {name: best(piece) for name, piece in pieces.items()}


def compare(result: SimulationResult, file: Path) -> None:
    """Print diff.<record>= the largest |new − saved| per array and extreme."""
    saved = np.load(file)
    mine = {**{f"arrays.{k}": v for k, v in result.arrays.items()},
            **{f"extremes.{k}": v for k, v in result.extremes.items()}}
    for name in sorted(set(saved.files) | set(mine)):
        if name not in saved.files or name not in mine:
            print(f"diff.{name}=missing")
        elif saved[name].shape != mine[name].shape:
            print(f"diff.{name}=shape {saved[name].shape} vs {mine[name].shape}")
        else:
            print(f"diff.{name}={float(np.abs(saved[name] - mine[name]).max(initial=0.0)):.3e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="random_03")
    parser.add_argument("--save", type=Path)
    parser.add_argument("--compare", type=Path)
    parser.add_argument("--parts", action="store_true")
    args = parser.parse_args()
    aba, aba_cpu = aba_seconds(), aba_seconds(time.process_time)
    result, summary, rows, controller = planned_run(args.world)
    aba = min(aba, aba_seconds())  # before and after the run: the machine's load changes
    aba_cpu = min(aba_cpu, aba_seconds(time.process_time))
    rhs = result.rhs_evaluations
    print(f"world={args.world}")
    print(f"qp_rows={rows}")
    print(f"aba_us={aba * 1e6:.3f}")
    print(f"rhs={rhs}")
    print(f"steps={result.steps}")
    print(f"wall_s={result.wall_time:.2f}")
    print(f"cpu_s={result.cpu_time:.2f}")
    print(f"wall_per_rhs_over_aba={result.wall_time / (rhs * aba):.1f}")
    print(f"cpu_per_rhs_over_aba={result.cpu_time / (rhs * aba_cpu):.1f}")
    print(f"outcome={summary['outcome']}")
    print(f"time_to_goal_s={summary['time_to_goal_s']}")
    print(f"min_clearance_m={summary['min_clearance_m']}")
    lam_kkt, lam = lam_seconds(result)
    print(f"lam_kkt_over_aba={lam_kkt / aba:.1f}")
    print(f"lam_over_aba={lam / aba:.1f}")
    print(f"lam_speedup={lam_kkt / lam:.2f}")
    if args.parts and rows == "stack":
        for name, seconds in part_seconds(controller, result).items():
            print(f"part.{name}_over_aba={seconds / aba:.1f}")
    if args.save:
        np.savez(args.save, **{f"arrays.{k}": v for k, v in result.arrays.items()},
                 **{f"extremes.{k}": v for k, v in result.extremes.items()})
    if args.compare:
        compare(result, args.compare)


if __name__ == "__main__":
    main()
