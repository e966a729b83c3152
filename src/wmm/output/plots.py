"""The figures of a run (PNG, written atomically).

wheel_torques.png (paper Fig. 2), link_torques.png (Fig. 3), task.png (X(t) against X_d),
lyapunov.png (V(t)), top_view.png (base and end-effector paths seen from above);
lateral_force.png (λ(t), the multiplier of eq. 9, see wmm.dynamics.kkt) by write_lateral_force.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from wmm.files.atomic import write_atomic
from wmm.model.robot import Robot


def _save(fig: Figure, path: Path) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return write_atomic(path, lambda f: f.write(buffer.getvalue()))


def _torques(t: np.ndarray, tau: np.ndarray, labels: list[str], title: str) -> Figure:
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for column, label in zip(tau.T, labels, strict=True):
        ax.plot(t, column, label=label)
    ax.set(xlabel="t (s)", ylabel="torque (N m)", title=title)
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def write_plots(out: str | Path, robot: Robot, arrays: dict[str, np.ndarray],
                goal: np.ndarray) -> list[Path]:
    """Write the five figures into ``out``; return their paths."""
    out = Path(out)
    t, tau, X, q = arrays["t"], arrays["tau"], arrays["X"], arrays["q"]
    arm = robot.arm_joint_names
    written = [
        _save(_torques(t, tau[:, :2], ["τ_r", "τ_l"], "Wheel torques (paper Fig. 2)"),
              out / "wheel_torques.png"),
        _save(_torques(t, tau[:, 2:], [f"τ_{name}" for name in arm],
                       "Joint torques (paper Fig. 3)"), out / "link_torques.png"),
    ]
    fig, axes = plt.subplots(4, 1, figsize=(7, 7.5), sharex=True)
    scale = [1, 1, 1, 180 / np.pi]
    for ax, column, target, label, k in zip(axes, X.T, goal, ["x_A (m)", "y_A (m)", "z_A (m)",
                                                              "φ (deg)"], scale, strict=True):
        ax.plot(t, k * column, label="X(t)")
        ax.axhline(k * target, color="k", ls="--", lw=1, label="X_d")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Task coordinates against the goal")
    written.append(_save(fig, out / "task.png"))

    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.semilogy(t, np.maximum(arrays["V"], 1e-300))
    ax.set(xlabel="t (s)", ylabel="V (J)", title="Lyapunov function V = φ_art + ½ vᵀSᵀMSv")
    ax.grid(alpha=0.3, which="both")
    written.append(_save(fig, out / "lyapunov.png"))

    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(q[:, 0], q[:, 1], label="base C")
    ax.plot(X[:, 0], X[:, 1], label="end effector A")
    ax.plot(*X[0, :2], "go", label="start")
    ax.plot(*goal[:2], "r*", ms=12, label="goal")
    step = max(len(t) // 15, 1)
    ax.quiver(q[::step, 0], q[::step, 1], np.cos(q[::step, 2]), np.sin(q[::step, 2]),
              width=0.004, scale=25, color="tab:blue", alpha=0.6)
    ax.set(xlabel="x (m)", ylabel="y (m)", title="Top view (arrows: platform heading)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    written.append(_save(fig, out / "top_view.png"))
    return written


def write_lateral_force(out: str | Path, arrays: dict[str, np.ndarray]) -> Path:
    """lateral_force.png: the recorded λ(t) (array ``lam``): the tyres' lateral force, and with
    wheels as joints also the two rolling-constraint forces (wmm.dynamics.kkt)."""
    fig, ax = plt.subplots(figsize=(7, 3.6))
    lam = arrays["lam"].reshape(len(arrays["t"]), -1)
    for column, label in zip(lam.T, ("λ lateral", "λ right wheel", "λ left wheel"), strict=False):
        ax.plot(arrays["t"], column, label=label)
    ax.set(xlabel="t (s)", ylabel="constraint force λ (N)",
           title="Lateral wheel force (multiplier of eq. 9)")
    ax.grid(alpha=0.3)
    if lam.shape[1] > 1:
        ax.legend()
    return _save(fig, Path(out) / "lateral_force.png")
