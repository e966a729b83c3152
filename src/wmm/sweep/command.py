"""``wmm sweep SWEEP.toml --out DIR [--workers N | --scheduler ADDRESS] [--run-folders]``.

The sweep file is read and every run validated first (wmm.sweep.file: a bad axis is one line,
exit code 2, before any cluster starts); then the runs go to the cluster (wmm.sweep.runner) with
a progress bar and an ETA on a terminal; the table (runs.parquet, runs.csv) and the figures
(wmm.sweep.plots) are written into DIR, also when Ctrl-C or SIGTERM ends the sweep early (then
the CLI exits with 130 or 143; rerunning the command resumes).
"""

from __future__ import annotations

import argparse
import logging
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

from wmm.errors import InputError
from wmm.files.paths import check_output_folder
from wmm.sweep.file import load_sweep
from wmm.sweep.plots import SWEEP_FIGURES, write_sweep_plots
from wmm.sweep.runner import SweepReport, open_client, run_sweep
from wmm.sweep.table import TABLE_FILES, frame

_DASK_LOGGERS = ("distributed", "dask")


class _RunBar:
    """A tqdm bar over the sweep's runs with an ETA, on stderr and only on a terminal."""

    def __init__(self, total: int, enabled: bool):
        from tqdm import tqdm

        self.bar = tqdm(total=total, disable=None if enabled else True, leave=False,
                        bar_format="sweep {n}/{total} runs |{bar}| [{elapsed} < {remaining}, "
                                   "{rate_fmt}]", unit="run")
        self.started: int | None = None

    def __call__(self, done: int, total: int) -> None:
        if self.started is None:  # the runs already in DIR: not part of the rate
            self.started = done
            self.bar.reset(total=total - done)
        self.bar.update(done - self.started - self.bar.n)

    def close(self) -> None:
        self.bar.close()


def report_lines(report: SweepReport, seconds: float) -> list[str]:
    """The sweep in a few lines: runs now and before, reached, within limits, failed."""
    rows = report.rows
    reached = sum(row.get("outcome") == "succeeded" for row in rows)
    held = sum(bool(row.get("success")) for row in rows)
    failed = [row for row in rows if row.get("error")]
    rate = report.ran / seconds if seconds > 0 else float("nan")
    lines = [f"  {report.status}: {report.ran} run(s) in {seconds:.1f} s ({rate:.2f} runs/s), "
             f"{report.skipped} already in the folder",
             f"  {len(rows)} run(s) in the table: {reached} reached the goal, {held} within the "
             f"robot's limits, {len(failed)} failed"]
    if failed:
        lines.append(f"  first failure (run {failed[0]['index']}): {failed[0]['error']}")
    return lines


def sweep_command(args: argparse.Namespace, during_run: Callable[[], AbstractContextManager[Any]],
                  stop: Callable[[], str | None], say: Callable[[str], None]) -> str:
    """Run ``wmm sweep``; return how it ended ('completed', 'interrupted', 'terminated')."""
    from importlib.util import find_spec

    missing = [name for name in ("distributed", "pandas", "pyarrow") if find_spec(name) is None]
    if missing:
        raise InputError(f"wmm sweep needs {', '.join(missing)}: pip install 'wmm[sweep]'")
    out = check_output_folder(args.out, (*TABLE_FILES, *(f"{n}.png" for n in SWEEP_FIGURES)),
                              "output folder (--out)")
    sweep, _ = load_sweep(args.sweep)
    say(f"Sweep {sweep.title} ({sweep.source}): {len(sweep.runs)} run(s), "
        f"{sweep.combine} of {', '.join(f'{a.name} ({len(a.values)})' for a in sweep.axes)}")
    if not args.verbose:
        for name in _DASK_LOGGERS:
            logging.getLogger(name).setLevel(logging.CRITICAL)
    with open_client(args.workers, args.scheduler,
                     logging.WARNING if args.verbose else logging.CRITICAL) as client:
        count = len(client.scheduler_info()["workers"])
        where = (f"the scheduler {args.scheduler}" if args.scheduler else "a local cluster")
        say(f"  on {where}, {count} worker(s) now; table and plots in {out}/")
        bar = _RunBar(len(sweep.runs), not args.quiet)
        started = time.perf_counter()
        try:
            with during_run():
                report = run_sweep(sweep, out, client, progress=bar, stop=stop,
                                   run_folders=args.run_folders)
        finally:
            bar.close()
        seconds = time.perf_counter() - started
    write_sweep_plots(out, frame(report.rows), sweep)
    for line in report_lines(report, seconds):
        say(line)
    return report.status
