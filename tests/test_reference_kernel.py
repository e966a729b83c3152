"""The compiled interpolation of a timed reference (wmm.planning.reference_kernel) against its
readable formulation.

The readable formulation (numpy, Reference.at before it was compiled) is kept here as the
reference; Reference.at does the same operations in the same order (the scalar part in Python
floats, whose x ** 2 is libm's pow as numpy's scalar power is), so the two agree bit for bit
(tolerance 0) at every time asked: before the start, at and between the knots, in a wait (a
segment of zero length), at the end and after it.
"""

from __future__ import annotations

import numpy as np

from wmm import load_paper_robot
from wmm.planning.reference import Reference, time_parameterize

ROBOT = load_paper_robot()


def _readable_at(reference: Reference, time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if time >= float(reference.t[-1]):
        rest = np.zeros(reference.steps.shape[1])
        return reference.q[-1].copy(), rest, rest.copy()
    time = max(time, 0.0)
    k = min(max(int(reference.t.searchsorted(time, side="right")) - 1, 0), len(reference.t) - 2)
    tau, sdot = time - reference.t[k], float(reference.sdot[k])
    sddot = 0.5 * float(reference.sdot[k + 1] ** 2 - reference.sdot[k] ** 2)
    fraction = min(max(sdot * tau + 0.5 * sddot * tau ** 2, 0.0), 1.0)
    q = reference.q[k] + fraction * (reference.q[k + 1] - reference.q[k])
    return q, reference.steps[k] * (sdot + sddot * tau), reference.steps[k] * sddot


def timed_path() -> Reference:
    """A drive with a turn and arm motion, timed, with a wait at a stop of the timing pass."""
    speed, torque = np.full(ROBOT.n_reduced, 0.5), np.full(ROBOT.n_reduced, 20.0)
    path = np.zeros((60, ROBOT.nq))
    path[:, 0], path[:, 2] = np.linspace(0.0, 1.2, 60), np.linspace(0.0, 0.7, 60) ** 2
    path[:, list(ROBOT.arm_indices)] = np.sin(np.linspace(0.0, 2.0, 60))[:, None] * [0.3, -0.2]
    reference = time_parameterize(ROBOT, path, speed, torque, stops=[30])
    return reference.waiting(30, 0.7)


def test_reference_at_is_the_readable_interpolation() -> None:
    reference = timed_path()
    rng = np.random.default_rng(5)
    times = np.r_[-1.0, 0.0, reference.t, reference.t[1:] - 1e-12,
                  rng.uniform(0.0, reference.duration, 3000), reference.duration + 1.0]
    for time in times.tolist():
        for mine, expected in zip(reference.at(time), _readable_at(reference, time),
                                  strict=True):
            assert np.array_equal(mine, expected)
    assert reference.duration == float(reference.t[-1])


def test_the_segment_point_is_held_at_the_ends() -> None:
    reference = timed_path()
    assert reference.segment_point(reference.duration) == (len(reference.t) - 1, 1.0, 0.0, 0.0)
    assert reference.segment_point(-0.5) == reference.segment_point(0.0)
