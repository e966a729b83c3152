"""The `wmm` command line: outputs of `wmm simulate`, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wmm.cli import main

ARRAYS = {"t", "q", "v", "X", "tau", "V", "detJ", "residual", "wheel_speed"}
PLOTS = {"wheel_torques.png", "link_torques.png", "task.png", "lyapunov.png", "top_view.png"}
SHORT = "[simulation]\nt_final = 20.0\nsample_dt = 0.5\n"


def _scenario(tmp_path: Path, text: str) -> str:
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return str(path)


def test_simulate_writes_results_summary_and_plots(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    assert main(["simulate", _scenario(tmp_path, SHORT), "--out", str(out)]) == 0
    assert "Results in" in capsys.readouterr().out
    with np.load(out / "results.npz") as npz:
        assert ARRAYS <= set(npz.files)
        assert npz["q"].shape == (41, 5) and npz["tau"].shape == (41, 4)
        t, tau = npz["t"], npz["tau"]
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t", "q_x", "q_y"] and "tau_r" in header and "wheel_speed_l" in header
    csv = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    assert np.allclose(csv[:, 0], t) and np.allclose(csv[:, header.index("tau_theta2")], tau[:, 3])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["t_end"] == 20.0
    assert set(summary["max_abs_tau"]) == {"tau_r", "tau_l", "tau_theta1", "tau_theta2"}
    # over every integrator step (tests/test_simulate.py), so at least the samples' peak
    assert summary["max_abs_tau"]["tau_theta2"] >= np.abs(tau[:, 3]).max()
    assert summary["extremes_over"].startswith("every integrator step")
    assert {"final_task_error", "final_q", "time_to_goal_s", "singularity_passages"} <= set(summary)
    assert PLOTS <= {p.name for p in out.iterdir()}
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.parametrize(("text", "message"), [
    ("[start]\nX = [1, 0, 3.732, 0]\nspeed = 3\n", "unknown key start.speed"),
    ("[wrld]\n", "unknown section [wrld]"),
    ("[goal]\nX = [3, 3, 3]\n", "goal.X must have 4 numbers"),
    ("[goal]\nX = [3, nan, 3, 0]\n", "goal.X has NaN"),
    ("[goal]\nX = [3, 3, 4.5, 0]\n", "goal.X is outside the workspace"),
    ("[start]\nX = [1, 0, 3.732, 0]\nfixed = { theta1 = 90.0 }\n", "the start is singular"),
    ("[controller]\nKD = [2, 2, 2, 0]\n", "KD must be symmetric positive definite"),
    ("[simulation]\nmethod = 'euler'\n", "unknown integration method"),
    ("[simulation]\nt_final = \n", "not valid TOML"),
])
def test_bad_scenarios_fail_with_one_line(tmp_path: Path, capsys, text: str, message: str) -> None:
    out = tmp_path / "out"
    assert main(["simulate", _scenario(tmp_path, text), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and err.startswith("wmm: error:")
    assert not out.exists()  # nothing was started


def test_failed_validation_keeps_earlier_results(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["simulate", _scenario(tmp_path, SHORT), "--out", str(out)]) == 0
    before = (out / "summary.json").read_bytes()
    assert main(["simulate", _scenario(tmp_path, "[goal]\nX = [0, 0, 9, 0]\n"),
                 "--out", str(out)]) == 2
    assert (out / "summary.json").read_bytes() == before


def test_console_script_exit_code_and_no_traceback(tmp_path: Path) -> None:
    missing = tmp_path / "missing.toml"
    run = subprocess.run([sys.executable, "-m", "wmm.cli", "simulate", str(missing)],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 2
    assert run.stderr.strip() == f"wmm: error: {missing}: no such scenario file"
    run = subprocess.run([sys.executable, "-m", "wmm.cli", "simulate", "--bogus"],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 2 and "Traceback" not in run.stderr
