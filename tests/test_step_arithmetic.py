"""The simulation loop's compiled per-step arithmetic (wmm.simulation.step_arithmetic) against
the numpy expressions it replaces, bit for bit (np.array_equal, signs of zero included): RK4's
stage states and combination on random states, the divergence check and the extremes' fold on
states with NaN, ±inf and ±0 at random places."""

from __future__ import annotations

import numpy as np
import pytest

from wmm.simulation.step_arithmetic import fold_extremes, rk4_combine, rk4_stage, within_bound

SIZE = 21  # the paper's robot: nq + n_reduced


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("seed", range(20))
def test_rk4_arithmetic_is_numpys(seed: int) -> None:
    rng = np.random.default_rng(seed)
    y, k1, k2, k3, k4 = (rng.standard_normal(SIZE) * 10.0 ** rng.integers(-8, 8, SIZE)
                         for _ in range(5))
    h = float(rng.uniform(1e-4, 1e-1))
    for scale, k in ((h / 2, k1), (h / 2, k2), (h, k3)):
        stage = rk4_stage(y, scale, k)
        assert _same(stage, y + scale * k) and stage is not y
    new = rk4_combine(y, h / 6, k1, k2, k3, k4)
    assert _same(new, y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)) and new is not y


def _with_specials(rng: np.random.Generator, values: np.ndarray) -> np.ndarray:
    out = values.copy()
    places = rng.choice(len(out), size=rng.integers(0, 4), replace=False)
    out[places] = rng.choice([np.nan, np.inf, -np.inf, 0.0, -0.0], size=len(places))
    return out


@pytest.mark.parametrize("seed", range(40))
def test_divergence_check_is_numpys(seed: int) -> None:
    rng = np.random.default_rng(seed)
    y = _with_specials(rng, rng.standard_normal(SIZE) * 1e3)
    bound = float(rng.choice([1e3, 2e3, np.abs(y[np.isfinite(y)]).max(), np.inf]))
    assert within_bound(y, bound) == bool(np.abs(y).max() <= bound)


@pytest.mark.parametrize("seed", range(40))
def test_extremes_fold_is_numpys(seed: int) -> None:
    rng = np.random.default_rng(seed)
    width = 60
    low, high = (_with_specials(rng, rng.integers(-2, 3, width).astype(float)) for _ in range(2))
    row = _with_specials(rng, rng.integers(-2, 3, width).astype(float))
    expected_low, expected_high = np.minimum(low, row), np.maximum(high, row)
    fold_extremes(low, high, row)
    assert _same(low, expected_low) and _same(high, expected_high)
