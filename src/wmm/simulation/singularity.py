"""Passages near kinematic singularities of the task Jacobian.

For the paper's robot det J = l2² cos²θ2 cos θ1 (checked in tests against Pinocchio): J is
singular when the arm points across the heading (θ1 = ±90°, the base cannot move the end
effector sideways) or straight up or down (θ2 = ±90°). The simulator integrates the
reduced-velocity form, which never inverts J, so it passes through; this module reports when
and where |det J| fell below a threshold, and whether det J changed sign (J went through
singular rather than grazing it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wmm.model.robot import Robot


@dataclass(frozen=True)
class SingularityPassage:
    """One interval of time with |det J| below the threshold."""

    t_start: float
    t_end: float
    t_min: float
    det_min: float
    q_at_min: list[float]
    crossed: bool

    def describe(self, robot: Robot) -> str:
        """One line for the printed summary (angles in degrees, README "Units")."""
        where = ", ".join(
            f"{name}={math.degrees(value):.4g}°" if robot.is_revolute(name) else
            f"{name}={value:.4g} m" for name, value in zip(robot.joint_names, self.q_at_min,
                                                           strict=True))
        kind = "crossed" if self.crossed else "grazed"
        return (f"{kind} det J = 0 between t={self.t_start:.3f} s and t={self.t_end:.3f} s "
                f"(|det J| min {abs(self.det_min):.3g} at t={self.t_min:.3f} s: {where})")


def singularity_passages(t: np.ndarray, det: np.ndarray, q: np.ndarray,
                         threshold: float) -> list[SingularityPassage]:
    """The maximal intervals where |det J| < threshold, in time order."""
    near = np.abs(det) < threshold
    passages = []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], near.astype(int), [0]])))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        window = slice(start, stop)
        lowest = start + int(np.argmin(np.abs(det[window])))
        before, after = det[max(start - 1, 0)], det[min(stop, len(det) - 1)]
        passages.append(SingularityPassage(
            t_start=float(t[start]), t_end=float(t[stop - 1]), t_min=float(t[lowest]),
            det_min=float(det[lowest]), q_at_min=[float(x) for x in q[lowest]],
            crossed=bool(np.sign(before) != np.sign(after) and before * after != 0)))
    return passages
