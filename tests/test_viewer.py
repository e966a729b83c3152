"""wmm.viewer without a browser: ports, localhost binding, the replay schedule and file, pacing,
shapes, and the command line's checks."""

from __future__ import annotations

import re
import socket

import numpy as np
import pytest

from wmm import InputError, load_paper_robot
from wmm import viewer as wv
from wmm.cli import main
from wmm.viewer import live, replay
from wmm.viewer import server as ms
from wmm.viewer.scene import RobotScene


@pytest.fixture(scope="module")
def robot():
    return load_paper_robot()


def listening_addresses(port: int) -> set[str]:
    """Local addresses of the IPv4/IPv6 sockets listening on ``port`` (from /proc/net)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                address, hex_port = local.split(":")
                if state == "0A" and int(hex_port, 16) == port:  # 0A = LISTEN
                    found.add(address)
    return found


def test_server_listens_on_localhost_only():
    with ms.MeshcatServer(port=0) as server:
        assert listening_addresses(server.port) == {"0100007F"}  # 127.0.0.1, nothing else
        zmq_url = server.visualizer.window.zmq_url
        assert re.fullmatch(r"tcp://127\.0\.0\.1:\d+", zmq_url)
        assert listening_addresses(int(zmq_url.rsplit(":", 1)[1])) == {"0100007F"}
        assert server.url == f"http://127.0.0.1:{server.port}/static/"


def test_taken_port_is_an_error_or_the_next_free_one(monkeypatch):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(InputError, match=f"port {port} on 127.0.0.1 is taken"):
            ms.choose_port(port)
        monkeypatch.setattr(ms, "DEFAULT_PORT", port)
        chosen, note = ms.choose_port(None)
    assert chosen > port and note == f"port {port} is taken; using port {chosen}"
    with pytest.raises(InputError, match="between 1 and 65535"):
        ms.choose_port(70000)


def test_replay_schedule():
    t = np.arange(0.0, 700.0 + 0.025, 0.05)
    indices, speed = replay.replay_schedule(t)
    assert speed == pytest.approx(700.0 / 45.0, rel=1e-12)
    assert len(indices) == 45 * 30 + 1 and indices[0] == 0 and indices[-1] == len(t) - 1
    assert np.all(np.diff(indices) > 0)
    short = np.arange(0.0, 20.0 + 0.025, 0.05)
    indices, speed = replay.replay_schedule(short)
    assert speed == 1.0  # short runs play in real time: frame k shows the sample nearest k/30 s
    np.testing.assert_array_equal(indices, np.rint(np.arange(601) / 30 / 0.05))


def test_replay_html_is_self_contained_and_small(robot, tmp_path):
    """The whole paper run's length (700 s at 20 samples/s), on a synthetic path."""
    t = np.arange(0.0, 700.0 + 0.025, 0.05)
    q0, q1 = np.array([0.0, 0.0, 0.0, 0.0, 0.3]), np.array([3.0, 2.0, 0.5, 1.5, 0.8])
    q = q0 + (t / t[-1])[:, None] * (q1 - q0)
    path = wv.write_replay(tmp_path, robot, wv.Trajectory(t, q, np.array([3, 3.463, 3, 0.5])))
    html = path.read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["replay.html"]  # no temporary left
    assert 1e6 < len(html) < 3.5e6
    assert "new MeshCat.Viewer" in html and "viewer.connect(" not in html  # JS inlined, no socket
    assert html.count('fetch("data:application/octet-binary;base64,') > 200  # scene inlined
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", html)
    urls = set(re.findall(r"(?:https?:)?//[a-zA-Z0-9.-]+\.[a-z]{2,}/[^\s\"')]*", html))
    assert all("w3.org" in url or "github.com" in url for url in urls), urls  # no fetches


def test_live_pacing_follows_the_simulation_clock(robot, monkeypatch):
    clock = {"now": 100.0}
    monkeypatch.setattr(live.time, "monotonic", lambda: clock["now"])
    monkeypatch.setattr(live.time, "sleep", lambda s: clock.__setitem__("now", clock["now"] + s))
    viewer = wv.LiveViewer(robot, np.zeros(5), speed=2.0)
    shown = []
    monkeypatch.setattr(viewer, "show", lambda q: shown.append(clock["now"]))
    samples = np.arange(0.0, 10.0 + 1e-9, 0.01)  # 100 samples/s of simulation, played at 2x
    try:
        for t in samples:
            viewer(float(t), np.zeros(5))
    finally:
        viewer.close()
    due = 100.0 + samples / 2.0
    # every frame is drawn exactly when its sample is due, at most 30 per second, to the end
    assert np.all(np.min(np.abs(np.array(shown)[:, None] - due[None, :]), axis=1) < 1e-9)
    assert np.all(np.diff(shown) >= 1 / 30 - 1e-9)
    assert shown[0] == 100.0 and shown[-1] > 105.0 - 1 / 30 - 1e-9


def test_shapes_are_checked_and_drawn(robot):
    with pytest.raises(InputError, match="unknown kind 'cone'"):
        wv.Shape("c", "cone", (1.0,), np.eye(4))
    with pytest.raises(InputError, match="a box needs 3 positive"):
        wv.Shape("b", "box", (1.0, 2.0), np.eye(4))
    with pytest.raises(InputError, match="poses must be"):
        wv.Shape("s", "sphere", (0.3,), np.full((4, 4), np.nan))
    moving = wv.Shape("s", "sphere", (0.3,), np.stack([np.eye(4)] * 3))
    moving.poses[:, 0, 3] = [0.0, 1.0, 2.0]
    assert moving.pose(1)[0, 3] == 1.0 and moving.pose(10)[0, 3] == 2.0
    with ms.MeshcatServer(port=0) as server:
        scene = RobotScene.of(robot, server.visualizer)
        scene.draw(np.zeros(5), shapes=[moving, wv.Shape("pole", "cylinder", (0.1, 2.0),
                                                         np.eye(4))])
        html = server.visualizer.static_html()
    assert html.count("fetch(") > 10


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--port", "7000"], "--port and --speed need --view"),
    (["view"], "needs a results folder or --urdf"),
    (["view", "/nonexistent"], "not a finished wmm run"),
    (["view", "--urdf", "/nonexistent.urdf"], "no such URDF file"),
])
def test_cli_rejects_bad_viewer_input(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_the_live_view_draws_a_planned_runs_path(robot, tmp_path):
    """run_scenario hands a planned run's path to ``on_plan`` before it starts — the same path
    replay.html draws — and LiveViewer.draw_plan puts it in the scene (the plan node's lines)."""
    from wmm.run import run_scenario
    from wmm.scenario.scenario import parse_scenario

    scenario = parse_scenario({
        "goal": {"X": [3.0, 1.0, 3.0, 20.0]}, "planner": {"method": "plan"},
        "simulation": {"t_final": 2.0, "method": "rk4", "rk4_step": 0.01, "sample_dt": 0.1}},
        robot)
    drawn = []
    viewer = wv.LiveViewer(robot, scenario.start_configuration(robot))
    try:
        objects = viewer.server.visualizer.static_html().count("fetch(")  # one per object
        run = run_scenario(robot, scenario, tmp_path / "out", replay=False,
                           on_plan=lambda plan: (drawn.append(plan), viewer.draw_plan(plan)))
        added = viewer.server.visualizer.static_html().count("fetch(") - objects
    finally:
        viewer.close()
    assert len(drawn) == 1 and run.summary["plan"]["path_points"] == len(drawn[0])
    np.testing.assert_allclose(drawn[0][0], scenario.start_configuration(robot), atol=1e-9)
    assert added == 2  # the end effector's and the base's planned paths
