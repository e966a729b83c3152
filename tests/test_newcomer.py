"""The newcomer's first hour (issue 11 part 2): what a first user types works and explains itself.

Truth comes from the things themselves: the bundled files on disk, the shapes of the arrays,
the Robot's own joint types, the summary the run wrote; no output is compared to a stored copy.
"""

from __future__ import annotations

import json
import subprocess
import sys
from importlib import resources
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

import wmm
from wmm.cli import main
from wmm.control.limits import LimitedController
from wmm.control.obstacle_apf import ObstacleAPFController
from wmm.files.data import robots_dir
from wmm.output import plots
from wmm.scenario import load_scenario, parse_scenario
from wmm.simulation import SimulationOptions, simulate
from wmm.viewer.command import playback_speed, wait_for_ctrl_c


@pytest.fixture(scope="module")
def paper() -> wmm.Robot:
    return wmm.load_paper_robot()


@pytest.fixture(scope="module")
def tiago() -> wmm.Robot:
    return wmm.Robot.from_config("tiago")


# ---- bundled robots and scenarios -------------------------------------------------------------

def test_every_bundled_robot_runs_its_default_scenario_by_name_alone(tmp_path, capsys) -> None:
    """`wmm simulate --robot tiago` needs no scenario file (its description names one)."""
    assert main(["simulate", "--robot", "tiago", "--out", str(tmp_path), "--no-replay"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcome"] == "succeeded" and summary["t_end"] == 120.0  # tiago_reach.toml
    out = capsys.readouterr().out
    assert "tiago_reach.toml on tiago" in out and f"Results in {tmp_path}/" in out


def test_a_bundled_scenario_is_named_without_a_path_and_brings_its_robot(tmp_path) -> None:
    assert main(["simulate", "tiago_reach", "--out", str(tmp_path), "--no-replay", "-q"]) == 0
    q = np.load(tmp_path / "results.npz")["q"]
    assert q.shape[1] == wmm.Robot.from_config("tiago").nq  # run on TIAGo, not the paper robot


def test_unknown_scenario_name_lists_the_bundled_ones(capsys) -> None:
    assert main(["simulate", "tiago_rech"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wmm: error: unknown scenario 'tiago_rech'") and "tiago_reach" in err
    assert "\n" not in err


def test_wmm_list_names_every_bundled_robot_and_scenario(capsys) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for path in [*robots_dir().glob("*.toml"), *(robots_dir() / "scenarios").glob("*.toml")]:
        assert f"  {path.stem} " in out, path.stem


# ---- the terminal ------------------------------------------------------------------------------

def test_version_and_python_dash_m(capsys) -> None:
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"wmm {wmm.__version__}"
    run = subprocess.run([sys.executable, "-m", "wmm", "--version"], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0 and run.stdout.strip() == f"wmm {wmm.__version__}"


def short_tiago_reach(folder: Path, t_final: float) -> Path:
    """tiago_reach.toml cut to ``t_final`` seconds."""
    text = (robots_dir() / "scenarios" / "tiago_reach.toml").read_text()
    assert "t_final = 120.0" in text
    path = folder / "short.toml"
    path.write_text(text.replace("t_final = 120.0", f"t_final = {t_final}"))
    return path


def test_quiet_prints_nothing_and_verbose_prints_the_diagnostics(tmp_path, capsys) -> None:
    short = short_tiago_reach(tmp_path, 2.0)
    assert main(["simulate", str(short), "--robot", "tiago", "--out", str(tmp_path / "q"),
                 "--no-replay", "-q"]) == 0
    quiet = capsys.readouterr()
    assert quiet.out == "" and quiet.err == ""
    assert main(["simulate", str(short), "--robot", "tiago", "--out", str(tmp_path / "v"),
                 "--no-replay", "-v"]) == 0
    loud = capsys.readouterr()
    assert "wmm info: tiago: wheel radius 0.0985 m" in loud.err
    lines = [line for line in loud.out.splitlines() if line.startswith("  ") and "  " in line[2:]]
    labels = [line.split("  ")[1] for line in lines if not line.startswith("    ")]
    assert {"run", "goal", "peak |τ|", "Lyapunov", "rolling", "singular", "cost"} <= {
        label.strip() for label in labels}
    columns = {line.index(line.split()[1] if line.split()[0] != "peak" else "tau") for line in
               lines if not line.startswith("    ")}
    assert len(columns) == 1  # aligned: every value starts in the same column


def test_the_torso_force_is_in_newtons(tmp_path, capsys) -> None:
    short = short_tiago_reach(tmp_path, 1.0)
    assert main(["simulate", str(short), "--robot", "tiago", "--out", str(tmp_path),
                 "--no-replay"]) == 0
    out = capsys.readouterr().out
    assert " N, tau_arm_1_joint" in out and "tau_torso_lift_joint" in out


def test_package_ships_py_typed() -> None:
    assert (Path(str(resources.files("wmm"))) / "py.typed").is_file()


# ---- the Python API ----------------------------------------------------------------------------

def test_reprs_are_short_and_say_what_matters(paper, tiago) -> None:
    text = repr(paper)
    assert text.startswith("Robot('paper_wmm', nq=5, nv=5, n_reduced=4") and "ee_frame='ee'" in text
    assert "track=0.3 m" in text and repr(tiago).startswith("Robot('tiago', nq=11")
    q0 = load_scenario(None, paper).start_configuration(paper)
    result = simulate(paper, load_scenario(None, paper).apf(), q0,
                      options=SimulationOptions(t_final=1.0))
    assert len(repr(result)) < 300 and "status='completed'" in repr(result)
    assert "21 samples" in repr(result)


def test_lists_are_accepted_and_wrong_sizes_are_input_errors(paper) -> None:
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    v = np.array([0.1, -0.2, 0.3, 0.1])
    for method, args in [("mass_matrix", (q,)), ("gravity", (q,)), ("task", (q,)),
                         ("task_jacobian", (q,)), ("null_space", (q,)),
                         ("input_matrix", (q,)), ("task_drift", (q, v)),
                         ("coriolis_matrix", (q, paper.null_space(q) @ v))]:
        as_arrays = getattr(paper, method)(*args)
        as_lists = getattr(paper, method)(*(a.tolist() for a in args))
        np.testing.assert_array_equal(as_arrays, as_lists, err_msg=method)
        with pytest.raises(wmm.InputError, match="must have"):
            getattr(paper, method)(*(np.append(a, 0.0) for a in args))
    with pytest.raises(wmm.InputError, match="q must be 5 numbers"):
        paper.task(["a", "b", "c", "d", "e"])


def test_random_configuration_without_a_generator(paper) -> None:
    q = paper.random_configuration()
    lower, upper = paper.model.lowerPositionLimit, paper.model.upperPositionLimit
    assert q.shape == (5,) and np.all((lower <= q) & (q <= upper))
    assert not np.array_equal(q, paper.random_configuration())


def test_simulation_options_default_to_the_command_lines(paper) -> None:
    assert SimulationOptions() == load_scenario(None, paper).options


def test_simulate_records_the_constraint_forces_by_default(paper) -> None:
    scenario = load_scenario(None, paper)
    result = simulate(paper, scenario.apf(), scenario.start_configuration(paper),
                      options=SimulationOptions(t_final=0.5))
    assert result.arrays["lam"].shape == result.arrays["t"].shape
    assert np.abs(result.arrays["lam"]).max() > 1.0  # the start accelerates the base sideways


def test_scenario_controller_is_the_whole_stack(paper) -> None:
    raw = {"limits": {}, "obstacles": [{"shape": "sphere", "size": 0.2,
                                        "position": [2.5, -2.0, 1.0]}]}
    scenario = parse_scenario(raw, paper)
    controller = scenario.controller(paper)
    assert isinstance(controller, LimitedController)
    assert isinstance(controller.nominal, ObstacleAPFController)
    result = simulate(paper, controller, scenario.start_configuration(paper),
                      options=SimulationOptions(t_final=0.5))
    assert {"clearance", "qp_slack", "lam"} <= set(result.arrays)
    assert isinstance(parse_scenario({}, paper).controller(paper), type(scenario.apf()))


# ---- the viewer's defaults ---------------------------------------------------------------------

def test_a_long_run_plays_in_about_a_minute() -> None:
    assert playback_speed(None, 700.0) == pytest.approx(700.0 / 60.0)
    assert playback_speed(None, 20.0) == 1.0  # never slower than real time
    assert playback_speed(3.0, 700.0) == 3.0


def test_the_viewer_does_not_wait_without_a_terminal(monkeypatch) -> None:
    class Pipe:
        @staticmethod
        def isatty() -> bool:
            return False

    monkeypatch.setattr(sys, "stdin", Pipe())
    wait_for_ctrl_c()  # returns at once (a hang fails the test by timeout of the suite)


# ---- the figures -------------------------------------------------------------------------------

def test_figures_are_returned_one_axis_per_joint_with_units_and_passages(paper, tiago) -> None:
    scenario = load_scenario(None, paper)
    result = simulate(paper, scenario.apf(), scenario.start_configuration(paper),
                      options=SimulationOptions(t_final=80.0, sample_dt=0.05))
    made = plots.figures(paper, result.arrays, scenario.goal_X)
    assert list(made) == list(plots.FIGURES) and all(isinstance(f, Figure) for f in made.values())
    link = made["link_torques"]
    assert [ax.get_ylabel() for ax in link.axes] == ["theta1\n(N m)", "theta2\n(N m)"]
    passages = [line for line in made["wheel_torques"].axes[0].get_lines()
                if line.get_color() == "tab:red"]
    assert len(passages) == 2  # θ1 crosses 90° twice before t = 80 s (README, Findings)
    labels = made["top_view"].axes[0].get_legend_handles_labels()[1]
    assert {"base start", "base end", "goal"} <= set(labels)
    assert all("Fig." not in fig.axes[0].get_title() for fig in made.values())
    torso = plots.link_torques(tiago, {"t": np.zeros(2), "tau": np.zeros((2, tiago.n_reduced))})
    assert torso.axes[0].get_ylabel() == "torso_lift_joint\n(N)"
    for fig in [*made.values(), torso]:
        plt.close(fig)
