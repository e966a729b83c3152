"""The inverse task map: a configuration q with X(q) = X_d, within the joint limits.

X = [x_A, y_A, z_A, φ] (eq. 5) fixes φ and the end-effector position but not where the base
stands (one more choice is needed, see :func:`inverse_task`). The free joints are solved by
damped Gauss–Newton on ½‖X_d − X(q)‖², projected onto the model's position limits.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from wmm.errors import InputError, shown

if TYPE_CHECKING:
    from wmm.model.robot import Robot

_YAW = 2


def inverse_task(robot: Robot, X: np.ndarray, fixed: Mapping[str, float],
                 guess: np.ndarray | None = None, tol: float = 1e-12) -> np.ndarray:
    """A configuration q with task(q) = X, given the joints in ``fixed``.

    X fixes φ and the end-effector position but not where the base stands: the paper's
    robot has 5 coordinates for 4 task values, so one more choice is needed — the base
    position (``fixed={"x": ..., "y": ...}``, then θ1 and θ2 follow) or θ1
    (``fixed={"theta1": ...}``, then x, y and θ2 follow). The remaining joints are solved
    by damped Gauss–Newton projected onto the model's position limits: the joints after
    the base stay in [lower, upper] (x, y and joints with infinite limits are free). Each
    step holds the joints on a bound that the descent direction Jᵀe points out of, solves
    the damped normal equations for the others and clamps the result into the box (a
    projected Newton step with an active set). It starts from ``guess`` clamped into the
    box (default: the neutral pose with the bounded joints mid-range, since a start on a
    bound can stall). Wheel angles are not solved for (they do not move the end effector)
    and keep their guess/neutral value; ``fixed`` values are taken as given. An X not
    reached within the limits (unreachable, or a local minimum of the residual on a
    bound) raises :class:`InputError`.
    """
    X = np.asarray(X, dtype=float)
    if X.shape != (4,) or not np.all(np.isfinite(X)):
        raise InputError(f"task position must be 4 finite numbers, got {shown(X.tolist())}")
    names = robot.joint_names
    unknown = sorted(set(fixed) - set(names))
    if unknown:
        raise InputError(f"unknown joint(s) {shown(unknown)}; joints are {names}")
    free = [i for i, name in enumerate(names)
            if name not in fixed and i != _YAW and i not in robot.wheel_indices]
    lower, upper = robot.model.lowerPositionLimit[free], robot.model.upperPositionLimit[free]
    base = np.array(free) < _YAW  # x, y: the placeholder limits of the planar joints
    lower, upper = np.where(base, -np.inf, lower), np.where(base, np.inf, upper)
    if guess is None:  # neutral, bounded joints mid-range (a start on a bound stalls)
        q = pin.neutral(robot.model)
        bounded = np.isfinite(lower) & np.isfinite(upper)
        q[np.array(free, dtype=int)[bounded]] = (lower[bounded] + upper[bounded]) / 2
    else:
        q = np.array(guess, dtype=float)
    q[_YAW] = X[3]
    for name, value in fixed.items():
        q[names.index(name)] = value
    q[free] = np.clip(q[free], lower, upper)
    for _ in range(100):
        error = X[:3] - robot.task(q)[:3]
        if np.linalg.norm(error) < tol:
            break
        Jf = robot.task_jacobian_full(q)[:3, free]
        gradient = Jf.T @ error  # the descent direction of ½‖e‖²
        held = ((q[free] <= lower) & (gradient < 0)) | ((q[free] >= upper) & (gradient > 0))
        Jm = Jf[:, ~held]
        step = np.zeros(len(free))
        step[~held] = np.linalg.solve(Jm.T @ Jm + 1e-9 * np.eye(len(Jm.T)), Jm.T @ error)
        q[free] = np.clip(q[free] + step, lower, upper)
    residual = float(np.linalg.norm(X[:3] - robot.task(q)[:3]))
    if residual > 1e-9:
        raise InputError(f"task position {X[:3].tolist()} is unreachable with {dict(fixed)}"
                         f" within the joint limits (residual {residual:.3g} m)")
    return q
