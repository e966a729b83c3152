"""The sweep's figures, from its table; written as PNG into DIR, atomically (wmm.output.plots).

- ``success.png``: per axis, for each of its values, the share of runs that reached the goal
  (outcome ``succeeded``: within the goal tolerance to the end, no collision) and the share that
  did so within the robot's limits (column ``success``; a run beyond a torque, speed or joint
  limit is never counted as a success), with the number of runs;
- ``time_to_goal.png``: per axis, the time to the goal tolerance of every run at each value
  (points, the median as a bar), runs that never reached it as crosses at the top with their
  count;
- ``heat_map.png`` (a grid of exactly two axes): the share of runs reaching the goal per pair of
  values, the median time to the goal written in each cell.

Values are placed in the axis' order, evenly spaced (an axis may hold numbers, names or lists).
A failed run (a row with an error) counts as not reaching the goal.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from wmm.output.plots import save_png
from wmm.sweep.file import Axis, Sweep

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

SWEEP_FIGURES = ("success", "time_to_goal", "heat_map")


def _cell_key(value: Any) -> Any:
    """An axis value as the table stores it (lists as JSON text, wmm.sweep.table)."""
    return json.dumps(value) if isinstance(value, list | tuple) else value


def _label(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    text = str(value)
    return text if len(text) <= 18 else text[:17] + "…"


def _groups(table: pd.DataFrame, axis: Axis) -> list[pd.DataFrame]:
    """The rows of each value of ``axis``, in the axis' order."""
    return [table[table[axis.name] == _cell_key(value)] for value in axis.values]


def _column(rows: pd.DataFrame, name: str) -> list[Any]:
    """A column's values (None for each row where the table has no such column: every run
    failed before its summary)."""
    return list(rows[name]) if name in rows else [None] * len(rows)


def _reached(rows: pd.DataFrame) -> np.ndarray:
    return np.array([value == "succeeded" for value in _column(rows, "outcome")], dtype=bool)


def _held(rows: pd.DataFrame) -> np.ndarray:
    return np.array([value is True or value == 1 for value in _column(rows, "success")],
                    dtype=bool)


def _times(rows: pd.DataFrame) -> np.ndarray:
    return np.array([np.nan if value is None else value
                     for value in _column(rows, "time_to_goal_s")], dtype=float)


def _axes_grid(count: int) -> tuple[Figure, list[Any]]:
    fig, axes = plt.subplots(count, 1, figsize=(7.5, 2.8 * count), squeeze=False,
                             layout="constrained")
    return fig, list(axes[:, 0])


def success_figure(table: pd.DataFrame, sweep: Sweep) -> Figure:
    fig, axes = _axes_grid(len(sweep.axes))
    for ax, axis in zip(axes, sweep.axes, strict=True):
        groups = _groups(table, axis)
        x = np.arange(len(groups))
        reached = [_reached(g).mean() if len(g) else np.nan for g in groups]
        held = [_held(g).mean() if len(g) else np.nan for g in groups]
        ax.bar(x - 0.2, reached, 0.4, label="reached the goal", color="tab:blue")
        ax.bar(x + 0.2, held, 0.4, label="… within the robot's limits", color="tab:green")
        for k, group in enumerate(groups):
            ax.annotate(f"n={len(group)}", (x[k], 1.02), ha="center", fontsize=7)
        ax.set_xticks(x, [_label(v) for v in axis.values], rotation=30 if len(x) > 8 else 0)
        ax.set_ylim(0, 1.12)
        ax.set_xlabel(axis.name)
        ax.set_ylabel("share of runs")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    axes[0].set_title(f"{sweep.title}: success per axis value")
    return fig


def time_figure(table: pd.DataFrame, sweep: Sweep) -> Figure:
    fig, axes = _axes_grid(len(sweep.axes))
    finite = _times(table)[np.isfinite(_times(table))]
    top = float(finite.max()) * 1.08 if len(finite) else 1.0
    for ax, axis in zip(axes, sweep.axes, strict=True):
        labelled: set[str] = set()

        def once(label: str, labelled: set[str] = labelled) -> str | None:
            """The legend label, on the first artist that has it only."""
            first = label not in labelled
            labelled.add(label)
            return label if first else None

        for k, group in enumerate(_groups(table, axis)):
            times = _times(group)
            reached = np.isfinite(times)
            if reached.any():
                ax.plot(np.full(reached.sum(), k), times[reached], "o", color="tab:blue",
                        alpha=0.6, ms=4, label=once("time to the goal"))
                ax.hlines(np.median(times[reached]), k - 0.3, k + 0.3, color="black",
                          label=once("median"))
            if (~reached).any():
                ax.plot(k, top, "x", color="tab:red", ms=7, label=once("not reached (count)"))
                ax.annotate(str(int((~reached).sum())), (k + 0.12, top), fontsize=7,
                            color="tab:red", va="center")
        ax.set_xticks(range(len(axis.values)), [_label(v) for v in axis.values],
                      rotation=30 if len(axis.values) > 8 else 0)
        ax.set_xlim(-0.6, len(axis.values) - 0.4)
        ax.set_ylim(0, top * 1.06)
        ax.set_xlabel(axis.name)
        ax.set_ylabel("time to goal (s)")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    axes[0].set_title(f"{sweep.title}: time to the goal tolerance")
    return fig


def heat_map_figure(table: pd.DataFrame, sweep: Sweep) -> Figure:
    rows_axis, columns_axis = sweep.axes
    share = np.full((len(rows_axis.values), len(columns_axis.values)), np.nan)
    fig, ax = plt.subplots(figsize=(2.5 + 0.9 * share.shape[1], 2.0 + 0.5 * share.shape[0]),
                           layout="constrained")
    for i, first in enumerate(_groups(table, rows_axis)):
        for j, cell in enumerate(_groups(first, columns_axis)):
            if not len(cell):
                continue
            share[i, j] = _reached(cell).mean()
            times = _times(cell)[np.isfinite(_times(cell))]
            text = f"{np.median(times):.0f} s" if len(times) else "—"
            ax.text(j, i, text, ha="center", va="center", fontsize=7)
    image = ax.imshow(share, vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
    fig.colorbar(image, ax=ax, label="share reaching the goal")
    ax.set_xticks(range(share.shape[1]), [_label(v) for v in columns_axis.values], rotation=30)
    ax.set_yticks(range(share.shape[0]), [_label(v) for v in rows_axis.values])
    ax.set_xlabel(columns_axis.name)
    ax.set_ylabel(rows_axis.name)
    ax.set_title(f"{sweep.title}\n(cells: median time to the goal)", fontsize=9)
    return fig


def write_sweep_plots(out: str | Path, table: pd.DataFrame, sweep: Sweep) -> list[Path]:
    """success.png, time_to_goal.png and, for a 2-axis grid, heat_map.png into ``out``."""
    if not len(table):
        return []
    figures = {"success": success_figure(table, sweep), "time_to_goal": time_figure(table, sweep)}
    if len(sweep.axes) == 2 and sweep.combine == "grid":
        figures["heat_map"] = heat_map_figure(table, sweep)
    return [save_png(fig, Path(out) / f"{name}.png") for name, fig in figures.items()]

