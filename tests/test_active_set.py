"""The active-set QP solver (wmm.control.active_set) against enumeration of active sets.

Truth: the unique optimum of a strictly convex QP is the one KKT point (feasible, multipliers
≥ 0); enumerating every working set finds it independently of the solver's path. Tolerance
1e-9 on x for problems of order 1 (both are exact solves in double precision).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from wmm.control import active_set

TOL = 1e-9


def _enumerated(H, g, G, low):
    n = len(g)
    for k in range(n + 1):
        for rows in itertools.combinations(range(len(low)), k):
            Ga = G[list(rows)]
            if np.linalg.matrix_rank(Ga) < k:  # dependent rows (e.g. both bounds of x_i)
                continue
            kkt = np.block([[H, -Ga.T], [Ga, np.zeros((k, k))]])
            solution = np.linalg.solve(kkt, np.concatenate((-g, low[list(rows)])))
            x, mu = solution[:n], solution[n:]
            if np.all(G @ x >= low - 1e-12) and np.all(mu >= -1e-12):
                return x, rows
    raise AssertionError("no KKT point")


def _problem(rng: np.random.Generator, n: int = 4, rows: int = 9):
    """A random strictly convex QP with a box (feasible at 0) and general rows through a known
    feasible point."""
    root = rng.normal(size=(n, n))
    H = root @ root.T + 0.5 * np.eye(n)
    g = rng.normal(size=n) * 3
    general = rng.normal(size=(rows - 2 * n, n))
    start = rng.uniform(-0.5, 0.5, n)
    low_general = general @ start - rng.uniform(0.0, 0.5, len(general))
    G = np.vstack((general, np.eye(n), -np.eye(n)))
    low = np.concatenate((low_general, -np.ones(n), -np.ones(n)))
    return H, g, G, low, start


@pytest.mark.parametrize("seed", range(12))
def test_solution_is_the_unique_kkt_point(seed: int) -> None:
    rng = np.random.default_rng(seed)
    H, g, G, low, start = _problem(rng)
    rows = len(low)
    x, working = np.zeros(len(g)), np.zeros(rows, dtype=np.int64)
    status, solves = active_set.solve(H, g, G, low, np.zeros(rows, dtype=np.int64), start,
                                      working, x, 100)
    truth, _ = _enumerated(H, g, G, low)
    assert status == active_set.SOLVED
    assert np.abs(x - truth).max() <= TOL
    assert set(np.flatnonzero(working)) <= set(np.flatnonzero(np.abs(G @ truth - low) < 1e-9))
    # warm start: the final working set again solves in one KKT solve
    again = np.zeros(len(g))
    status, solves = active_set.solve(H, g, G, low, working.copy(), start, working, again, 100)
    assert status == active_set.SOLVED and solves == 1 and np.abs(again - truth).max() <= TOL


def test_iteration_cap_returns_a_feasible_point() -> None:
    rng = np.random.default_rng(4)
    H, g, G, low, start = _problem(rng)
    truth, _ = _enumerated(H, g, G, low)
    x, working = np.zeros(len(g)), np.zeros(len(low), dtype=np.int64)
    status, solves = active_set.solve(H, g, G, low, np.zeros(len(low), dtype=np.int64), start,
                                      working, x, 1)
    assert status == active_set.ITERATION_LIMIT and solves == 1
    assert np.abs(x - truth).max() > TOL  # one step is not enough here
    assert np.all(G @ x >= low - 1e-12)  # but the iterate stays feasible
