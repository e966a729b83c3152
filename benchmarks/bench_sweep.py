"""Sweep throughput: short paper runs (60 s horizon) on a 2-process LocalCluster, against the
same runs one after another in this process, timed in the same run.

The sweep is benchmarks/sweeps/throughput.toml (100 runs, K = k·I). Both sides do the same work
per run (wmm.sweep.task.execute: parse, controller, compiled simulation, summary row); the
cluster side also writes the table (runs.parquet, runs.csv) as wmm sweep does. The workers are
warmed first (robot loaded, numba kernel loaded from its cache), and the cluster's start-up is
printed apart. The machine may be shared: CPU seconds per run are printed too.

Prints ``name=value`` lines: ``cores``, ``cluster_start_s``, ``baseline_runs_per_s`` (one
process, no Dask), ``sweep_runs_per_s`` (the 2-process cluster), ``speedup`` (their ratio),
``cpu_s_per_run_baseline``, ``cpu_s_per_run_workers`` (inside the tasks), ``client_cpu_s_per_run``
(the client's own CPU per run: Dask and the table).

Usage: python benchmarks/bench_sweep.py [--workers N]  (default 2)
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from distributed import Client, LocalCluster

from wmm.sweep.file import load_sweep
from wmm.sweep.runner import run_sweep
from wmm.sweep.task import execute

SWEEP = Path(__file__).parent / "sweeps" / "throughput.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    sweep, _ = load_sweep(SWEEP)
    runs = sweep.runs
    execute(runs[0])  # this process warmed like the workers
    started, cpu = time.perf_counter(), time.process_time()
    for run in runs:
        execute(run)
    baseline_s, baseline_cpu = time.perf_counter() - started, time.process_time() - cpu
    started = time.perf_counter()
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        client.run(execute, runs[0])  # each worker: robot and kernel loaded
        print(f"cluster_start_s={time.perf_counter() - started:.2f}")
        with tempfile.TemporaryDirectory() as out:
            started, cpu = time.perf_counter(), time.process_time()
            report = run_sweep(sweep, out, client)
            sweep_s, client_cpu = time.perf_counter() - started, time.process_time() - cpu
    assert report.ran == len(runs) and not any(row["error"] for row in report.rows)
    print(f"cores={os.cpu_count()}")
    print(f"runs={len(runs)}")
    print(f"baseline_runs_per_s={len(runs) / baseline_s:.1f}")
    print(f"sweep_runs_per_s={len(runs) / sweep_s:.1f}")
    print(f"speedup={baseline_s / sweep_s:.2f}")
    print(f"cpu_s_per_run_baseline={baseline_cpu / len(runs):.4f}")
    print(f"cpu_s_per_run_workers={sum(r['run_cpu_s'] for r in report.rows) / len(runs):.4f}")
    print(f"client_cpu_s_per_run={client_cpu / len(runs):.4f}")


if __name__ == "__main__":
    main()
