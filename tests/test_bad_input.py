"""Hostile and careless input on the command line: one line, exit 2, nothing lost.

Each class of bad input the README's "Bad input" paragraph names is tried through
``wmm.cli.main`` (or a subprocess where a signal is sent): unusable output locations, files that
are not scenarios, runs too long to hold or to finish, corrupt results, a full disk, URDFs the
parser refuses, values too long to echo, ``package://`` references that leave their package,
Ctrl-C and SIGTERM.
"""

from __future__ import annotations

import errno
import json
import os
import re
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import wmm
import wmm.files.atomic
import wmm.run
import wmm.scenario.scenario
import wmm.simulation.budget
from wmm.cli import main
from wmm.errors import InputError, shown
from wmm.files.data import data_dir
from wmm.files.paths import check_output_folder
from wmm.model.description import resolve_urdf, share_dirs
from wmm.run import RESULT_FILES, output_files
from wmm.scenario.scenario import Scenario, load_scenario
from wmm.simulation.budget import ADAPTIVE_RATE, record_bytes, spectral_radius
from wmm.simulation.simulate import ClosedLoop, SimulationOptions, simulate

SHORT = "[simulation]\nt_final = 2.0\nsample_dt = 0.5\n"
TWO_ROOTS = """<robot name="r">
  <link name="a"/><link name="wl"/><link name="wr"/><link name="b"/>
  <joint name="wheel_l" type="continuous"><parent link="a"/><child link="wl"/></joint>
  <joint name="wheel_r" type="continuous"><parent link="a"/><child link="wr"/></joint>
</robot>
"""


def _file(tmp_path: Path, name: str, content: str | bytes) -> str:
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return str(path)


def _one_line(capsys: pytest.CaptureFixture[str], expected: str) -> str:
    captured = capsys.readouterr()
    assert captured.err.startswith("wmm: error: ") and captured.err.count("\n") == 1, captured.err
    assert expected in captured.err, captured.err
    assert "Simulating" not in captured.out  # refused before any work
    return captured.err


# ---- output locations ----------------------------------------------------------------------------

def _unwritable_folders() -> list[object]:
    """A read-only kernel file system (/sys, unwritable even for root), and for other users a
    folder without write permission (root writes there, so it is no case for root)."""
    cases: list[object] = [pytest.param("/sys/wmm-out", "not writable", id="read-only-sys")]
    if os.geteuid() != 0:
        cases.append(pytest.param("locked/out", "not writable", id="read-only-folder"))
    return cases


@pytest.mark.parametrize(("out", "message"), [
    ("a_file", "output folder (--out) a_file is not a folder"),
    ("a_file/sub", "output folder (--out) a_file/sub cannot be created: a_file is not a folder"),
    ("", "no output folder (--out) given (an empty name)"),
    ("dangling/sub", "cannot be created: dangling is a broken symbolic link"),
    ("taken", "output folder (--out) taken: summary.json is a folder; wmm writes a file there"),
    *_unwritable_folders(),
])
def test_unusable_output_folder_is_refused_before_the_run(tmp_path: Path, capsys, monkeypatch,
                                                          out: str, message: str) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("keep me")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "taken" / "summary.json").mkdir(parents=True)
    (tmp_path / "locked").mkdir(mode=0o555)
    scenario = _file(tmp_path, "s.toml", SHORT)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    assert main(["simulate", scenario, "--out", out]) == 2
    _one_line(capsys, message)
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing created or lost
    assert (tmp_path / "a_file").read_text() == "keep me"


def test_the_output_check_leaves_no_trace(tmp_path: Path) -> None:
    existing = tmp_path / "existing"
    existing.mkdir()
    assert check_output_folder(existing, RESULT_FILES) == existing
    assert check_output_folder(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    assert list(existing.iterdir()) == [] and sorted(tmp_path.iterdir()) == [existing]


@pytest.mark.parametrize(("output", "message"), [
    (".", "URDF file (-o) . is a folder; name a file"),
    ("a_file/robot.urdf", "URDF file (-o) a_file/robot.urdf: its folder a_file is not a folder"),
    ("", "no URDF file (-o) given (an empty name)"),
])
def test_unusable_urdf_output_is_refused(tmp_path: Path, capsys, monkeypatch, output: str,
                                         message: str) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("keep me")
    assert main(["urdf", str(data_dir() / "paper_wmm.toml"), "-o", output]) == 2
    _one_line(capsys, message)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


# ---- files that are not scenarios ----------------------------------------------------------------

@pytest.mark.parametrize(("content", "message"), [
    (b"\x00\x01\x02 binary", "not valid TOML"),
    (b"[goal]\nX = [1, 2, \xff\xfe]\n", "not a UTF-8 text file (byte 18)"),
    (b"a = " + b"[" * 100_000 + b"]" * 100_000, "not valid TOML (nested too deeply)"),
    (b"[goal]\nX = " + b"[" * 40 + b"1" + b"]" * 40, "goal.X must have 4 numbers"),
    (b"# padding\n" * 110_000, "larger than 1024 KiB; not a scenario file"),
    (b"[simulation]\nt_final = true\n", "simulation.t_final must be a positive number, got True"),
    (b"[controller]\nK = [true, 1, 1, 1]\n", "controller.K must be numbers, got [True, 1, 1, 1]"),
    (b"[[obstacles]]\nshape = 'sphere'\nsize = true\nposition = [2, 1, 3]\n",
     "obstacles[0].size (sphere) must be numbers, got [True]"),
    (b"[[obstacles]]\nshape = ['sphere']\nsize = 1\nposition = [2, 1, 3]\n",
     "unknown shape ['sphere']"),
    (b"[start]\nfixed = { theta1 = false }\n", "start.fixed.theta1 must be numbers, got False"),
])
def test_files_that_are_not_scenarios(tmp_path: Path, capsys, content: bytes,
                                      message: str) -> None:
    assert main(["simulate", _file(tmp_path, "s.toml", content),
                 "--out", str(tmp_path / "out")]) == 2
    _one_line(capsys, message)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("path", "message"), [
    (".", ".: is a folder, not a scenario file"),
    ("", "no scenario file given (an empty name)"),
    pytest.param("/dev/zero", "/dev/zero: larger than 1024 KiB",
                 marks=pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")),
    pytest.param("/dev/urandom", "/dev/urandom: ",
                 marks=pytest.mark.skipif(not Path("/dev/urandom").exists(),
                                          reason="no /dev/urandom")),
])
def test_scenario_paths_that_are_not_files(tmp_path: Path, capsys, monkeypatch, path: str,
                                           message: str) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", path, "--out", "out"]) == 2
    _one_line(capsys, message)
    assert not (tmp_path / "out").exists()


def test_every_toml_reader_is_strict(tmp_path: Path, capsys) -> None:
    binary = _file(tmp_path, "binary.toml", b"\xff\xfe\x00")
    assert main(["simulate", "--robot", binary, "--out", str(tmp_path / "o")]) == 2
    _one_line(capsys, "binary.toml: not a UTF-8 text file (byte 0); not a robot description")
    assert main(["simulate", "--robot", "", "--out", str(tmp_path / "o")]) == 2
    _one_line(capsys, "no robot (--robot) given (an empty name)")
    assert main(["urdf", binary, "-o", str(tmp_path / "r.urdf")]) == 2
    _one_line(capsys, "binary.toml: not a UTF-8 text file (byte 0); not a parameter file")
    params = (data_dir() / "paper_wmm.toml").read_text().replace(
        'value = 50.0', 'value = true', 1)
    assert main(["urdf", _file(tmp_path, "p.toml", params), "-o", str(tmp_path / "r.urdf")]) == 2
    _one_line(capsys, "symbols.m0.value must be a finite number, got True")
    assert not (tmp_path / "r.urdf").exists() and not (tmp_path / "o").exists()


# ---- values too long to echo ---------------------------------------------------------------------

def test_echoed_values_are_cut(tmp_path: Path, capsys) -> None:
    numbers = ", ".join(["1.5"] * 100_000)
    assert main(["simulate", _file(tmp_path, "s.toml", f"[goal]\nX = [{numbers}]\n")]) == 2
    err = _one_line(capsys, "goal.X must have 4 numbers, got [1.5, 1.5, 1.5, 1.5, 1.5, 1.5, "
                            "...] (100000 items)")
    assert len(err) < 200
    key = "k" * 200_000
    assert main(["simulate", _file(tmp_path, "k.toml", f"[goal]\n{key} = 1\n")]) == 2
    err = _one_line(capsys, "(200000 characters)")
    assert len(err) < 300 and "unknown key goal.kkkk" in err
    assert main(["simulate", "--port", "9" * 1_000_000]) == 2
    err = _one_line(capsys, "argument --port: invalid int value")
    assert len(err) < 400


def test_shown() -> None:
    assert shown("euler") == "'euler'" and shown("euler", quoted=False) == "euler"
    assert shown([1, 2, 3]) == "[1, 2, 3]" and shown(True) == "True"
    long = shown(list(range(10**6)))
    assert long == "[0, 1, 2, 3, 4, 5, ...] (1000000 items)"
    cut = shown("x" * 10**6, width=40)
    assert cut.endswith("(1000000 characters)") and len(cut) < 70
    assert "\n" not in shown("two\nlines")
    nested: list[object] = []
    inner = nested
    for _ in range(10_000):
        inner.append([])
        inner = inner[0]  # type: ignore[assignment]
    assert shown(nested) == "[[[[...]]]]"


# ---- budgets -------------------------------------------------------------------------------------

@pytest.mark.parametrize(("simulation", "message"), [
    ("t_final = 1e300", "t_final / sample_dt = 2e+301 samples, more than the 1e+09"),
    ("t_final = 1e7\nsample_dt = 0.005", "t_final / sample_dt = 2e+09 samples"),
    ("t_final = 1e300\nsample_dt = 1e299", "DOP853's steps over t_final = 1e+300 s"),
    ("method = 'RK45'\nt_final = 1e10\nsample_dt = 1e9", "RK45's steps over t_final = 1e+10 s"),
    ("method = 'rk4'\nt_final = 1e7", "t_final / rk4_step = 2e+09 RK4 steps take about 8e+09 "
                                      "evaluations"),
    ("t_final = 10.0\nsample_dt = 20.0", "simulation.sample_dt = 20 s is longer than t_final = "
                                          "10 s: only the start would be recorded"),
    ("sample_dt = 1000.0", "sample_dt = 1000 s is longer than t_final = 700 s"),
])
def test_runs_too_long_are_refused_with_the_numbers(tmp_path: Path, capsys, simulation: str,
                                                    message: str) -> None:
    assert main(["simulate", _file(tmp_path, "s.toml", f"[simulation]\n{simulation}\n"),
                 "--out", str(tmp_path / "out")]) == 2
    _one_line(capsys, message)
    assert not (tmp_path / "out").exists()


def test_runs_beyond_the_available_memory_are_refused(tmp_path: Path, capsys,
                                                      monkeypatch) -> None:
    monkeypatch.setattr(wmm.simulation.budget, "available_memory", lambda: 10**9)
    text = "[simulation]\nt_final = 1e5\nsample_dt = 0.01\n"  # 1e7 samples of 23 numbers
    assert main(["simulate", _file(tmp_path, "s.toml", text), "--out", str(tmp_path)]) == 2
    _one_line(capsys, f"1e+07 samples (t_final / sample_dt) of 23 numbers need about "
                      f"{record_bytes(10**7 + 1, 23) / 1e9:.3g} GB of memory, more than the 1 GB "
                      "available")


def test_the_memory_estimate_bounds_what_a_run_holds(robot: wmm.Robot) -> None:
    """Measured by tracemalloc: the arrays returned (8 bytes a number) ≤ the peak ≤ estimate."""
    scenario = load_scenario(None, robot)
    options = SimulationOptions(t_final=20.0, sample_dt=0.002)
    simulate(robot, scenario.apf(), scenario.start_configuration(robot),  # compile (numba) first:
             options=SimulationOptions(t_final=0.1))  # a one-time cost, not the run's memory
    tracemalloc.start()
    result = simulate(robot, scenario.apf(), scenario.start_configuration(robot),
                      options=options)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    samples, floats = len(result.arrays["t"]), sum(a[0].size for a in result.arrays.values())
    assert samples == options.sample_count == 10_001
    assert 8 * floats * samples < peak < record_bytes(samples, floats)


def test_the_evaluation_estimate_on_a_long_run(robot: wmm.Robot) -> None:
    """t_final ρ ADAPTIVE_RATE, with ρ at the start, against the run's own count (DOP853,
    2e4 s): above it, within a factor 2."""
    scenario = load_scenario(None, robot)
    q0 = scenario.start_configuration(robot)
    loop = ClosedLoop(robot, scenario.apf())
    rho = spectral_radius(lambda y: loop(0.0, y), np.concatenate((q0, np.zeros(4))))
    result = simulate(robot, scenario.apf(), q0,
                      options=SimulationOptions(t_final=2e4, sample_dt=100.0))
    estimate = 2e4 * rho * ADAPTIVE_RATE["DOP853"]
    assert result.status == "completed"
    assert result.rhs_evaluations < estimate < 2 * result.rhs_evaluations


# ---- wmm view on broken results ------------------------------------------------------------------

@pytest.fixture(scope="module")
def finished_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run") / "out"
    scenario = tmp_path_factory.mktemp("scenario") / "s.toml"
    scenario.write_text(SHORT)
    assert main(["simulate", str(scenario), "--out", str(out), "--no-replay"]) == 0
    return out


def _npz_truncated(folder: Path) -> None:
    data = (folder / "results.npz").read_bytes()
    (folder / "results.npz").write_bytes(data[: len(data) // 2])


def _npz_corrupt(folder: Path) -> None:
    data = bytearray((folder / "results.npz").read_bytes())
    data[200:400] = b"x" * 200
    (folder / "results.npz").write_bytes(bytes(data))


def _npz_without_q(folder: Path) -> None:
    np.savez(folder / "results.npz", t=np.zeros(3))


def _q_of_the_wrong_shape(folder: Path) -> None:
    np.savez(folder / "results.npz", t=np.zeros(3), q=np.zeros(3))


def _summary_not_a_table(folder: Path) -> None:
    (folder / "summary.json").write_text("[1, 2]")


@pytest.mark.parametrize(("damage", "message"), [
    (_npz_truncated, "not a finished wmm run (File is not a zip file)"),
    (_npz_corrupt, "not a finished wmm run (Bad CRC-32"),
    (_npz_without_q, "not a finished wmm run ('q is not a file in the archive')"),
    (_q_of_the_wrong_shape, "not a finished wmm run (t (3,), q (3,), goal_X (4,)"),
    (_summary_not_a_table, "not a finished wmm run (list indices must be integers"),
])
def test_view_of_broken_results(finished_run: Path, tmp_path: Path, capsys, damage,
                                message: str) -> None:
    folder = tmp_path / "copy"
    folder.mkdir()
    for name in ("results.npz", "summary.json"):
        (folder / name).write_bytes((finished_run / name).read_bytes())
    damage(folder)
    assert main(["view", str(folder)]) == 2
    _one_line(capsys, f"{folder}: {message}")


def test_view_with_an_empty_robot_name(finished_run: Path, capsys) -> None:
    assert main(["view", str(finished_run), "--robot", ""]) == 2
    _one_line(capsys, "no robot (--robot) given (an empty name)")


# ---- a full disk ---------------------------------------------------------------------------------

def test_a_full_disk_is_one_line_and_keeps_the_previous_files(finished_run: Path, tmp_path: Path,
                                                              capsys, monkeypatch) -> None:
    out = tmp_path / "out"
    out.mkdir()
    for name in RESULT_FILES:
        (out / name).write_bytes((finished_run / name).read_bytes())
    previous = {name: (out / name).read_bytes() for name in RESULT_FILES}
    failing = RESULT_FILES.index("task.png") + 1  # files are written (and synced) in this order
    calls = []
    real_fsync = os.fsync

    def full_disk(fd: int) -> None:
        calls.append(fd)
        if len(calls) == failing:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    monkeypatch.setattr(wmm.files.atomic.os, "fsync", full_disk)
    longer = _file(tmp_path, "s.toml", "[simulation]\nt_final = 3.0\nsample_dt = 0.5\n")
    assert main(["simulate", longer, "--out", str(out), "--no-replay"]) == 1
    err = capsys.readouterr().err
    assert err == (f"wmm: error: could not write {out / 'task.png'} (No space left on device): "
                   "no half-written file was left, its previous version (if any) is intact; "
                   "written before it: results.npz, results.csv, summary.json, wheel_torques.png, "
                   "link_torques.png, the other files are untouched\n")
    assert json.loads((out / "summary.json").read_text())["t_end"] == 3.0  # the new run
    for name in RESULT_FILES[failing - 1:]:
        assert (out / name).read_bytes() == previous[name], name
    assert sorted(p.name for p in out.iterdir()) == sorted(RESULT_FILES)  # no .tmp left


@pytest.fixture
def tiny_tmpfs(tmp_path: Path):
    """A 64 KiB tmpfs (root only): a real disk that fills up."""
    mount = tmp_path / "tiny"
    mount.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs",
                                            str(mount)], capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def test_a_really_full_disk(tiny_tmpfs: Path, tmp_path: Path, capsys) -> None:
    out = tiny_tmpfs / "out"
    assert main(["simulate", _file(tmp_path, "s.toml", SHORT), "--out", str(out),
                 "--no-replay"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"wmm: error: could not write {out}/") and err.count("\n") == 1
    assert "(No space left on device): no half-written file was left" in err
    failed = err.split(f"could not write {out}/")[1].split(" ")[0]
    written = sorted(p.name for p in out.iterdir())
    assert written == sorted(RESULT_FILES[:RESULT_FILES.index(failed)])  # and no .tmp file


# ---- URDFs the parser refuses, package:// --------------------------------------------------------

def test_the_urdf_parsers_own_message_is_the_cause(tmp_path: Path, capfd) -> None:
    urdf = _file(tmp_path, "two_roots.urdf", TWO_ROOTS)
    description = _file(tmp_path, "robot.toml", '[robot]\nurdf = "two_roots.urdf"\n'
                                                'ee_frame = "b"\n')
    cause = "malformed URDF (Failed to find root link: Two root links found: [a] and [b])"
    for argv in (["check", "--urdf", urdf], ["view", "--urdf", urdf],
                 ["simulate", "--robot", description, "--out", str(tmp_path / "out")]):
        assert main(argv) == 2
        err = capfd.readouterr().err  # the file descriptor 2, where urdfdom writes
        assert err.count("\n") == 1 and err.startswith("wmm: error: ") and cause in err, err
    bogus = _file(tmp_path, "bogus.urdf", TWO_ROOTS.replace(
        "</robot>", '<joint name="j" type="bogus"><parent link="a"/><child link="b"/></joint>'
                    "</robot>"))
    assert main(["check", "--urdf", bogus]) == 2
    err = capfd.readouterr().err
    assert err == (f"wmm: error: {bogus}: malformed URDF (Joint [j] has no known type [bogus]; "
                   "joint xml is not initialized correctly)\n")


@pytest.mark.parametrize(("argv", "message"), [
    (["check", "--urdf", ""], "no URDF file given (an empty name)"),
    (["view", "--urdf", ""], "no URDF file (--urdf) given (an empty name)"),
    (["view", "--urdf", "."], ".: is a folder, not a URDF file"),
    (["view", ""], "no results folder given (an empty name)"),
])
def test_empty_and_folder_names_elsewhere(capsys, argv: list[str], message: str) -> None:
    assert main(argv) == 2
    _one_line(capsys, message)


@pytest.mark.parametrize("reference", [
    "package://example-robot-data/../../../etc/passwd",
    "package://example-robot-data/robots/../../..",
    "package://../etc/passwd",
    "package:///etc/passwd",
])
def test_package_references_stay_in_their_package(tmp_path: Path, capsys, reference: str) -> None:
    description = _file(tmp_path, "robot.toml", f'[robot]\nurdf = "{reference}"\n'
                                                'ee_frame = "ee"\n')
    assert main(["simulate", "--robot", description, "--out", str(tmp_path / "out")]) == 2
    _one_line(capsys, f"{reference}: a package:// reference must name a file inside its package")


@pytest.mark.skipif(not share_dirs(), reason="example-robot-data is not installed")
def test_a_package_reference_may_step_back_inside_its_package() -> None:
    inside = "package://example-robot-data/robots/../robots/tiago_description/robots/tiago.urdf"
    assert resolve_urdf(inside, Path(".")) == (
        share_dirs()[0] / "example-robot-data/robots/tiago_description/robots/tiago.urdf")
    with pytest.raises(InputError, match="not found"):
        resolve_urdf("package://example-robot-data/robots/nothere.urdf", Path("."))


# ---- Ctrl-C and SIGTERM --------------------------------------------------------------------------

class _Signalling:
    """Wraps the run's controller: sends ``signum`` to this process at its ``at``-th torque."""

    def __init__(self, inner, at: int, signum: int):
        self.inner, self.at, self.signum, self.calls = inner, at, signum, 0

    def torque(self, robot, terms):
        self.calls += 1
        if self.calls == self.at:
            os.kill(os.getpid(), self.signum)
        return self.inner.torque(robot, terms)

    def lyapunov(self, terms):
        return self.inner.lyapunov(terms)

    def error(self, X):
        return self.inner.error(X)


def _signal_during_run_and_writes(monkeypatch, signum: int) -> None:
    controller_of = Scenario.controller

    def signalling_controller(scenario, robot):
        return _Signalling(controller_of(scenario, robot), 2000, signum)

    write_plots = wmm.run.write_plots

    def interrupted_writing(*args, **kwargs):  # a second signal while the files are written
        os.kill(os.getpid(), signum)
        return write_plots(*args, **kwargs)

    monkeypatch.setattr(Scenario, "controller", signalling_controller)
    monkeypatch.setattr(wmm.run, "write_plots", interrupted_writing)


def _assert_complete_folder(out: Path, status: str, t_final: float, sample_dt: float) -> None:
    assert sorted(p.name for p in out.iterdir()) == sorted(output_files())
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == status and 0 < summary["t_end"] < t_final
    with np.load(out / "results.npz") as npz:
        t = npz["t"]
        assert all(len(npz[name]) == len(t) for name in npz.files)
    assert t[-1] == summary["t_end"]
    np.testing.assert_allclose(t, np.arange(len(t)) * sample_dt, rtol=0, atol=1e-9)
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == len(t) + 1


@pytest.mark.parametrize(("signum", "status", "code", "name"), [
    (signal.SIGINT, "interrupted", 130, "Ctrl-C"), (signal.SIGTERM, "terminated", 143, "SIGTERM")])
def test_a_signal_stops_the_run_and_every_file_is_written(tmp_path: Path, capfd, monkeypatch,
                                                          signum: int, status: str, code: int,
                                                          name: str) -> None:
    _signal_during_run_and_writes(monkeypatch, signum)
    out = tmp_path / "out"
    scenario = _file(tmp_path, "s.toml", "[simulation]\nt_final = 700.0\nsample_dt = 0.5\n")
    handlers = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert main(["simulate", scenario, "--out", str(out)]) == code
    captured = capfd.readouterr()  # the handler writes to the file descriptor
    assert "Traceback" not in captured.err
    assert captured.err.splitlines() == [f"wmm: {name}: stopping once every result file is "
                                         "written"] * 2
    assert re.search(rf"^  run +{status}: ", captured.out, flags=re.M)  # the summary line
    _assert_complete_folder(out, status, 700.0, 0.5)
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == handlers


def test_a_signal_before_the_run_stops_at_once(tmp_path: Path, capsys, monkeypatch) -> None:
    load = wmm.scenario.scenario.load_scenario

    def interrupted_load(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)
        return load(*args, **kwargs)

    monkeypatch.setattr(wmm.scenario.scenario, "load_scenario", interrupted_load)
    assert main(["simulate", "--out", str(tmp_path / "out")]) == 130
    assert capsys.readouterr().err == "wmm: interrupted (Ctrl-C)\n"
    assert not (tmp_path / "out").exists()


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_sigterm_on_the_command_line_keeps_every_sample(tmp_path: Path) -> None:
    """``python -m wmm.cli simulate`` with a long t_final, SIGTERM once it has simulated for a
    CPU-second: exit 143, every file written, status 'terminated', samples up to then."""
    scenario = _file(tmp_path, "long.toml", "[simulation]\nt_final = 1e5\nsample_dt = 0.5\n")
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(Path(wmm.__file__).parents[1]), os.environ.get("PYTHONPATH", "")])}
    with (tmp_path / "stderr").open("w") as stderr:
        process = subprocess.Popen([sys.executable, "-m", "wmm.cli", "simulate", scenario,
                                    "--out", str(out)], stdout=subprocess.PIPE, stderr=stderr,
                                   text=True, env=env)
        try:
            assert process.stdout is not None
            for line in process.stdout:
                if line.startswith("Simulating"):
                    break
            started = _cpu_seconds(process.pid)
            while _cpu_seconds(process.pid) < started + 1.0:
                assert process.poll() is None, "the run ended before it was signalled"
                time.sleep(0.05)
            process.send_signal(signal.SIGTERM)
            output = process.stdout.read()
            assert process.wait(timeout=300) == 143
        finally:
            if process.poll() is None:
                process.kill()
    errors = (tmp_path / "stderr").read_text()
    assert "Traceback" not in errors
    assert errors.splitlines() == ["wmm: SIGTERM: stopping once every result file is written"]
    assert "terminated: terminated by a signal (SIGTERM)" in output
    _assert_complete_folder(out, "terminated", 1e5, 0.5)
