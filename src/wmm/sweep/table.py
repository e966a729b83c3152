"""The sweep's table: one row per run in DIR/runs.parquet and DIR/runs.csv, written atomically.

Rows (wmm.sweep.task) are ordered by their index in the sweep; a cell that is a list (an axis
value such as K = [1, 1, 1, 1]) is stored as JSON text, so both files hold the same columns.
Each write replaces both files through wmm.files.atomic: an interrupted sweep leaves the table of
its last write, never a half-written file. :func:`read_rows` reads runs.parquet back, for resume.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from wmm.errors import InputError
from wmm.files.atomic import write_atomic

if TYPE_CHECKING:
    import pandas as pd

TABLE_FILES = ("runs.parquet", "runs.csv")


def _cell(value: Any) -> Any:
    return json.dumps(value) if isinstance(value, list | tuple) else value


def frame(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """The rows as a DataFrame, by index in the sweep, the columns in the order they first
    appear in that order (the same table whichever order the runs finished in); missing fields
    are empty (NaN / None)."""
    import pandas as pd

    ordered = sorted(rows, key=lambda row: row["index"])
    return pd.DataFrame([{name: _cell(value) for name, value in row.items()} for row in ordered])


def write_table(out: Path, rows: list[dict[str, Any]]) -> pd.DataFrame:
    """Write runs.parquet and runs.csv into ``out`` (each atomically); return the table."""
    table = frame(rows)

    def parquet(f: IO[bytes]) -> None:
        table.to_parquet(f, index=False)

    def csv(f: IO[bytes]) -> None:
        f.write(table.to_csv(index=False).encode())

    write_atomic(out / TABLE_FILES[0], parquet)
    write_atomic(out / TABLE_FILES[1], csv)
    return table


def read_rows(out: Path) -> list[dict[str, Any]]:
    """The rows of ``out/runs.parquet`` ([] if there is none yet), NaN as None."""
    path = out / TABLE_FILES[0]
    if not path.exists():
        return []
    import pandas as pd

    try:
        table = pd.read_parquet(path)
    except Exception as exc:
        raise InputError(f"{path}: not a sweep table ({type(exc).__name__}); use another --out"
                         ) from None
    if not {"index", "run_id", "error", "failed_by"} <= set(table.columns):
        raise InputError(f"{path}: not a sweep table (no run_id column); use another --out")
    table = table.astype(object).where(table.notna(), None)
    return [{name: value for name, value in row.items()}
            for row in table.to_dict(orient="records")]
