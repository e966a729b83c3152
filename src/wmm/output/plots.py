"""The figures of a run, as matplotlib Figures; ``write_plots`` saves them as PNG, atomically.

- ``wheel_torques``: τ_r, τ_l (N m) on one axis;
- ``link_torques``: one axis per driven joint, each in its own unit (N m for a revolute joint,
  N for a prismatic one) and scale, so a small torque is not a flat line beside a large one;
- ``task``: X(t) = [x_A, y_A, z_A, φ] against the goal X_d;
- ``lyapunov``: the monitored function V(t) (log scale);
- ``top_view``: base and end-effector paths from above, start and end of both marked, platform
  heading arrows;
- ``lateral_force``: λ(t), the constraint forces of eq. (9) (wmm.dynamics.kkt);
- ``ground_contact``: the normal load per contact, the tyres' friction use (1: the
  tyre slips) and the tip margin (< 0: the ZMP is outside the support polygon) and force angle
  (wmm.dynamics.contact); a note instead for a robot without a support polygon.

Every time plot shades the passages near det J = 0 (wmm.simulation.singularity), where the
paper's task-space form breaks. Legends sit outside the axes, off the data.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from wmm.files.atomic import write_atomic
from wmm.model.robot import Robot
from wmm.simulation.simulate import SimulationOptions
from wmm.simulation.singularity import SingularityPassage, singularity_passages

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FIGURES = ("wheel_torques", "link_torques", "task", "lyapunov", "top_view", "lateral_force",
           "ground_contact")
"""The figure names; each is written as NAME.png."""


def _pyplot() -> ModuleType:
    """matplotlib's pyplot on the Agg backend, imported at the first figure: a run that writes
    no plots (a sweep's worker, a benchmark) never loads matplotlib."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot

    return matplotlib.pyplot


def _outside_legend(ax: Axes) -> None:
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)


def _mark_passages(ax: Axes, passages: Sequence[SingularityPassage], label: bool) -> None:
    """Shade each passage near det J = 0 (at least a hairline where it is one sample long)."""
    for k, passage in enumerate(passages):
        ax.axvspan(passage.t_start, passage.t_end, color="tab:red", alpha=0.15, lw=0)
        ax.axvline(passage.t_min, color="tab:red", lw=0.6, alpha=0.6,
                   label="near det J = 0" if label and k == 0 else None)


def _time_axes(rows: int, height: float) -> tuple[Figure, list[Axes]]:
    fig, axes = _pyplot().subplots(rows, 1, figsize=(7.5, height), sharex=True, squeeze=False,
                             layout="constrained")
    axes[-1, 0].set_xlabel("t (s)")
    return fig, list(axes[:, 0])


def _curves(t: np.ndarray, columns: np.ndarray, labels: Sequence[str], ylabel: str, title: str,
            passages: Sequence[SingularityPassage]) -> Figure:
    """Several time series on one axis, passages shaded, legend outside."""
    fig, (ax,) = _time_axes(1, 3.4)
    for column, label in zip(columns.T, labels, strict=True):
        ax.plot(t, column, label=label)
    _mark_passages(ax, passages, label=True)
    ax.set(ylabel=ylabel, title=title)
    ax.grid(alpha=0.3)
    if len(labels) or passages:
        _outside_legend(ax)
    return fig


def wheel_torques(arrays: dict[str, np.ndarray],
                  passages: Sequence[SingularityPassage] = (),
                  labels: Sequence[str] = ("τ_r (right)", "τ_l (left)")) -> Figure:
    """The wheel torques (τ_r and τ_l; one per wheel of an omnidirectional base) against time."""
    return _curves(arrays["t"], arrays["tau"][:, :len(labels)], labels,
                   "torque (N m)", "Wheel torques", passages)


def joint_unit(robot: Robot, joint: str) -> str:
    """The unit of a joint's input: N m (revolute) or N (prismatic)."""
    return "N m" if robot.is_revolute(joint) else "N"


def link_torques(robot: Robot, arrays: dict[str, np.ndarray],
                 passages: Sequence[SingularityPassage] = ()) -> Figure:
    """One axis per driven joint (τ[2:]), each with its own unit and scale."""
    names = robot.arm_joint_names
    fig, axes = _time_axes(len(names), 1.2 + 1.3 * len(names))
    for k, (ax, name) in enumerate(zip(axes, names, strict=True)):
        ax.plot(arrays["t"], arrays["tau"][:, len(robot.wheel_names) + k], color=f"C{k % 10}")
        _mark_passages(ax, passages, label=False)
        ax.set_ylabel(f"{name}\n({joint_unit(robot, name)})", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle("Joint inputs (torque, or force for a prismatic joint)")
    return fig


def task(arrays: dict[str, np.ndarray], goal: np.ndarray,
         passages: Sequence[SingularityPassage] = ()) -> Figure:
    """X(t) against X_d, one axis per task coordinate (φ in degrees)."""
    fig, axes = _time_axes(4, 7.5)
    scale = (1.0, 1.0, 1.0, 180 / np.pi)
    labels = ("x_A (m)", "y_A (m)", "z_A (m)", "φ (deg)")
    for k, (ax, column, target) in enumerate(zip(axes, arrays["X"].T, goal, strict=True)):
        ax.plot(arrays["t"], scale[k] * column, label="X(t)")
        ax.axhline(scale[k] * target, color="k", ls="--", lw=1, label="goal X_d")
        _mark_passages(ax, passages, label=k == 0)
        ax.set_ylabel(labels[k])
        ax.grid(alpha=0.3)
    _outside_legend(axes[0])
    fig.suptitle("Task coordinates against the goal")
    return fig


def lyapunov(arrays: dict[str, np.ndarray],
             passages: Sequence[SingularityPassage] = ()) -> Figure:
    """The monitored Lyapunov function V(t), log scale."""
    fig, (ax,) = _time_axes(1, 3.4)
    ax.semilogy(arrays["t"], np.maximum(arrays["V"], 1e-300))
    _mark_passages(ax, passages, label=True)
    ax.set(ylabel="V (J)", title="Lyapunov function V (potential + kinetic energy)")
    ax.grid(alpha=0.3, which="both")
    if passages:
        _outside_legend(ax)
    return fig


def top_view(arrays: dict[str, np.ndarray], goal: np.ndarray) -> Figure:
    """The paths of the base point C and the end effector A seen from above."""
    q, X = arrays["q"], arrays["X"]
    fig, ax = _pyplot().subplots(figsize=(7.5, 6), layout="constrained")
    ax.plot(q[:, 0], q[:, 1], color="tab:blue", label="base C")
    ax.plot(X[:, 0], X[:, 1], color="tab:orange", label="end effector A")
    ax.plot(*q[0, :2], "s", color="tab:blue", mfc="white", label="base start")
    ax.plot(*q[-1, :2], "s", color="tab:blue", label="base end")
    ax.plot(*X[0, :2], "o", color="tab:orange", mfc="white", label="end effector start")
    ax.plot(*goal[:2], "r*", ms=12, label="goal")
    step = max(len(q) // 15, 1)
    ax.quiver(q[::step, 0], q[::step, 1], np.cos(q[::step, 2]), np.sin(q[::step, 2]),
              width=0.004, scale=25, color="tab:blue", alpha=0.5)
    ax.set(xlabel="x (m)", ylabel="y (m)", title="Top view (arrows: platform heading)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    _outside_legend(ax)
    return fig


def lateral_force(arrays: dict[str, np.ndarray],
                  passages: Sequence[SingularityPassage] = ()) -> Figure:
    """λ(t): the tyres' lateral force, and with wheels as joints the two rolling forces."""
    lam = arrays["lam"].reshape(len(arrays["t"]), -1)
    labels = ("λ lateral", "λ right wheel", "λ left wheel")[:lam.shape[1]]
    title = "Constraint forces of eq. (9)" if lam.shape[1] else (
        "No constraint forces: an omnidirectional base has no rolling constraint (m = 0)")
    return _curves(arrays["t"], lam, labels, "constraint force λ (N)", title, passages)


def ground_contact(robot: Robot, arrays: dict[str, np.ndarray],
                   passages: Sequence[SingularityPassage] = ()) -> Figure:
    """Normal loads, friction use, tip margin and force angle against time."""
    if "tip_margin" not in arrays or robot.support is None:
        fig, ax = _pyplot().subplots(figsize=(7.5, 2), layout="constrained")
        ax.axis("off")
        ax.text(0.5, 0.5, "no support polygon: give [base] casters in the robot description"
                if robot.support is None else "no contact outputs in these results",
                ha="center", va="center")
        return fig
    t = arrays["t"]
    fig, axes = _time_axes(3, 8.0)
    panels = [(arrays["normal_load"], robot.support.names, "normal load N (N)", 0.0),
              (arrays["friction_use"], ("right wheel", "left wheel")
               if robot.base_kind == "differential" else robot.support.names[:robot.support.tyres],
               "friction use ‖f_t‖ / (μ N)", 1.0),
              (np.column_stack((arrays["tip_margin"], arrays["force_angle"])),
               ("tip margin (m)", "force angle (rad)"), "tip margin, force angle", 0.0)]
    for k, (ax, (columns, labels, ylabel, line)) in enumerate(zip(axes, panels, strict=True)):
        for column, label in zip(columns.T, labels, strict=True):
            ax.plot(t, column, lw=1.0, label=label)
        ax.axhline(line, color="black", lw=0.6, ls="--")
        _mark_passages(ax, passages, label=k == 0)
        ax.set(ylabel=ylabel)
        ax.grid(alpha=0.3)
        _outside_legend(ax)
    axes[0].set_title("Ground contact (dashed: no load; slip at friction use 1; tipping at 0)")
    return fig


def figures(robot: Robot, arrays: dict[str, np.ndarray], goal: np.ndarray,
            singularity_threshold: float = SimulationOptions.singularity_threshold
            ) -> dict[str, Figure]:
    """Every figure of a run, by name (FIGURES). The caller owns (and closes) them."""
    passages = singularity_passages(arrays["t"], arrays["detJ"], arrays["q"],
                                    singularity_threshold)
    labels = ("τ_r (right)", "τ_l (left)") if robot.base_kind == "differential" else tuple(
        f"τ {name}" for name in robot.wheel_names)
    return {"wheel_torques": wheel_torques(arrays, passages, labels),
            "link_torques": link_torques(robot, arrays, passages),
            "task": task(arrays, goal, passages),
            "lyapunov": lyapunov(arrays, passages),
            "top_view": top_view(arrays, goal),
            "lateral_force": lateral_force(arrays, passages),
            "ground_contact": ground_contact(robot, arrays, passages)}


def save_png(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` atomically and close it."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    _pyplot().close(fig)
    return write_atomic(path, lambda f: f.write(buffer.getvalue()))


def write_plots(out: str | Path, robot: Robot, arrays: dict[str, np.ndarray], goal: np.ndarray,
                singularity_threshold: float = SimulationOptions.singularity_threshold
                ) -> list[Path]:
    """Write every figure into ``out`` as NAME.png; return their paths."""
    made = figures(robot, arrays, goal, singularity_threshold)
    return [save_png(fig, Path(out) / f"{name}.png") for name, fig in made.items()]
