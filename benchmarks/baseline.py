"""The benchmarks' baseline: one ``pin.aba`` call on the same model, timed in the same run.

Every speed figure of benchmarks/ is a ratio to it (the machine's speed cancels). This module
imports only what the call needs, so that a benchmark's Dask workers (bench_obstacles.py) start
without the other benchmarks' imports.
"""

from __future__ import annotations

import timeit
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

import wmm


def aba_call(robot: wmm.Robot, rng: np.random.Generator) -> tuple[Callable[[], Any], np.ndarray]:
    """One pin.aba call at a random state, and a random closed-loop state y = [q, v]."""
    q = robot.random_configuration(rng)
    v = rng.normal(size=robot.n_reduced)
    qdot, tau_full = robot.null_space(q) @ v, rng.normal(size=robot.nv)
    model, data = robot.model, robot.model.createData()
    return (lambda: pin.aba(model, data, q, qdot, tau_full)), np.concatenate((q, v))


def paired(baseline: Callable[[], Any], stmt: Callable[[], Any], number: int,
           rounds: int = 9) -> tuple[float, float]:
    """Best times per call of ``baseline`` and ``stmt``, timed in alternating batches (so that
    a change of the machine's load hits both)."""
    base, other = np.inf, np.inf
    for _ in range(rounds):
        base = min(base, timeit.timeit(baseline, number=4 * number) / (4 * number))
        other = min(other, timeit.timeit(stmt, number=number) / number)
    return base, other
