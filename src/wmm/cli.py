"""The ``wmm`` command line.

    wmm simulate [SCENARIO.toml] [--out DIR]     run a scenario (default: the paper's §5)
                 [--robot NAME|FILE.toml]     on a described robot (default: the paper's)
    wmm optimize [SCENARIO] [--robot ...]        the reach by optimal control (crocoddyl)
                 [--horizon T] [--out DIR]    in T seconds (default: [optimal_control])
    wmm urdf PARAMS.toml -o FILE.urdf            generate the paper robot's URDF
    wmm check [--urdf FILE] [--q ...] [--qd ...] Pinocchio vs the paper vs SymPy
    wmm view [RESULTS_DIR | --urdf FILE]         replay a run / show a URDF in the browser
    wmm list                                     the bundled robots and scenarios
    wmm sweep SWEEP.toml --out DIR               many runs on a Dask cluster (docs/sweeps.md)
              [--workers N | --scheduler ADDRESS] [--run-folders]

Every command takes -v (diagnostics) and -q (warnings and errors only); ``wmm --version``.

Bad input (unknown key, NaN, malformed file, unreachable goal, singular start, unusable output
folder, a run too long to hold, ...) prints one line ``wmm: error: ...`` and exits with code 2,
before any work starts. A result file that cannot be written (a full disk): one line, exit 1
(``wmm optimize`` also exits 1, its files written, when the solver did not converge).
Ctrl-C or SIGTERM during ``wmm simulate`` stops the run, writes every file and exits with 130
or 143 (see _Signals); before the run, they stop the command at once (same codes). During
``wmm sweep`` they end the sweep, keeping every finished run in its table (same codes).
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from wmm.errors import InputError, OutputError, shown

if TYPE_CHECKING:
    from wmm.model.robot import Robot
    from wmm.scenario.scenario import Scenario

_LOG = logging.getLogger("wmm")

Register = Callable[[Any], None]
"""Adds one subcommand to the parser's subparsers (``sub.add_parser(...)``)."""


class _Progress:
    """A tqdm bar over simulated time with an ETA, on stderr and only on a terminal."""

    def __init__(self, t_final: float, enabled: bool):
        from tqdm import tqdm

        self.bar = tqdm(total=t_final, disable=None if enabled else True, leave=False,
                        bar_format="simulating {percentage:3.0f}%|{bar}| t = {n:.1f} / "
                                   "{total:g} s [{elapsed} < {remaining}]")

    def __call__(self, t: float, t_final: float) -> None:
        self.bar.update(t - self.bar.n)

    def close(self) -> None:
        self.bar.close()


def _contact_line(contact: dict[str, Any]) -> tuple[str, str]:
    """The ground contact's worst tip margin and friction use (wmm.output.contact)."""
    margin, use = contact["min_tip_margin_m"], contact["max_friction_use"]
    margin_text = "no upward load" if margin is None else f"{100 * margin:.2f} cm"
    use_text = "∞ (a wheel without load)" if use is None else f"{use:.3g}"
    flags = [flag.upper() for flag in ("tipped", "slipped") if contact[flag]]
    also = f"and {flags[1]}: " if len(flags) == 2 else ""
    return ((flags or ["contact"])[0], f"{also}min tip margin {margin_text} at t = "
            f"{contact['min_tip_margin_t_s']:.2f} s; max friction use {use_text} (μ = "
            f"{contact['friction_coefficient']:g}) at t = {contact['max_friction_use_t_s']:.2f} "
            "s (ground_contact.png)")


def _torque_unit(robot: Robot, input_name: str) -> str:
    """N m for the wheels (tau_r, tau_l, ...) and revolute joints, N for a prismatic joint."""
    joint = input_name.removeprefix("tau_")
    return "N m" if joint in robot.wheel_names or robot.is_revolute(joint) else "N"


def _excess(robot: Robot, name: str, value: float) -> str:
    """An excess from summary.json 'limits_exceeded' in printed units (angles in degrees)."""
    if name.startswith("tau_"):
        return f"{value:.3g} {_torque_unit(robot, name)}"
    joint = name.removeprefix("rate_").removesuffix("_range")
    angular = name == "v2" or (joint in robot.joint_names and robot.is_revolute(joint))
    unit = ("°" if angular else " m") + ("/s" if not name.endswith("_range") else "")
    return f"{math.degrees(value) if angular else value:.3g}{unit}"


def summary_lines(summary: dict[str, Any], robot: Robot, out: Path) -> list[str]:
    """The run in a few aligned lines (the terminal's view of summary.json)."""
    reached = summary["time_to_goal_s"]
    tol_cm = 100 * summary["goal_tolerance_m"]
    goal = (f"within {tol_cm:g} cm from t = {reached:.1f} s" if reached is not None
            else f"not within {tol_cm:g} cm at the end")
    tau = ", ".join(f"{name} {value:.3g} {_torque_unit(robot, name)}"
                    for name, value in summary["max_abs_tau"].items())
    increase = summary["max_lyapunov_increase"]
    passages = summary["singularity_passages"]
    lines = [
        ("run", f"{summary['status']}: {summary['message']}"),
        ("goal", f"{goal}; final position error {summary['final_position_error_m']:.2e} m"),
        ("peak |τ|", tau),
        ("Lyapunov", "never increased between samples" if increase <= 0
         else f"rose by at most {increase:.2e} between samples"),
        ("rolling", f"|A q̇| ≤ {summary['max_constraint_residual']:.1e} m/s; peak |λ| "
                    f"{summary['max_abs']['lam']:.3g} N (lateral_force.png)"
         if robot.n_constraints else "no rolling constraint (omnidirectional base, m = 0)"),
        ("singular", f"{len(passages)} passage(s) near det J = 0, "
                     f"{sum(p['crossed'] for p in passages)} crossing"),
    ]
    if "outcome" in summary and summary.get("min_clearance_m") is not None:
        lines.append(("obstacles", f"outcome {summary['outcome']}, minimum clearance "
                                   f"{summary['min_clearance_m']:.3f} m"))
    if "limits" in summary:
        report = summary["limits"]
        lines.append(("limits", f"worst excess {max(report['max_violation'].values()):.1e}; QP "
                                f"active in {report['qp']['solves']} of "
                                f"{report['qp']['evaluations']} evaluations, slack in "
                                f"{report['qp']['slack_evaluations']}"))
    if "contact" in summary:
        lines.append(_contact_line(summary["contact"]))
    exceeded = summary.get("limits_exceeded")
    if exceeded:
        worst = ", ".join(f"{name} by {_excess(robot, name, value)}"
                          for name, value in exceeded.items())
        lines.append(("EXCEEDED", f"the robot's limits at an integrator step: {worst} "
                                  "(summary.json 'limits_exceeded'; a [limits] section holds "
                                  "them)"))
    lines.append(("cost", f"{summary['rhs_evaluations']} right-hand-side evaluations, "
                          f"{summary['wall_time_s']:.1f} s"))
    width = max(len(label) for label, _ in lines)
    return [f"  {label:<{width}}  {text}" for label, text in lines]


def _printer(quiet: bool) -> Callable[[str], None]:
    """print to stdout, or nothing with -q."""
    return (lambda message: None) if quiet else (lambda message: print(message, flush=True))


def _robot_and_scenario(args: argparse.Namespace) -> tuple[Robot, Scenario]:
    """The robot (--robot, else the one the scenario names, else the paper's) and the scenario
    (a file or a bundled name, else the robot's default, else the paper's §5)."""
    from wmm.model.robot import Robot, load_paper_robot
    from wmm.scenario.scenario import load_scenario, scenario_path, scenario_robot

    path = scenario_path(args.scenario) if args.scenario is not None else None
    robot_name = args.robot if args.robot is not None else (
        scenario_robot(path) if path is not None else None)
    robot = Robot.from_config(robot_name) if robot_name is not None else load_paper_robot()
    return robot, load_scenario(path if path is not None else robot.default_scenario, robot)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C where the command is not in a run."""


EXIT_CODES = {"interrupted": 130, "terminated": 143}
"""Exit codes of a run stopped by Ctrl-C (128 + SIGINT) or SIGTERM (128 + SIGTERM)."""
_STATUS: dict[int, str] = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated"}
_SIGNAL_NAMES: dict[int, str] = {signal.SIGINT: "Ctrl-C", signal.SIGTERM: "SIGTERM"}


class _Signals:
    """Ctrl-C (SIGINT) and SIGTERM during ``wmm simulate``.

    Outside :meth:`during_run` they stop the command at once (KeyboardInterrupt or _Terminated:
    nothing has been written yet). During the run they are requests, never exceptions: the
    first ends the simulation at its next step (``stop``: status 'interrupted' or 'terminated')
    and every file is then written in full; a signal while the files are written only prints
    that they are being finished (so no file is cut short and no traceback appears; kill -9
    stops at once, and the atomic writes still leave no half-written file).
    """

    def __init__(self) -> None:
        self.requested: str | None = None
        self._deferring = False
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> _Signals:
        if threading.current_thread() is threading.main_thread():
            for number in _STATUS:
                self._previous[number] = signal.signal(number, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for number, handler in self._previous.items():  # None: installed outside Python
            signal.signal(number, signal.SIG_DFL if handler is None else handler)

    def _handle(self, number: int, frame: FrameType | None) -> None:
        if not self._deferring:
            raise _Terminated if number == signal.SIGTERM else KeyboardInterrupt
        self.requested = self.requested or _STATUS[number]
        line = f"wmm: {_SIGNAL_NAMES[number]}: stopping once every result file is written\n"
        os.write(2, (("\n" if os.isatty(2) else "") + line).encode())  # print may be mid-write

    def stop(self) -> str | None:
        """The status the run was asked to end with, if any (simulate's ``stop``)."""
        return self.requested

    @contextmanager
    def during_run(self) -> Iterator[None]:
        self._deferring = True
        try:
            yield
        finally:
            self._deferring = False


def run_simulate(args: argparse.Namespace) -> int:
    """``wmm simulate``: validate, simulate, write results and plots, print a summary."""
    with _Signals() as signals:
        return _simulate(args, signals)


def _simulate(args: argparse.Namespace, signals: _Signals) -> int:
    from wmm.files.paths import check_output_folder
    from wmm.run import output_files, run_scenario
    from wmm.simulation.singularity import SingularityPassage
    from wmm.viewer.command import close_live, live_from_args
    from wmm.viewer.obstacles import obstacle_shapes

    check_output_folder(args.out, output_files(not args.no_replay), "output folder (--out)")
    robot, scenario = _robot_and_scenario(args)
    q0 = scenario.start_configuration(robot)
    viewer = live_from_args(args, robot, q0, scenario.goal_X, scenario.options.t_final,
                            obstacle_shapes(scenario.world, scenario.options.sample_times()))
    say = _printer(args.quiet)
    say(f"Simulating {scenario.source} on {robot.name} for {scenario.options.t_final:g} s "
        f"({scenario.options.method}) ...")
    progress = _Progress(scenario.options.t_final, not args.quiet)

    def writing(message: str) -> None:
        progress.close()
        say(message)

    try:
        with signals.during_run():
            run = run_scenario(robot, scenario, args.out, replay=not args.no_replay,
                               progress=progress, on_sample=viewer, announce=writing,
                               stop=signals.stop,
                               on_plan=None if viewer is None else viewer.draw_plan)
    except BaseException:
        progress.close()
        close_live(viewer)
        raise
    summary = run.summary
    if run.result is None:
        close_live(viewer)
        say(f"  no path: {summary['message']} (summary.json outcome no_path)")
        return 1
    for line in summary_lines(summary, robot, Path(args.out)):
        say(line)
    for passage in summary["singularity_passages"]:
        say("    " + SingularityPassage(**passage).describe(robot))
    say(f"Results in {args.out}/" + (" (replay.html plays offline in any browser)."
                                     if run.replay is not None else "."))
    stopped = run.result.status in EXIT_CODES  # by a signal: close without a last pose
    close_live(viewer, None if stopped else run.result.arrays["q"][-1], keep_open=not stopped)
    return EXIT_CODES.get(run.result.status, 0)


def run_urdf(args: argparse.Namespace) -> int:
    """``wmm urdf``: generate the paper robot's URDF from a parameter file."""
    from wmm.files.paths import check_output_file
    from wmm.model.urdfgen import write_paper_urdf

    check_output_file(args.output, "URDF file (-o)")
    print(f"wrote {write_paper_urdf(args.params, args.output)}")
    return 0


def _add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """SCENARIO, --out and --robot (wmm simulate and wmm optimize)."""
    p.add_argument("scenario", nargs="?", help="scenario TOML file or bundled name (wmm list; "
                   "default: the robot's default scenario, for the paper's robot its §5)")
    p.add_argument("--out", default="results", help="output folder (default: results)")
    p.add_argument("--robot", help="a bundled robot (wmm list) or a description TOML "
                   "(default: the robot the scenario names, else the paper's)")


def _register_simulate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="simulate a scenario (default: the paper's)")
    _add_scenario_arguments(p)
    p.add_argument("--view", action="store_true", help="watch the run live in the browser")
    add_view_options(p)
    p.add_argument("--no-replay", action="store_true", help="do not write replay.html")
    p.set_defaults(run=run_simulate)


def run_optimize(args: argparse.Namespace) -> int:
    """``wmm optimize``: solve the reach by optimal control, replay it, write the files."""
    from wmm.files.paths import check_output_folder
    from wmm.run import optimize_scenario, output_files

    check_output_folder(args.out, output_files(not args.no_replay), "output folder (--out)")
    robot, scenario = _robot_and_scenario(args)
    options = scenario.optimal_control.with_horizon(args.horizon)
    say = _printer(args.quiet)
    say(f"Optimizing {scenario.source} on {robot.name} over {options.horizon:g} s "
        f"({options.nodes_in(options.horizon)} nodes of {options.dt:g} s, box-FDDP) ...")
    run = optimize_scenario(robot, scenario, args.out, options.horizon,
                            replay=not args.no_replay, announce=say)
    summary = run.summary
    report, replay = summary["optimal_control"], summary["open_loop_replay"]
    say(f"  solver    {report['iterations']} iterations, cost {report['cost']:.6g}, "
        f"{'converged' if report['converged'] else 'NOT converged'}, "
        f"{'feasible' if report['feasible'] else 'INFEASIBLE'}, "
        f"{report['solve_wall_time_s']:.1f} s")
    diverged = replay.get("first_time_state_error_above_1mm_s")
    say(f"  replays   open loop: state off by more than 1 mm from t = {diverged} s"
        if diverged is not None else "  replays   open loop: within 1 mm of the optimized states")
    say(f"            with the solver's gains (written here): end effector within "
        f"{summary['feedback_replay']['max_ee_position_error_m']:.2e} m of the optimized path")
    for line in summary_lines(summary, robot, Path(args.out)):
        say(line)
    say(f"Results in {args.out}/")
    return 0 if report["converged"] else 1


def _register_optimize(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("optimize", help="solve a scenario's reach by optimal control")
    _add_scenario_arguments(p)
    p.add_argument("--horizon", type=float, metavar="T",
                   help="seconds to reach the goal in (default: optimal_control.horizon)")
    p.add_argument("--no-replay", action="store_true", help="do not write replay.html")
    p.set_defaults(run=run_optimize)


def _first_comment(path: Path) -> str:
    """The first comment line of a TOML file (its one-line description)."""
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            return line.lstrip("# ").rstrip()
    return ""


def run_list(args: argparse.Namespace) -> int:
    """``wmm list``: the bundled robot descriptions and scenarios, one line each."""
    import tomllib

    from wmm.files.data import robots_dir
    from wmm.files.tomlfile import first_comment
    from wmm.scenario.scenario import bundled_scenarios

    robots = sorted(robots_dir().glob("*.toml"))
    scenarios = bundled_scenarios()
    width = max(len(p.stem) for p in [*robots, *scenarios.values()])
    print("Robots (wmm simulate --robot NAME):")
    for path in robots:
        default = tomllib.loads(path.read_text()).get("robot", {}).get("scenario")
        print(f"  {path.stem:<{width}}  default scenario: {default or 'the paper’s §5'}")
    print("Scenarios (wmm simulate NAME; each names its robot):")
    for name, path in scenarios.items():
        robot = tomllib.loads(path.read_text()).get("robot", {}).get("description", "paper")
        print(f"  {name:<{width}}  robot {robot}: {first_comment(path)}")
    return 0


def _register_list(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("list", help="list the bundled robots and scenarios")
    p.set_defaults(run=run_list)


def _register_urdf(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("urdf", help="generate the paper robot's URDF from a parameter file")
    p.add_argument("params", help="parameter TOML file, e.g. urdf/paper_wmm.toml")
    p.add_argument("-o", "--output", required=True, help="URDF file to write")
    p.set_defaults(run=run_urdf)


def _run_check(args: argparse.Namespace) -> int:
    from wmm.verification.check import run_check

    return run_check(args)


def _register_check(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("check", help="Pinocchio vs the paper's matrices vs a symbolic derivation")
    p.add_argument("--urdf", help="a URDF with the paper's joints (default: the bundled robot)")
    p.add_argument("--ee", default="ee", help="end-effector frame of --urdf (default: ee)")
    p.add_argument("--wheel-radius", type=float,
                   help="wheel radius of --urdf in m (default: the paper's r)")
    p.add_argument("--paper-params", action="store_true",
                   help="with --urdf: use the paper's symbols, not those read off the URDF")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--q", type=float, nargs="+", help="configuration q (m, degrees)")
    group.add_argument("--random", type=int, metavar="N", help="check at N random states")
    p.add_argument("--qd", type=float, nargs="+", help="velocity q̇ (m/s, degrees/s)")
    p.add_argument("--seed", type=int, default=0, help="seed of --random (default: 0)")
    p.set_defaults(run=_run_check)


def add_view_options(p: argparse.ArgumentParser) -> None:
    """--port and --speed (shared by wmm view and wmm simulate --view)."""
    p.add_argument("--port", type=int, default=None,
                   help="web port on 127.0.0.1 (default 7000 or the next free one)")
    p.add_argument("--speed", type=float, default=None,
                   help="playback speed-up over real time (default: the run plays in about "
                        "a minute)")


def _run_view(args: argparse.Namespace) -> int:
    from wmm.viewer.command import run_view

    return run_view(args)


def _register_view(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="replay a finished run, or show a URDF, in the browser")
    p.add_argument("results", nargs="?", help="a results folder written by wmm simulate")
    p.add_argument("--urdf", help="show this URDF at its neutral pose instead")
    p.add_argument("--robot", help="the run's robot: a bundled name or a description TOML "
                   "(default: the paper's robot)")
    add_view_options(p)
    p.set_defaults(run=_run_view)


def _run_sweep(args: argparse.Namespace) -> int:
    """``wmm sweep`` (wmm.sweep.command), with Ctrl-C and SIGTERM as for ``wmm simulate``."""
    from wmm.sweep.command import sweep_command

    with _Signals() as signals:
        return EXIT_CODES.get(sweep_command(args, signals.during_run, signals.stop,
                                            _printer(args.quiet)), 0)


def _positive_count(text: str) -> int:
    if not (text.strip().isdigit() and int(text) > 0):
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {shown(text)}")
    return int(text)


def _register_sweep(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="many runs over axes of a scenario, on a Dask cluster")
    p.add_argument("sweep", help="sweep TOML file (docs/sweeps.md)")
    p.add_argument("--out", required=True,
                   help="output folder: runs.parquet, runs.csv, plots (rerun to resume)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_count,
                       help="worker processes of the local cluster (default: the cores)")
    where.add_argument("--scheduler", help="address of a running Dask scheduler "
                       "(tcp://host:8786) instead of a local cluster")
    p.add_argument("--run-folders", action="store_true", help="also write each run's "
                   "results.npz, results.csv and summary.json into OUT/runs/<run_id>/")
    p.set_defaults(run=_run_sweep)


COMMANDS: list[Register] = [_register_simulate, _register_list, _register_urdf, _register_check,
                            _register_view, _register_sweep, _register_optimize]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        # argparse echoes the offending argument, however long
        raise InputError(shown(message, 300, quoted=False))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand; each takes -v and -q."""
    from importlib.metadata import version

    parser = _Parser(prog="wmm", description="Wheeled mobile manipulators on Pinocchio.")
    parser.add_argument("--version", action="version", version=f"wmm {version('wmm')}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for register in COMMANDS:
        register(sub)
    for command in sub.choices.values():
        loudness = command.add_mutually_exclusive_group()
        loudness.add_argument("-v", "--verbose", action="store_true",
                              help="also print diagnostics (what loading found, ...)")
        loudness.add_argument("-q", "--quiet", action="store_true",
                              help="print only warnings and errors")
    return parser


class _LevelFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return f"wmm {record.levelname.lower()}: {record.getMessage()}"


def configure_logging(verbose: bool, quiet: bool) -> None:
    """wmm's diagnostics on stderr: INFO with -v, WARNING by default, ERROR with -q."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_LevelFormatter())
    _LOG.handlers[:] = [handler]
    _LOG.propagate = False
    _LOG.setLevel(logging.INFO if verbose else logging.ERROR if quiet else logging.WARNING)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: run a subcommand. Exit codes: 0 done; 1 a result file could not be written;
    2 bad input; 130 Ctrl-C, 143 SIGTERM (one line on stderr for each failure)."""
    try:
        args = build_parser().parse_args(argv)
        configure_logging(args.verbose, args.quiet)
        return int(args.run(args))
    except InputError as exc:
        print(f"wmm: error: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:
        print(f"wmm: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        number = signal.SIGTERM if isinstance(exc, _Terminated) else signal.SIGINT
        print(f"wmm: {_STATUS[number]} ({_SIGNAL_NAMES[number]})", file=sys.stderr)
        return EXIT_CODES[_STATUS[number]]


if __name__ == "__main__":
    sys.exit(main())
