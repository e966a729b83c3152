"""The ``wmm`` command line.

    wmm simulate [SCENARIO.toml] [--out DIR]     run a scenario (default: the paper's §5)
                 [--robot NAME|FILE.toml]     on a described robot (default: the paper's)
    wmm urdf PARAMS.toml -o FILE.urdf            generate the paper robot's URDF
    wmm check [--urdf FILE] [--q ...] [--qd ...] Pinocchio vs the paper vs SymPy
    wmm view [RESULTS_DIR | --urdf FILE]         replay a run / show a URDF in the browser

Bad input (unknown key, NaN, malformed file, unreachable goal, singular start, unusable output
folder, a run too long to hold, ...) prints one line ``wmm: error: ...`` and exits with code 2,
before any work starts. A result file that cannot be written (a full disk): one line, exit 1.
Ctrl-C or SIGTERM during ``wmm simulate`` stops the run, writes every file and exits with 130
or 143 (see _Signals); before the run, they stop the command at once (same codes).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Any

from wmm.errors import InputError, OutputError, shown

Register = Callable[[Any], None]
"""Adds one subcommand to the parser's subparsers (``sub.add_parser(...)``)."""


class _ProgressBar:
    """A one-line progress bar on stderr, shown only on a terminal."""

    def __init__(self, enabled: bool):
        self.enabled, self._last = enabled, 0.0

    def __call__(self, t: float, t_final: float) -> None:
        now = time.monotonic()
        if not self.enabled or (now - self._last < 0.1 and t < t_final):
            return
        self._last = now
        done = int(30 * t / t_final)
        sys.stderr.write(f"\r  [{'#' * done}{'.' * (30 - done)}] t = {t:8.2f} / {t_final:g} s")
        if t >= t_final:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _paragraph(summary: dict, out: Path) -> str:
    reached = summary["time_to_goal_s"]
    tol_cm = 100 * summary["goal_tolerance_m"]
    goal = (f"reached the goal within {tol_cm:g} cm at t = {reached:.1f} s" if reached is not None
            else f"did not stay within {tol_cm:g} cm of the goal")
    passages = summary["singularity_passages"]
    crossed = sum(p["crossed"] for p in passages)
    tau = ", ".join(f"{name} {value:.1f}" for name, value in summary["max_abs_tau"].items())
    increase = summary["max_lyapunov_increase"]
    rise = ("The Lyapunov function never increased between samples" if increase <= 0 else
            f"The Lyapunov function rose by at most {increase:.2e} between samples")
    return (
        f"{summary['message'].capitalize()} ({summary['status']}). The end effector {goal}; "
        f"final position error {summary['final_position_error_m']:.2e} m. "
        f"Peak |torque| (N m): {tau}. {rise}; the rolling-constraint "
        f"residual stayed below {summary['max_constraint_residual']:.1e} m/s. "
        f"{len(passages)} passage(s) near a singularity ({crossed} crossing det J = 0). "
        f"{summary['rhs_evaluations']} right-hand-side evaluations in "
        f"{summary['wall_time_s']:.1f} s. Results in {out}/."
    )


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
    from wmm.model.robot import Robot, load_paper_robot
    from wmm.run import output_files, run_scenario
    from wmm.scenario.scenario import load_scenario
    from wmm.simulation.singularity import SingularityPassage
    from wmm.viewer.command import close_live, live_from_args
    from wmm.viewer.obstacles import obstacle_shapes

    check_output_folder(args.out, output_files(not args.no_replay), "output folder (--out)")
    robot = Robot.from_config(args.robot) if args.robot is not None else load_paper_robot()
    for note in robot.notes:
        print(f"robot: {note}")
    scenario = load_scenario(args.scenario, robot)
    q0 = scenario.start_configuration(robot)
    viewer = live_from_args(args, robot, q0, scenario.goal_X,
                            obstacle_shapes(scenario.world, scenario.options.sample_times()))
    print(f"Simulating {scenario.source} for {scenario.options.t_final:g} s "
          f"({scenario.options.method}) ...", flush=True)
    try:
        with signals.during_run():
            run = run_scenario(robot, scenario, args.out, replay=not args.no_replay,
                               progress=_ProgressBar(sys.stderr.isatty()), on_sample=viewer,
                               stop=signals.stop)
    except BaseException:
        close_live(viewer)
        raise
    stopped = run.result.status in EXIT_CODES  # by a signal: close without a last pose
    close_live(viewer, None if stopped else run.result.arrays["q"][-1])
    summary = run.summary
    if run.replay is not None:
        print(f"Replay: {run.replay} (open it in a browser; it plays offline).")
    print(_paragraph(summary, Path(args.out)))
    print(f"Peak constraint force |λ| = {summary['max_abs']['lam']:.1f} N: the tyres' lateral "
          "force (and rolling forces, for wheels as joints; lateral_force.png).")
    if scenario.world.obstacles:
        print(f"Obstacles ({scenario.planner.method}): outcome {summary['outcome']}, minimum "
              f"clearance {summary['min_clearance_m']:.3f} m.")
    if "limits" in summary:
        report = summary["limits"]
        print(f"Limits: worst excess {max(report['max_violation'].values()):.1e}; QP active in "
              f"{report['qp']['solves']} of {report['qp']['evaluations']} evaluations, slack "
              f"needed in {report['qp']['slack_evaluations']} (summary.json 'limits').")
    for passage in summary["singularity_passages"]:
        print("  " + SingularityPassage(**passage).describe(robot.joint_names))
    return EXIT_CODES.get(run.result.status, 0)


def run_urdf(args: argparse.Namespace) -> int:
    """``wmm urdf``: generate the paper robot's URDF from a parameter file."""
    from wmm.files.paths import check_output_file
    from wmm.model.urdfgen import write_paper_urdf

    check_output_file(args.output, "URDF file (-o)")
    print(f"wrote {write_paper_urdf(args.params, args.output)}")
    return 0


def _register_simulate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="simulate a scenario (default: the paper's)")
    p.add_argument("scenario", nargs="?", help="scenario TOML file (default: the paper's §5)")
    p.add_argument("--out", default="results", help="output folder (default: results)")
    p.add_argument("--robot", help="a bundled robot (tiago, paper) or a description TOML "
                   "(wmm.model.description; default: the paper's robot)")
    p.add_argument("--view", action="store_true", help="watch the run live in the browser")
    p.add_argument("--port", type=int, help="viewer web port on 127.0.0.1 (default 7000 or free)")
    p.add_argument("--speed", type=float, help="live playback speed-up (default 1: real time)")
    p.add_argument("--no-replay", action="store_true", help="do not write replay.html")
    p.set_defaults(run=run_simulate)


def _register_urdf(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("urdf", help="generate the paper robot's URDF from a parameter file")
    p.add_argument("params", help="parameter TOML file, e.g. urdf/paper_wmm.toml")
    p.add_argument("-o", "--output", required=True, help="URDF file to write")
    p.set_defaults(run=run_urdf)


def _register_check(sub: argparse._SubParsersAction) -> None:
    from wmm.verification.check import register

    register(sub)


def _register_view(sub: argparse._SubParsersAction) -> None:
    from wmm.viewer.command import register

    register(sub)


COMMANDS: list[Register] = [_register_simulate, _register_urdf, _register_check, _register_view]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        # argparse echoes the offending argument, however long
        raise InputError(shown(message, 300, quoted=False))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = _Parser(prog="wmm", description="Wheeled mobile manipulators on Pinocchio.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for register in COMMANDS:
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: run a subcommand. Exit codes: 0 done; 1 a result file could not be written;
    2 bad input; 130 Ctrl-C, 143 SIGTERM (one line on stderr for each failure)."""
    try:
        args = build_parser().parse_args(argv)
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
