"""Goal configurations: the whole-body pose q_d to plan to, for a task goal X_d.

X_d = [x_A, y_A, z_A, φ] (eq. 5) fixes the heading and the end-effector position; for the paper's
robot it fixes θ2 (sin θ2 = (z_A − z_1)/l2) and the horizontal distance l2 cos θ2 from C to A,
not θ1: the base may stand anywhere on a circle around A (README, Findings). A redundant robot
(TIAGo) has a family of arm postures besides. Candidates are found by the inverse task map
(wmm.model.inverse_task, within the joint limits) from guesses whose base stands on rings around
A, at every angle; each candidate is kept when

- its whole body (the collision model and the end-effector ball, wmm.world.proximity) clears
  every obstacle by at least ``margin``, the obstacles placed where they are at ``arrival``
  (moving ones: the time the robot is expected there),
- it stands: with ``upright`` given (m), the static tip margin (the centre of mass's ground
  projection inside the support polygon, wmm.dynamics.contact.static_margin) is at least that,
- it is not singular: σ_min(J(q)) ≥ ``min_singular_value`` (the final approach uses J),
- it is well conditioned: σ_min(J(q)) ≥ WELL_CONDITIONED × the largest σ_min among those kept.
  The APF law settles the last centimetres (wmm.control.tracking), and near a singular goal
  configuration — for the paper's robot θ1 = ±90°, det J = l2² c2² cos θ1 — the goal circle meets
  a family of rest states off the goal (docs/errata.md, Appendix B): no potential term removes
  them, but choosing θ1 does. Near a regular point of the goal circle (J invertible) the APF's
  closed loop, SᵀMS v̇ + (Coriolis) = Jᵀ(K e − K_D Ẋ) at rest-compensated gravity, linearizes to
  a damped spring in X with one zero mode along the circle: the circle is a normally attracting
  manifold of rest states there, so a hand-over close to it ends on it, i.e. at X_d,

and the kept one minimizes the base's travel from the start plus the arm's joint travel, less a
reward for clearance up to ``margin`` + 0.5 m. No candidate is a one-line InputError before any
simulation starts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wmm.dynamics.contact import static_margin
from wmm.errors import InputError
from wmm.model.robot import Robot
from wmm.world.obstacles import World
from wmm.world.proximity import ObstacleDistances

CLEARANCE_REWARD = 2.0
"""m of base travel traded for 1 m of clearance (up to 0.5 m above the margin)."""
WELL_CONDITIONED = 0.5
"""Candidates with σ_min(J) below this share of the best one's are not chosen."""


@dataclass(frozen=True)
class GoalConfiguration:
    """The chosen q_d, its clearance, and how many candidates were tried and kept."""

    q: np.ndarray
    clearance: float
    tried: int
    kept: int


def _reach(robot: Robot, q: np.ndarray) -> float:
    """Horizontal distance from C to the end effector A at q."""
    return float(np.hypot(*(robot.task(q)[:2] - q[:2])))


def goal_configuration(robot: Robot, world: World, X_d: np.ndarray, q_start: np.ndarray,
                       margin: float, arrival: float = 0.0, candidates: int = 48,
                       min_singular_value: float = 1e-3,
                       rng: np.random.Generator | None = None,
                       upright: float | None = None) -> GoalConfiguration:
    """The goal configuration (see the module docstring)."""
    rng = np.random.default_rng(0) if rng is None else rng
    X_d = np.asarray(X_d, dtype=float)
    distances = ObstacleDistances(robot, world) if world.obstacles else None
    reach = max(_reach(robot, q_start), 0.05)
    kept: list[tuple[float, np.ndarray, float, float]] = []  # (score, q, clearance, σ_min)
    for k in range(candidates):
        angle = 2 * np.pi * k / candidates
        radius = reach * (1.0 if k % 2 == 0 else rng.uniform(0.5, 1.2))
        guess = robot.random_configuration(rng) if k % 3 else q_start.copy()
        guess[:2] = X_d[:2] - radius * np.array([np.cos(angle), np.sin(angle)])
        wheels = list(robot.wheel_indices)
        guess[wheels] = q_start[wheels]
        try:
            q = robot.inverse_task(X_d, {}, guess=guess)
        except InputError:
            continue
        clearance = np.inf if distances is None else distances.clearance(q, arrival)
        sigma = np.linalg.svd(robot.task_jacobian(q), compute_uv=False).min()
        if clearance < margin or sigma < min_singular_value or (
                upright is not None and static_margin(robot, q) < upright):
            continue
        arm = list(robot.arm_indices)
        travel = float(np.hypot(*(q[:2] - q_start[:2])) + np.abs(q[arm] - q_start[arm]).sum())
        kept.append((travel - CLEARANCE_REWARD * min(clearance - margin, 0.5), q, clearance,
                     sigma))
    if not kept:
        raise InputError(f"goal X = {np.round(X_d[:3], 4).tolist()} (φ {np.degrees(X_d[3]):.4g}°):"
                         f" no goal configuration clears the obstacles by {margin:g} m within "
                         f"the joint limits"
                         f"{'' if upright is None else f' and stands (tip margin ≥ {upright:g} m)'}"
                         f" ({candidates} candidates tried)")
    conditioned = WELL_CONDITIONED * max(sigma for *_, sigma in kept)
    best = min((c for c in kept if c[3] >= conditioned), key=lambda c: c[0])
    return GoalConfiguration(best[1], float(best[2]), candidates, len(kept))
