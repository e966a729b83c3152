"""Sweeps: many runs of one scenario, over axes of its keys, on a Dask cluster (docs/sweeps.md).

- :mod:`wmm.sweep.file`: the sweep file (base scenario, robot, axes, grid or zip) and the runs
  it resolves to, each validated and keyed by the hash of its resolved scenario;
- :mod:`wmm.sweep.task`: one run on a worker → one table row (the summary's fields);
- :mod:`wmm.sweep.runner`: the runs as dask.distributed tasks (a LocalCluster, or a scheduler
  by its address), resume, retries, Ctrl-C;
- :mod:`wmm.sweep.table`: runs.parquet and runs.csv, written atomically;
- :mod:`wmm.sweep.plots`: success per axis value, time-to-goal distributions, a 2-D heat map;
- :mod:`wmm.sweep.command`: ``wmm sweep`` (its arguments are registered in wmm.cli).

May import :mod:`wmm.run` and everything below it (docs/architecture.md). Dask, pandas and
pyarrow are imported only inside the functions that need them (runner, table), so
importing this package, like ``wmm simulate``, does not load them.
"""

from wmm.sweep.file import RunSpec, Sweep, load_sweep

__all__ = ["RunSpec", "Sweep", "load_sweep"]
