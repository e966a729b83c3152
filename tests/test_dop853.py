"""The compiled DOP853 (wmm.simulation.dop853) against scipy's DOP853.

Truth: scipy's solver on the same problem, a damped nonlinear pendulum with a time-dependent
force (smooth, not stiff, known to neither implementation). Only the order of floating-point
sums differs. The step size comes from the error estimate, a difference of nearly equal stage
sums (~1e-10 of the stages at these tolerances) whose round-off is ~1e-6 relative: the next
step sizes agree to 1e-5 (relative). From the same state and step, a step agrees to 1e-12
(relative) in its new time, state and dense output when both took the same step size (no
rejection), to 1e-9 after a rejection (the retry's size comes from the estimate); over a whole
run the final states agree to 1e-9.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import DOP853

from wmm.simulation.dop853 import CompiledDOP853

Y0 = np.array([2.5, 0.0, 0.1])


def _pendulum(t: float, y: np.ndarray) -> np.ndarray:
    return np.array([y[1], -np.sin(y[0]) - 0.1 * y[1] + 0.3 * np.cos(1.3 * t), y[0] * y[1]])


def test_one_step_is_scipys_step() -> None:
    ours = CompiledDOP853(_pendulum, 0.0, Y0, 30.0, rtol=1e-9, atol=1e-11)
    theirs = DOP853(_pendulum, 0.0, Y0, 30.0, rtol=1e-9, atol=1e-11)
    steps, strict = 0, 0
    while theirs.status == "running":
        ours.t, ours.y, ours.f, ours.h_abs = theirs.t, theirs.y.copy(), theirs.f, theirs.h_abs
        theirs.step()
        ours.step()
        steps += 1
        same_step = ours.h_previous == theirs.h_previous  # no rejection, or the same retries
        strict += same_step
        tolerance = 1e-12 if same_step else 1e-9
        scale = np.abs(theirs.y).max()
        assert ours.status == theirs.status
        assert abs(ours.t - theirs.t) <= tolerance * theirs.t
        assert np.abs(ours.y - theirs.y).max() <= tolerance * scale
        assert abs(ours.h_abs - theirs.h_abs) <= 1e-5 * theirs.h_abs
        times = np.linspace(theirs.t_old, theirs.t, 5)
        dense, reference = ours.dense_output(), theirs.dense_output()
        assert np.abs(dense(times) - reference(times)).max() <= tolerance * scale
        assert np.abs(dense(times[2]) - reference(times[2])).max() <= tolerance * scale
    assert steps > 20 and strict >= 0.6 * steps  # 73 of 96 here; the others retried


def test_a_run_ends_where_scipys_does() -> None:
    ours = CompiledDOP853(_pendulum, 0.0, Y0, 30.0, rtol=1e-9, atol=1e-11)
    theirs = DOP853(_pendulum, 0.0, Y0, 30.0, rtol=1e-9, atol=1e-11)
    counts = []
    for solver in (ours, theirs):
        steps = 0
        while solver.status == "running":
            solver.step()
            steps += 1
        counts.append(steps)
    assert counts[0] == counts[1] and ours.t == theirs.t == 30.0
    assert np.abs(ours.y - theirs.y).max() <= 1e-9
