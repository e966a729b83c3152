"""Safety accounting of a run: clearance, stagnation and the outcome in summary.json.

- clearance = min over (body, obstacle) pairs of the signed distance ρ (recorded by the
  obstacle controllers), taken at every integrator step (SimulationResult.extremes); ρ ≤ 0 at
  any step is a collision. A contact shorter than one step can go unseen.
- Stagnation (a local minimum of the potential): the reduced speed ‖v‖ stays below
  STAGNATION_SPEED for STAGNATION_WINDOW seconds while the end effector is farther than the
  goal tolerance from the goal.
- outcome, in this order: "collided" (any ρ ≤ 0, never reported as success), "tipped" (the
  zero-moment point left the support polygon at a sample, tip_margin < 0: wmm.dynamics.contact;
  never a success either), then the simulator's "diverged"/"interrupted"/"terminated",
  "succeeded" (within tolerance to the end), "stagnated" (stagnant over the last window), else
  "unfinished" (still moving at t_final).
"""

from __future__ import annotations

import numpy as np

STAGNATION_SPEED = 1e-3
"""‖v‖ (m/s and rad/s mixed, as in v = [v1, v2, θ̇1, θ̇2]) below which the robot counts as stopped."""
STAGNATION_WINDOW = 5.0
"""s the robot must stay stopped away from the goal to count as stagnated."""


def _stuck(arrays: dict[str, np.ndarray], goal: np.ndarray, tolerance: float) -> np.ndarray:
    """Per sample: stopped (‖v‖ < STAGNATION_SPEED) and away from the goal."""
    return ((np.linalg.norm(arrays["v"], axis=1) < STAGNATION_SPEED)
            & (np.linalg.norm(arrays["X"][:, :3] - goal[:3], axis=1) >= tolerance))


def stagnation_time(arrays: dict[str, np.ndarray], goal: np.ndarray,
                    tolerance: float) -> float | None:
    """The first t_s such that every sample in [t_s, t_s + window] is stuck (None: never)."""
    t, stuck = arrays["t"], _stuck(arrays, goal, tolerance)
    start = None
    for k in range(len(t)):
        if not stuck[k]:
            start = None
            continue
        start = k if start is None else start
        if t[k] - t[start] >= STAGNATION_WINDOW:
            return float(t[start])
    return None


def outcome(status: str, arrays: dict[str, np.ndarray], goal: np.ndarray, tolerance: float,
            reached: bool, min_clearance: float | None = None) -> str:
    """'collided', 'tipped', 'diverged', 'interrupted', 'terminated', 'succeeded', 'stagnated'
    or 'unfinished'. ``min_clearance``: over every step (default: the samples')."""
    if min_clearance is None and "clearance" in arrays:
        min_clearance = float(arrays["clearance"].min())
    if min_clearance is not None and min_clearance <= 0:
        return "collided"
    if "tip_margin" in arrays and (arrays["tip_margin"] < 0).any():
        return "tipped"
    if status != "completed":
        return status
    if reached:
        return "succeeded"
    t = arrays["t"]
    tail = t >= t[-1] - STAGNATION_WINDOW * (1 - 1e-9)
    if t[-1] - t[0] >= STAGNATION_WINDOW and _stuck(arrays, goal, tolerance)[tail].all():
        return "stagnated"
    return "unfinished"
