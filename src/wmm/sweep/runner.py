"""The sweep's runner on dask.distributed: every run a task, the rows collected as they finish.

:func:`open_client` gives the cluster: a ``LocalCluster`` of N worker processes (one thread
each; N = the cores by default), or the scheduler at an address (``dask scheduler`` /
``dask worker``, dask-jobqueue: docs/sweeps.md). :func:`run_sweep` takes any Client — the code
path is the same for both, and for an in-process cluster (``LocalCluster(processes=False)``).

- Each run is one task (``wmm.sweep.task.execute``, submitted through :class:`Tasks`) keyed by
  its hash; a task that raises is
  retried ``Sweep.retries`` times (the run itself catches its errors: a failed run is a row), and
  the scheduler reschedules the tasks of a worker that is lost. A run the cluster gives up on
  (``KilledWorker``: it killed its workers ``distributed.scheduler.allowed-failures`` times) is
  a row with ``failed_by = "cluster"``.
- Resume: the runs already in DIR/runs.parquet (by hash) are not submitted again, except those
  the cluster lost. A table with runs that are not in the sweep is refused (another sweep's
  folder).
- The table is rewritten (atomically, wmm.sweep.table) at most every FLUSH_SECONDS and at the
  end. ``stop()`` is asked while waiting (the CLI's Ctrl-C and SIGTERM): a status ends the sweep
  at once, the unfinished tasks are cancelled and every finished row is written; a
  KeyboardInterrupt does the same and is raised again.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from wmm.errors import InputError
from wmm.files.paths import check_output_folder
from wmm.sweep.file import RunSpec, Sweep
from wmm.sweep.table import TABLE_FILES, read_rows, write_table
from wmm.sweep.task import FAILED_BY_CLUSTER, error_text, execute, row_head

if TYPE_CHECKING:
    from distributed import Client, Future

FLUSH_SECONDS = 2.0
"""The table is rewritten at most this often while the sweep runs (and always at its end)."""
POLL_SECONDS = 0.02
"""How often finished runs are looked for and ``stop()`` is asked (s)."""


@contextmanager
def open_client(workers: int | None = None, scheduler: str | None = None,
                worker_logs: int = logging.CRITICAL) -> Iterator[Client]:
    """A Dask client: on the scheduler at ``scheduler`` (tcp://host:8786), else on a new
    LocalCluster of ``workers`` processes (default: the cores), closed on exit; its workers
    log only from the level ``worker_logs`` on (by default not the heartbeats that fail while
    the cluster shuts down: a lost run is a row of the table anyway)."""
    import os

    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler} ({exc})") from None
        with client:
            yield client
        return
    count = workers if workers is not None else os.cpu_count() or 1
    with LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                      dashboard_address="127.0.0.1:0", silence_logs=worker_logs) as cluster, \
            Client(cluster) as client:
        yield client


@dataclass
class SweepReport:
    """What a sweep did: its rows (old and new), how many ran now, how it ended."""

    rows: list[dict[str, Any]]
    ran: int
    skipped: int
    status: str
    """'completed', or the status ``stop()`` gave ('interrupted', 'terminated')."""


def pending_runs(sweep: Sweep, rows: list[dict[str, Any]], out: Path) -> list[RunSpec]:
    """The runs of ``sweep`` not yet in ``rows`` (a row the cluster lost counts as not run)."""
    ids = {run.run_id for run in sweep.runs}
    foreign = [row["run_id"] for row in rows if row["run_id"] not in ids]
    if foreign:
        raise InputError(f"{out / TABLE_FILES[0]} holds {len(foreign)} run(s) that are not in "
                         f"{sweep.source} (another sweep's folder?); use another --out")
    done = {row["run_id"] for row in rows if row["failed_by"] != FAILED_BY_CLUSTER}
    return [run for run in sweep.runs if run.run_id not in done]


class Tasks:
    """``function(item, *args)`` for every item, as Dask tasks on ``client``; :meth:`results`
    yields (item, value) as they finish. Used by :func:`run_sweep` and by any batch of runs
    (benchmarks/bench_obstacles.py).

    A task that raises is retried ``retries`` times; one that still fails (or that the cluster
    gave up on: ``KilledWorker``) gives ``lost(item, exception)`` as its value, or raises when
    ``lost`` is None. ``keys`` names the tasks (default: Dask's, unique per submission).
    """

    def __init__(self, client: Client, function: Callable[..., Any], items: Sequence[Any],
                 args: tuple[Any, ...] = (), retries: int = 0,
                 keys: Callable[[Any], str] | None = None,
                 lost: Callable[[Any, BaseException], Any] | None = None):
        self.client, self.lost = client, lost
        self.futures: dict[Future, Any] = {
            client.submit(function, item, *args, pure=False, retries=retries,
                          **({"key": keys(item)} if keys else {})): item for item in items}
        self.status = "completed"
        """'completed', or the status ``stop()`` gave when :meth:`results` ended early."""

    def results(self, stop: Callable[[], str | None] | None = None) -> Iterator[tuple[Any, Any]]:
        """(item, value) as each task finishes; ``stop()`` is asked every POLL_SECONDS: a
        status ends the iteration (and is kept in :attr:`status`)."""
        from distributed import as_completed

        finished = as_completed(self.futures)
        while not finished.is_empty():
            requested = stop() if stop is not None else None
            if requested:
                self.status = requested
                return
            if not finished.has_ready():
                time.sleep(POLL_SECONDS)
                continue
            for future in finished.next_batch(block=False):
                item = self.futures[future]
                if future.status == "finished" or self.lost is None:
                    yield item, future.result()
                elif future.status == "error":
                    yield item, self.lost(item, future.exception())
                elif future.status == "cancelled":
                    yield item, self.lost(item, RuntimeError("the cluster cancelled the run"))
                else:  # it finished, then its result was lost with a worker: being recomputed
                    finished.add(future)

    def cancel(self) -> None:
        """Cancel the tasks not finished yet."""
        self.client.cancel(list(self.futures))

    def __enter__(self) -> Tasks:
        return self

    def __exit__(self, *exc: object) -> None:
        self.cancel()


def _lost_row(run: RunSpec, exception: BaseException) -> dict[str, Any]:
    return {**row_head(run), "error": error_text(exception), "failed_by": FAILED_BY_CLUSTER}


def run_sweep(sweep: Sweep, out: str | Path, client: Client,
              progress: Callable[[int, int], None] | None = None,
              stop: Callable[[], str | None] | None = None,
              run_folders: bool = False,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> SweepReport:
    """Run the sweep's pending runs on ``client``, writing DIR/runs.parquet and runs.csv.

    ``progress(done, total)`` after each finished run; ``on_row(row)`` with each new row;
    ``run_folders``: each run's result files in DIR/runs/<run_id>/ (DIR must be on a file
    system every worker sees).
    """
    out = check_output_folder(out, TABLE_FILES)
    previous = read_rows(out)
    todo = pending_runs(sweep, previous, out)
    rerun = {run.run_id for run in todo}
    rows = [row for row in previous if row["run_id"] not in rerun]
    skipped, total = len(rows), len(rows) + len(todo)
    folder = str((out / "runs").resolve()) if run_folders else None
    written = time.monotonic()
    try:
        with Tasks(client, execute, todo, (folder,), sweep.retries,
                   lambda run: f"wmm-run-{run.run_id}", _lost_row) as tasks:
            if progress is not None:
                progress(len(rows), total)
            for _, row in tasks.results(stop):
                rows.append(row)
                if on_row is not None:
                    on_row(row)
                if progress is not None:
                    progress(len(rows), total)
                if time.monotonic() - written > FLUSH_SECONDS:
                    write_table(out, rows)
                    written = time.monotonic()
    finally:
        write_table(out, rows)
    return SweepReport(rows, len(rows) - skipped, skipped, tasks.status)
