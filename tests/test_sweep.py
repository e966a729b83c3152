"""Sweeps (wmm.sweep): the file's runs, the Dask runner, resume, a lost worker, Ctrl-C, bad axes.

Truth from outside the sweep code: a run's row is compared with the same scenario written out by
hand and simulated directly (wmm.simulation.simulate, wmm.output.results.summarize) — equal to
the last bit, since both run the same deterministic computation. Rows of two executions are
compared exactly on every column except the machine's (wmm.sweep.task.TIMING_COLUMNS).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
distributed = pytest.importorskip("distributed")

from wmm.cli import main  # noqa: E402
from wmm.errors import InputError  # noqa: E402
from wmm.output.results import summarize  # noqa: E402
from wmm.run import record_contact  # noqa: E402
from wmm.scenario.scenario import parse_scenario  # noqa: E402
from wmm.simulation.simulate import simulate  # noqa: E402
from wmm.sweep.file import load_sweep, run_id  # noqa: E402
from wmm.sweep.runner import run_sweep  # noqa: E402
from wmm.sweep.table import read_rows, write_table  # noqa: E402
from wmm.sweep.task import FAILED_BY_CLUSTER, TIMING_COLUMNS  # noqa: E402

GAINS = """# k scan
[sweep]
set = {{ "simulation.t_final" = {t_final}, "simulation.sample_dt" = 0.5 }}
[[axis]]
key = "controller.K"
name = "k"
values = {values}
scale = [1.0, 1.0, 1.0, 1.0]
"""


def _sweep_file(tmp_path: Path, values: list[float], t_final: float = 20.0,
                name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(GAINS.format(values=values, t_final=t_final))
    return path


@pytest.fixture(scope="module")
def in_process():
    """An in-process Dask cluster: one worker thread in this process."""
    with distributed.LocalCluster(processes=False, n_workers=1, threads_per_worker=1,
                                  dashboard_address="127.0.0.1:0") as cluster, \
            distributed.Client(cluster) as client:
        yield client


def _two_processes():
    return distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                    dashboard_address="127.0.0.1:0")


def _machine_free(table: pd.DataFrame) -> pd.DataFrame:
    return table.drop(columns=[c for c in TIMING_COLUMNS if c in table.columns])


def test_runs_resolve_the_axes_and_hash_their_scenario(tmp_path: Path, robot) -> None:
    path = tmp_path / "grid.toml"
    path.write_text("""
[sweep]
combine = "zip"
set = { "simulation.t_final" = 20.0, "start.X" = [1.0, 0.0, 3.732, 0.0] }
[[axis]]
key = "goal.X"
values = [[3.0, 3.463, 3.0, 30.0], [3.0, 3.0, 3.0, 0.0], [2.5, 3.0, 3.0, 10.0]]
[[axis]]
key = "seed"
range = [4, 6, 1]
perturb = { "start.X" = [0.1, 0.2, 0.0, 5.0] }
[[axis]]
key = "simulation.rtol"
range = [1e-9, 3e-9, 1e-9]
""")
    sweep, _ = load_sweep(path)
    assert [r.axes["seed"] for r in sweep.runs] == [4, 5, 6]
    assert [r.axes["simulation.rtol"] for r in sweep.runs] == [1e-9, 2e-9, 3e-9]  # stop included
    for run in sweep.runs:
        noise = np.random.default_rng(run.axes["seed"]).standard_normal(4)
        expected = np.array([1.0, 0.0, 3.732, 0.0]) + np.array([0.1, 0.2, 0.0, 5.0]) * noise
        assert run.scenario["start"]["X"] == pytest.approx(expected, abs=1e-15)
        assert run.scenario["start"]["X"][2] == 3.732  # σ = 0 leaves the entry as it is
        assert run.scenario["goal"]["X"] == run.axes["goal.X"]
        assert run.run_id == run_id(None, run.scenario)
    assert len({r.run_id for r in sweep.runs}) == 3
    again, _ = load_sweep(path)
    assert [r.run_id for r in again.runs] == [r.run_id for r in sweep.runs]


def test_world_files_axis_reads_each_file(tmp_path: Path) -> None:
    worlds = Path(__file__).resolve().parents[1] / "benchmarks" / "scenarios"
    path = tmp_path / "worlds.toml"
    path.write_text(f"""
[sweep]
set = {{ "simulation.t_final" = 5.0 }}
[[axis]]
key = "scenario"
files = "{worlds}/trap_*.toml"
[[axis]]
key = "planner.method"
values = ["apf", "vortex"]
""")
    sweep, _ = load_sweep(path)
    traps = sorted(worlds.glob("trap_*.toml"))
    assert len(sweep.runs) == 2 * len(traps)
    first = sweep.runs[0]
    assert first.axes == {"scenario": traps[0].stem, "planner.method": "apf"}
    import tomllib

    raw = tomllib.loads(traps[0].read_text())
    assert first.scenario["obstacles"] == raw["obstacles"]
    assert first.scenario["simulation"]["t_final"] == 5.0


def test_the_generators_write_the_benchmark_worlds_byte_for_byte(robot) -> None:
    """wmm.sweep.worlds is the benchmark's generator: its text for every random world and for
    every 10th room is the committed file's (so a world axis by seed is those worlds)."""
    from wmm.sweep.worlds import random_world, room_world

    worlds = Path(__file__).resolve().parents[1] / "benchmarks" / "scenarios"
    for seed in range(20):
        assert random_world(robot, seed) == (worlds / f"random_{seed:02d}.toml").read_text()
    for seed in range(0, 200, 10):
        assert room_world(robot, seed) == (worlds / "rooms" / f"room_{seed:03d}.toml").read_text()


def test_a_world_axis_generates_each_seed(tmp_path: Path) -> None:
    """key = "world": each seed's generated room is the run's base scenario (obstacles, goal
    and the world's own tables, as the committed file), then ``set`` and the other axes; seeds
    beyond the committed 200 generate new rooms."""
    import tomllib

    path = tmp_path / "rooms.toml"
    path.write_text("""
[sweep]
set = { "simulation.t_final" = 5.0 }
[[axis]]
key = "world"
name = "room"
generator = "rooms"
values = [3, 250]
[[axis]]
key = "planner.method"
values = ["apf", "plan"]
""")
    sweep, _ = load_sweep(path)
    assert [run.axes for run in sweep.runs] == [
        {"room": 3, "planner.method": "apf"}, {"room": 3, "planner.method": "plan"},
        {"room": 250, "planner.method": "apf"}, {"room": 250, "planner.method": "plan"}]
    committed = tomllib.loads((Path(__file__).resolve().parents[1] / "benchmarks" /
                               "scenarios" / "rooms" / "room_003.toml").read_text())
    first = sweep.runs[0]
    assert first.scenario["obstacles"] == committed["obstacles"]
    assert first.scenario["goal"] == committed["goal"]
    assert first.scenario["simulation"]["t_final"] == 5.0
    assert first.origin == "rooms world 3 (wmm.sweep.worlds)"
    assert sweep.runs[2].scenario["obstacles"] != committed["obstacles"]


def test_cluster_and_in_process_give_identical_rows(tmp_path: Path, robot, in_process) -> None:
    sweep, _ = load_sweep(_sweep_file(tmp_path, [0.5, 1.0, 2.0, 3.0]))
    with _two_processes() as cluster, distributed.Client(cluster) as client:
        pids = set(client.run(os.getpid).values())
        remote = run_sweep(sweep, tmp_path / "cluster", client)
    local = run_sweep(sweep, tmp_path / "local", in_process)
    assert remote.status == local.status == "completed" and remote.ran == local.ran == 4
    a, b = pd.read_parquet(tmp_path / "cluster" / "runs.parquet"), \
        pd.read_parquet(tmp_path / "local" / "runs.parquet")
    pd.testing.assert_frame_equal(_machine_free(a), _machine_free(b), check_exact=True)
    assert {int(w.split(":")[1]) for w in a["worker"]} <= pids  # ran in the worker processes
    assert set(b["worker"]) == {f"{os.uname().nodename}:{os.getpid()}"}
    csv = pd.read_csv(tmp_path / "cluster" / "runs.csv")
    assert list(csv.columns) == list(a.columns)
    assert np.array_equal(csv["final_position_error_m"], a["final_position_error_m"])
    # the row of k = 2 against the scenario written by hand and simulated directly
    scenario = parse_scenario({"controller": {"K": [2.0] * 4},
                               "simulation": {"t_final": 20.0, "sample_dt": 0.5}}, robot)
    result = simulate(robot, scenario.controller(robot), scenario.start_configuration(robot),
                      options=scenario.options)
    record_contact(robot, scenario, result)  # as wmm simulate: the outcome may be "tipped"
    direct = summarize(robot, result, scenario.goal_X)
    row = a[a["k"] == 2.0].iloc[0]
    assert row["final_position_error_m"] == direct["final_position_error_m"]
    assert row["max_abs_tau.tau_theta2"] == direct["max_abs_tau"]["tau_theta2"]
    assert row["rhs_evaluations"] == direct["rhs_evaluations"]
    assert row["simulation_path"] == "compiled" and row["outcome"] == direct["outcome"]


def test_a_killed_worker_does_not_lose_the_sweep(tmp_path: Path) -> None:
    sweep, _ = load_sweep(_sweep_file(tmp_path, [0.5, 1.0, 2.0, 3.0], t_final=700.0))
    killed: dict[str, object] = {}
    with _two_processes() as cluster, distributed.Client(cluster) as client:
        pids = client.run(os.getpid)

        def kill_a_busy_worker(row: dict) -> None:
            if killed:
                return
            busy = {address: keys for address, keys in client.processing().items() if keys}
            address, keys = next(iter(busy.items()))
            os.kill(pids[address], signal.SIGKILL)
            killed.update(pid=pids[address], keys=set(keys))

        report = run_sweep(sweep, tmp_path / "out", client, on_row=kill_a_busy_worker)
    assert killed["keys"], "no run was in progress on the killed worker"
    table = pd.read_parquet(tmp_path / "out" / "runs.parquet")
    assert report.status == "completed" and len(table) == len(sweep.runs)
    assert table["error"].isna().all() and sorted(table["index"]) == list(range(4))
    rerun = table[[f"wmm-run-{r}" in killed["keys"] for r in table["run_id"]]]
    assert len(rerun) and all(int(w.split(":")[1]) != killed["pid"] for w in rerun["worker"])


def test_resume_skips_finished_runs(tmp_path: Path, in_process) -> None:
    out = tmp_path / "out"
    first = run_sweep(load_sweep(_sweep_file(tmp_path, [0.5, 1.0, 2.0]))[0], out, in_process)
    assert (first.ran, first.skipped) == (3, 0)
    before = pd.read_parquet(out / "runs.parquet")
    sweep, _ = load_sweep(_sweep_file(tmp_path, [0.5, 1.0, 2.0, 3.0]))
    second = run_sweep(sweep, out, in_process)
    assert (second.ran, second.skipped) == (1, 3)
    after = pd.read_parquet(out / "runs.parquet")
    assert list(after["k"]) == [0.5, 1.0, 2.0, 3.0]
    pd.testing.assert_frame_equal(after.iloc[:3][before.columns], before, check_exact=True)
    # a run the cluster lost is run again; the others are not
    rows = read_rows(out)
    rows[1].update(failed_by=FAILED_BY_CLUSTER, error="KilledWorker: lost")
    write_table(out, rows)
    third = run_sweep(sweep, out, in_process)
    assert (third.ran, third.skipped) == (1, 3)
    final = pd.read_parquet(out / "runs.parquet")
    assert final["error"].isna().all() and len(final) == 4
    assert final.loc[1, "run_wall_s"] != after.loc[1, "run_wall_s"]
    assert (final.loc[[0, 2, 3], "run_wall_s"] == after.loc[[0, 2, 3], "run_wall_s"]).all()
    # another sweep's folder is refused before any run
    with pytest.raises(InputError, match="not in"):
        run_sweep(load_sweep(_sweep_file(tmp_path, [7.0], name="other.toml"))[0], out,
                  in_process)


def test_stop_keeps_finished_rows_and_resume_completes(tmp_path: Path, in_process) -> None:
    sweep, _ = load_sweep(_sweep_file(tmp_path, [0.5, 0.7, 1.0, 1.5, 2.0, 3.0]))
    seen: list[dict] = []
    report = run_sweep(sweep, tmp_path / "out", in_process, on_row=seen.append,
                       stop=lambda: "interrupted" if len(seen) >= 2 else None)
    assert report.status == "interrupted" and 2 <= len(report.rows) < 6
    table = pd.read_parquet(tmp_path / "out" / "runs.parquet")
    assert sorted(table["run_id"]) == sorted(row["run_id"] for row in seen)
    assert table["error"].isna().all()
    rest = run_sweep(sweep, tmp_path / "out", in_process)
    assert rest.skipped == len(seen) and rest.ran == 6 - len(seen) and rest.status == "completed"
    assert sorted(pd.read_parquet(tmp_path / "out" / "runs.parquet")["index"]) == list(range(6))


def test_keyboard_interrupt_keeps_finished_rows(tmp_path: Path, in_process) -> None:
    sweep, _ = load_sweep(_sweep_file(tmp_path, [0.5, 0.7, 1.0, 1.5]))
    seen: list[dict] = []

    def interrupt_at_the_second(row: dict) -> None:
        seen.append(row)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, tmp_path / "out", in_process, on_row=interrupt_at_the_second)
    table = pd.read_parquet(tmp_path / "out" / "runs.parquet")
    assert sorted(table["run_id"]) == sorted(row["run_id"] for row in seen)


def test_ctrl_c_on_the_command_keeps_finished_rows(tmp_path: Path) -> None:
    path = _sweep_file(tmp_path, [round(0.5 + 0.1 * i, 1) for i in range(40)], t_final=700.0)
    out = tmp_path / "out"
    command = subprocess.Popen([sys.executable, "-m", "wmm.cli", "sweep", str(path), "--out",
                                str(out), "--workers", "1"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        for _ in range(1200):  # the first table: after FLUSH_SECONDS with finished runs
            if (out / "runs.parquet").exists() or command.poll() is not None:
                break
            time.sleep(0.1)
        command.send_signal(signal.SIGINT)
        stdout, stderr = command.communicate(timeout=120)
    finally:
        command.kill()
    assert command.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted:" in stdout
    table = pd.read_parquet(out / "runs.parquet")
    assert 1 <= len(table) < 40 and table["error"].isna().all()
    assert f"{len(table)} run(s) in the table" in stdout


def test_a_failing_run_is_a_row_and_the_sweep_goes_on(tmp_path: Path, in_process) -> None:
    sweep, _ = load_sweep(_sweep_file(tmp_path, [0.5, 1.0, 2.0]))
    out = tmp_path / "out"
    (out / "runs").mkdir(parents=True)
    (out / "runs" / sweep.runs[1].run_id).write_text("a file where the run's folder goes")
    report = run_sweep(sweep, out, in_process, run_folders=True)
    table = pd.read_parquet(out / "runs.parquet")
    assert report.status == "completed" and len(table) == 3
    assert table.loc[1, "failed_by"] == "run" and "OutputError" in table.loc[1, "error"]
    assert not table.loc[1, "success"]
    for k in (0, 2):
        assert pd.isna(table.loc[k, "error"])
        summary = json.loads((out / "runs" / table.loc[k, "run_id"] / "summary.json").read_text())
        assert summary["final_position_error_m"] == table.loc[k, "final_position_error_m"]


def test_plots_show_the_shares_and_times_of_the_table(tmp_path: Path) -> None:
    from wmm.sweep.plots import heat_map_figure, success_figure, time_figure
    from wmm.sweep.table import frame

    path = tmp_path / "grid.toml"
    path.write_text(GAINS.format(values=[1.0, 2.0], t_final=20.0) +
                    '[[axis]]\nkey = "simulation.rtol"\nvalues = [1e-9, 1e-8]\n')
    sweep, _ = load_sweep(path)
    cells = [("succeeded", True, 10.0), ("succeeded", False, 30.0), ("unfinished", False, None),
             ("succeeded", True, 20.0)]  # (k, rtol) = (1, 1e-9), (1, 1e-8), (2, 1e-9), (2, 1e-8)
    table = frame([{"index": run.index, "run_id": run.run_id, **run.axes, "outcome": outcome,
                    "success": held, "time_to_goal_s": t}
                   for run, (outcome, held, t) in zip(sweep.runs, cells, strict=True)])
    bars = [p.get_height() for p in success_figure(table, sweep).axes[0].patches]
    assert bars == [1.0, 0.5, 0.5, 0.5]  # k = 1, 2 reached; k = 1, 2 within the limits
    medians = [line.get_segments()[0][0][1]
               for line in time_figure(table, sweep).axes[0].collections]
    assert medians == [20.0, 20.0]  # k = 1: median(10, 30); k = 2: the one run that arrived
    image = heat_map_figure(table, sweep).axes[0].images[0].get_array()
    assert np.array_equal(image, [[1.0, 1.0], [0.0, 1.0]])


@pytest.mark.parametrize(("axis", "message"), [
    ('key = "controller.Kx"\nvalues = [1.0]', "unknown key controller.Kx"),
    ('key = "controller.K"\nvalues = []', "values must be a non-empty list"),
    ('key = "controller.K"\nvalues = ["high"]', "controller.K must be numbers"),
    ('key = "controller.K"\nvalues = [true]\nscale = [1, 1, 1, 1]', "values must be numbers"),
    ('key = "simulation.t_final"\nrange = [10, 1, 1]', "stop ≥ start"),
    ('key = "planner.method"\nvalues = ["teleport"]', "teleport"),
    ('key = "seed"\nvalues = [1, 2]', "perturb"),
    ('key = "scenario"\nfiles = "nothing_*.toml"', "matches no file"),
    ('key = "obstacles.size"\nvalues = [1.0]', "cannot be varied"),
    ('key = "controller.K"\nvalues = [1.0]\nfiles = "a"', "files does not apply"),
    ('key = "world"\ngenerator = "mars"\nvalues = [1]', "generator must be one of"),
    ('key = "world"\ngenerator = "rooms"\nvalues = [-1]', "seeds must be non-negative"),
    ('key = "world"\nvalues = [1]', "generator must be one of"),
])
def test_a_bad_axis_is_one_line_before_any_run(tmp_path: Path, capsys, axis: str,
                                                message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(f"[[axis]]\n{axis}\n")
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wmm: error: ") and message in err and err.count("\n") == 1
    assert not out.exists()


def test_zip_needs_equal_lengths_and_workers_a_positive_count(tmp_path: Path, capsys) -> None:
    path = tmp_path / "zip.toml"
    path.write_text('[sweep]\ncombine = "zip"\n[[axis]]\nkey = "controller.K"\nvalues = [1.0]\n'
                    'scale = [1, 1, 1, 1]\n[[axis]]\nkey = "simulation.t_final"\n'
                    'values = [1.0, 2.0]\n')
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "equal length" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "0"]) == 2
    assert "positive integer" in capsys.readouterr().err


def test_sweep_command_writes_table_and_plots(tmp_path: Path, capsys) -> None:
    path = tmp_path / "grid.toml"
    path.write_text(GAINS.format(values=[1.0, 2.0], t_final=20.0) +
                    '[[axis]]\nkey = "controller.KD"\nvalues = [[2.0, 2.0, 2.0, 1.0], '
                    '[3.0, 3.0, 3.0, 1.0]]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    printed = capsys.readouterr().out
    assert "4 run(s) in the table" in printed and "0 failed" in printed
    assert {p.name for p in out.iterdir()} == {"runs.parquet", "runs.csv", "success.png",
                                              "time_to_goal.png", "heat_map.png"}


def _last_line_printed(code: str) -> str:
    """The last line ``code`` prints, run by a new Python (its imports its own)."""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return run.stdout.split("\n")[-2]


def test_simulate_and_the_sweep_modules_do_not_import_dask(tmp_path: Path) -> None:
    scenario = tmp_path / "short.toml"
    scenario.write_text("[simulation]\nt_final = 1.0\nsample_dt = 0.5\n")
    code = ("import sys; from wmm.cli import main; import wmm.sweep.command; "
            f"rc = main(['simulate', {str(scenario)!r}, '--out', {str(tmp_path / 'out')!r}, "
            "'--no-replay', '-q']); "
            "print(rc, [m for m in ('dask', 'distributed', 'pandas', 'pyarrow') "
            "if m in sys.modules])")
    assert _last_line_printed(code) == "0 []"


def test_a_sweep_run_without_its_folder_does_not_import_matplotlib() -> None:
    """A worker's run without a per-run folder (wmm.sweep.task.execute) draws no figure, so it
    never loads matplotlib (a worker's start-up cost); a run's plots load it."""
    code = ("import sys; from wmm.sweep.file import RunSpec; from wmm.sweep.task import execute; "
            "row = execute(RunSpec(0, 'r', None, {'simulation': {'t_final': 0.2, "
            "'sample_dt': 0.1}}, {}, 'inline')); before = 'matplotlib' in sys.modules; "
            "from wmm.output.plots import _pyplot; _pyplot(); "
            "print(row['error'], row['outcome'] != '', before, 'matplotlib.pyplot' in sys.modules)")
    assert _last_line_printed(code) == "None True False True"
