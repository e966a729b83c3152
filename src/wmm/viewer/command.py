"""The viewer on the command line: ``wmm view`` and ``wmm simulate --view``.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from wmm.errors import InputError
from wmm.files.paths import given_path
from wmm.model.description import parse_xml
from wmm.model.robot import Robot
from wmm.model.urdf_parser import urdf_parsing
from wmm.viewer.live import LiveViewer
from wmm.viewer.scene import RobotScene, Shape, Trajectory
from wmm.viewer.server import MeshcatServer


def urdf_scene(path: str | Path, port: int | None = None) -> tuple[MeshcatServer, RobotScene]:
    """A URDF (any robot, no base description needed) at its neutral pose on a live server."""
    path = given_path(path, "URDF file (--urdf)")
    parse_xml(path)  # a readable, well-formed XML file, else an InputError saying so
    with urdf_parsing(path):
        model, _, visual = pin.buildModelsFromUrdf(str(path), str(path.parent))
    server = MeshcatServer(port)
    scene = RobotScene(model, visual, server.visualizer)
    scene.draw(pin.neutral(model))
    return server, scene


def announce(url: str, note: str | None) -> None:
    """Tell the user where the viewer is (and why its port is not the one asked for)."""
    if note:
        print(f"meshcat viewer: {note}", flush=True)
    print(f"meshcat viewer: open {url} in a browser", flush=True)


PLAYBACK_SECONDS = 60.0
"""Without --speed, a run plays in about this long (never slower than real time)."""


def playback_speed(speed: float | None, duration: float) -> float:
    """--speed if given, else the speed-up that plays ``duration`` s in about a minute."""
    return speed if speed is not None else max(1.0, duration / PLAYBACK_SECONDS)


def wait_for_ctrl_c() -> None:
    """Keep the server up for the browser until Ctrl-C — on a terminal only (a script or a
    pipe gets its prompt back)."""
    if not sys.stdin.isatty():
        return
    print("meshcat viewer: serving until Ctrl-C", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        while True:
            time.sleep(3600)


def run_view(args: Any) -> int:
    """``wmm view``: replay a finished run live, or show a URDF at its neutral pose."""
    from wmm.model.robot import load_paper_robot

    if (args.results is None) == (args.urdf is None):
        raise InputError("wmm view needs a results folder or --urdf FILE (not both)")
    if args.urdf is not None:
        server, _ = urdf_scene(args.urdf, args.port)
        announce(server.url, server.note)
        wait_for_ctrl_c()
        server.close()
        return 0
    run = Trajectory.load(args.results)
    robot = Robot.from_config(args.robot) if args.robot is not None else load_paper_robot()
    if run.q.shape[1] != robot.nq:
        raise InputError(f"{args.results}: q has {run.q.shape[1]} columns but the robot has "
                         f"{robot.nq} joints (use --robot)")
    viewer = LiveViewer(robot, run.q[0], run.goal, recorded_contact(args.results, robot, run.q),
                        port=args.port,
                        speed=playback_speed(args.speed, float(run.t[-1] - run.t[0])))
    announce(viewer.url, viewer.note)
    try:
        viewer.replay(run)
        wait_for_ctrl_c()
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
    return 0


def recorded_contact(folder: str | Path, robot: Robot, q: np.ndarray) -> list[Shape]:
    """The support polygon and the ZMP of a finished run (its results.npz's ``zmp``; none for
    a run without it, wmm.viewer.contact)."""
    from wmm.viewer.contact import contact_shapes

    with np.load(Path(folder) / "results.npz", allow_pickle=False) as arrays:
        zmp = arrays["zmp"] if "zmp" in arrays.files else None
    if zmp is None or zmp.shape != (len(q), 2):
        return []
    return contact_shapes(robot, {"q": q, "zmp": zmp})


def live_from_args(args: Any, robot: Robot, q0: np.ndarray, goal: np.ndarray, duration: float,
                   shapes: Iterable[Shape] = ()) -> LiveViewer | None:
    """``wmm simulate --view [--port N] [--speed X]``: the live viewer, started before a run of
    ``duration`` s (played in about a minute without --speed)."""
    if not args.view:
        if args.port is not None or args.speed is not None:
            raise InputError("--port and --speed need --view")
        return None
    viewer = LiveViewer(robot, q0, goal, shapes, port=args.port,
                        speed=playback_speed(args.speed, duration))
    announce(viewer.url, viewer.note)
    print(f"meshcat viewer: playing at {viewer.speed:.3g}x real time", flush=True)
    return viewer


def close_live(viewer: LiveViewer | None, final_q: np.ndarray | None = None,
               keep_open: bool = False) -> None:
    """Show ``final_q`` (the last sample, which frame skipping may have dropped), keep serving
    until Ctrl-C if asked (on a terminal), then close the live view, if any. Results on disk
    are untouched."""
    if viewer is None:
        return
    try:
        if final_q is not None:
            viewer.show(final_q)
        if keep_open:
            wait_for_ctrl_c()
    finally:
        viewer.close()
