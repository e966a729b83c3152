"""Control-barrier functions on the reduced dynamics: constraint rows a v̇ + b ≥ 0 at a state.

Each barrier keeps a safe set {h ≥ 0} forward invariant; its rows are linear in v̇, hence in τ
(v̇ = P τ + v̇₀, wmm.dynamics.reduced), so the limit QP (wmm.control.limits) holds them all:

- speed limits |v_k| ≤ c_k (eq. 4 for k = 1, 2; joint rates for k ≥ 3): h = c_k ∓ v_k has
  relative degree 1, ḣ + α h ≥ 0 reads ∓ v̇_k + α (c_k ∓ v_k) ≥ 0 (:class:`SpeedBarrier`);
- position measures h(q, t) with ḣ = (∂h/∂q S) v + ∂h/∂t and ḧ = (∂h/∂q S) v̇ + drift, of
  relative degree 2 (joint ranges, :func:`joint_range_measure`; obstacle distances,
  wmm.control.distance_barrier): the higher-order CBF ψ₁ = ḣ + α₁ h, ψ̇₁ + α₂ ψ₁ ≥ 0, i.e.
  ḧ + (α₁ + α₂) ḣ + α₁ α₂ h ≥ 0, keeps {h ≥ 0, ψ₁ ≥ 0} forward invariant
  (:class:`PositionBarrier`).

A new kind of limit is a new :class:`Barrier`: a fixed number of rows at each state. A row may
also depend on τ beyond v̇ (a v̇ + c τ + b ≥ 0: the tyre forces of four mecanum wheels, whose
spin mode moves nothing, wmm.control.friction_barrier); the QP adds c to its rows in τ.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol, cast

import numpy as np

from wmm.model.robot import Robot, Terms

Measure = Callable[[Robot, Terms], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
"""A relative-degree-2 measure (h, ∂h/∂q·S, drift, rate), h ≥ 0 safe:
ḣ = (∂h/∂q·S) v + rate (rate = ∂h/∂t, e.g. a moving obstacle), ḧ = (∂h/∂q·S) v̇ + drift."""


class Barrier(Protocol):
    """A fixed number of constraint rows a v̇ + b ≥ 0 at a state."""

    @property
    def size(self) -> int:
        """The number of rows."""
        ...

    def rows(self, robot: Robot, terms: Terms) -> tuple[np.ndarray, ...]:
        """(a, b): a is size × n_reduced, b has size entries; or (a, b, c) for rows
        a v̇ + c τ + b ≥ 0 that depend on the torque beyond v̇ (c: size × n_inputs; the tyre
        forces of an omnidirectional base, whose wheel spin mode v̇ does not see)."""
        ...


@dataclass(frozen=True)
class SpeedBarrier:
    """|v_k| ≤ bound_k for the reduced velocities with a finite bound (relative degree 1)."""

    bounds: np.ndarray
    alpha: float

    @property
    def size(self) -> int:
        return 2 * int(np.isfinite(self.bounds).sum())

    @cached_property
    def _rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The bounded coordinates, their bounds, and the constant rows [−e_k; e_k]."""
        index = np.flatnonzero(np.isfinite(self.bounds))
        unit = np.eye(len(self.bounds))[index]
        return index, self.bounds[index], np.concatenate((-unit, unit))

    def rows(self, robot: Robot, terms: Terms) -> tuple[np.ndarray, np.ndarray]:
        index, c, a = self._rows
        v = terms.v[index]
        return a, self.alpha * np.concatenate((c - v, c + v))


@dataclass(frozen=True)
class PositionBarrier:
    """ḧ + (α₁ + α₂) ḣ + α₁ α₂ h ≥ 0 for the rows of a relative-degree-2 measure."""

    measure: Measure
    size: int
    alpha: tuple[float, float]

    def rows(self, robot: Robot, terms: Terms) -> tuple[np.ndarray, np.ndarray]:
        h, dh, drift, rate = self.measure(robot, terms)
        a1, a2 = self.alpha
        return dh, self._offsets(h, dh, drift, rate, terms.v, a1 + a2, a1 * a2)

    @cached_property
    def _offsets(self) -> Callable[..., np.ndarray]:
        """The row offsets b, compiled (wmm.control.barrier_kernels.hocbf_offsets)."""
        from wmm.control.barrier_kernels import hocbf_offsets  # numba: where rows are built

        return cast(Callable[..., np.ndarray], hocbf_offsets)


class JointRangeMeasure:
    """h = [q_j − lo_j, hi_j − q_j] for the coordinates q_j, j in ``index``: the rows
    σ_k (q_j, S_j, (Ṡv)_j) with σ = [1…, −1…] and h = σ q_j + [−lo, hi] (exact)."""

    def __init__(self, index: np.ndarray, lower: np.ndarray, upper: np.ndarray):
        self.take = np.concatenate((index, index)).astype(np.int64)
        self.sign = np.concatenate((np.ones(len(index)), -np.ones(len(index))))
        self.offset = np.concatenate((-np.asarray(lower, dtype=float),
                                      np.asarray(upper, dtype=float)))
        self._signs = self.sign[:, None]
        self._no_rate = np.zeros(2 * len(index))
        self._no_rate.flags.writeable = False

    def __call__(self, robot: Robot, terms: Terms
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        take, sign = self.take, self.sign
        drift = terms.drift[take]
        return (sign * terms.q[take] + self.offset, self._signs * terms.S[take], sign * drift,
                self._no_rate)


def joint_range_measure(index: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Measure:
    """The joint-range measure of ``index`` (:class:`JointRangeMeasure`)."""
    return JointRangeMeasure(index, lower, upper)
