"""A planned path as a time-parameterized reference within the speed and torque limits.

Along the path q_k (wmm.planning.roadmap) the reduced coordinates σ advance by
Δσ_k = [Δs_k, Δφ_k, Δθ_k]: the signed forward travel of the axle midpoint P (its arc length, the
integral of v1), the heading change (of v2) and the joint changes (of θ̇); v = dσ/dt. On a
holonomic base the base's part is [R(φ̄_k)ᵀ Δp_k, Δφ_k] (of v_x, v_y, ω: the body-frame
displacement at the segment's mid heading, wmm.planning.base_motion) and there are no cusps;
the rest below holds unchanged, with c = (V_max, Vy_max, W_max, joint rates). With a path
parameter s (the cumulative index, ds = 1 per segment) and its rate ṡ, v = σ'(s) ṡ and, for the
reference's own acceleration, v̇ ≈ σ'(s) s̈. The bounds

    |v_i| ≤ f c_i               (speed limits c: V_max, W_max of eq. 4, joint rates; f < 1)
    |v̇_i| ≤ a_i                 (a_i: what the torque box can give on axis i, below)

become ṡ ≤ ṡ_max,k = min_i f c_i / |σ'_i| per segment and, since v̇ = σ' s̈ + σ'' ṡ² exactly,
|σ'_i| |s̈| ≤ a_i / 2 and |σ''_i| ṡ² ≤ a_i / 2 (half of each budget for the path's bending);
where v1 reverses (a Reeds–Shepp cusp) ṡ = 0. The fastest ṡ(s) under these, at rest at both
ends, is found exactly by the classical forward–backward pass on ṡ² (ṡ²_{k+1} ≤ ṡ²_k + 2 s̈_max,k,
in both directions). The reference is that profile itself: on segment k, between the knots t_k
and t_{k+1}, s̈ is the constant s̈_k = (ṡ²_{k+1} − ṡ²_k)/2, so with τ = t − t_k

    s − k = ṡ_k τ + ½ s̈_k τ²,   σ = σ_k + Δσ_k (s − k),   v = Δσ_k (ṡ_k + s̈_k τ),   v̇ = Δσ_k s̈_k

and the bounds hold exactly at every instant (|v̇_i| = |Δσ_ki| |s̈_k| ≤ a_i/2). The direction of v
changes at the knots (the path is a polyline of 1 cm steps) by Δσ_{k+1} − Δσ_k, the discrete
σ'' whose share of the budget is the bending bound above; a cubic spline through the knots would
smooth those corners but overshoots the acceleration bounds near the profile's switches. We use
this rather than a general TOPP solver (toppra) because the limits act on the reduced velocities
v, which are not the derivatives of any coordinates along the path (v1 is P's arc-length rate):
on a known path each bound is a scalar bound on ṡ, and the pass is exact for it.

The distance barriers' pace. The limit QP keeps every pair's h = ρ − m (m: the barrier's
margin, wmm.control.distance_barrier) with ψ₁ = ḣ + α₁ h ≥ 0: a body may close on an obstacle
at most at α₁ (ρ − m). A reference that closes faster is bent by the filter off its path (a
door post approached head-on turns the robot into the post's side, where the filter and the
tracking law hold each other still). So with ``pace`` each segment is capped, for every pair
that closes along it (Δρ_k < 0, from the pair's distances at the knots: a geometric difference
along the planned path, not a runtime derivative),

    ṡ ≤ β α₁ (ρ_k − m) / (−Δρ_k)    (β = ``share`` < 1: ψ₁ of the reference ≥ (1 − β) α₁ h),

which keeps the reference's own ψ₁ positive with a margin: the barrier rows stay inactive
along it, and the filter acts only on what the tracking adds.

The speed barriers' pace. The limit QP keeps |v_i| ≤ c_i by the rows v̇_i ≤ α (c_i − v_i)
(and the mirror one; wmm.control.barriers.SpeedBarrier): near its cap a reference may accelerate
only that fast. With ``speed_alpha`` = α, a_i ≤ α (1 − f) c_i as well, so wherever |v_i| ≤ f c_i
the reference's own rows hold and the filter does not bend it (without it, on the holonomic
omni_ur5 whose 30 N m wheels allow ω̇ ≈ 8 rad/s², the filter held ω at half the reference's and
the robot fell 0.4 m behind; the paper robot's 2 N m motors give a_i within 10 % of this bound
on its base axes, and its planned runs are timed without it).

Acceleration bounds. Moving axis i alone at acceleration a needs τ = (SᵀB)⁻¹(SᵀMS e_i a + Sᵀh),
so with gravity g = (SᵀB)⁻¹ SᵀG held, a_i = min_j (τ_max,j − |g_j|)/|((SᵀB)⁻¹ SᵀMS)_ji|, taken
at the start and goal configurations and scaled by ``accel_fraction`` (every axis accelerating at
once shares the torque). The tracking layer (wmm.control.tracking) and the limit QP keep the
actual motion within the hard limits; this only makes the reference one the robot can follow.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from itertools import pairwise

import numpy as np

from wmm.model.robot import Robot
from wmm.planning.base_motion import base_motion
from wmm.planning.reference_kernel import segment_state


def reduced_steps(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Δσ_k, (N − 1) × n_reduced: the base's steps (wmm.planning.base_motion: [Δs of P, Δφ] for
    an axle, [R(φ̄)ᵀΔp, Δφ] for a holonomic base), then Δθ of the driven joints."""
    return np.hstack([base_motion(robot).steps(q),
                      np.diff(q[:, list(robot.arm_indices)], axis=0)])


def acceleration_bounds(robot: Robot, q: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """a_i (see the module docstring) at configuration q."""
    S = robot.null_space(q)
    inverse = robot.reduced_input_inverse
    hold = np.abs(inverse @ (S.T @ robot.gravity(q)))
    per_unit = np.abs(inverse @ (S.T @ robot.mass_matrix(q) @ S))
    spare = np.maximum(torque - hold, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):  # 0/0 where the mask discards it
        return np.min(np.where(per_unit > 1e-12, spare[:, None] / per_unit, np.inf), axis=0)


FLOOR = 1e-3
"""m: the least ρ − m the pace counts (a path closer than the barrier's margin is slow, not
untimeable)."""


@dataclass(frozen=True)
class BarrierPace:
    """The distance barriers' pace (module docstring): ρ̇ ≥ −β α₁ (ρ − m) along the path."""

    distances: Callable[[np.ndarray], np.ndarray]
    """q → the signed distance ρ of every (body, obstacle) pair."""
    alpha: float
    """α₁ of the HOCBF (1/s)."""
    margin: float
    """m: the barrier's margin."""
    share: float = 0.5
    """β: the share of α₁ (ρ − m) the reference may close at."""
    _last: dict[bytes, np.ndarray] = field(default_factory=dict, compare=False, repr=False)
    """The caps of the last path (the waits retime one path many times)."""

    def speed_caps(self, q: np.ndarray) -> np.ndarray:
        """ṡ_max per segment of the path q (inf where no pair closes)."""
        key = q.tobytes()
        if key not in self._last:
            self._last.clear()
            self._last[key] = self._caps(q)
        return self._last[key]

    def _caps(self, q: np.ndarray) -> np.ndarray:
        rho = np.array([self.distances(state) for state in q])
        closing = -np.diff(rho, axis=0)
        room = self.share * self.alpha * np.maximum(rho[:-1] - self.margin, FLOOR)
        with np.errstate(divide="ignore", invalid="ignore"):  # 0/0 where the mask discards it
            return np.min(np.where(closing > 0, room / closing, np.inf), axis=1, initial=np.inf)


@dataclass(frozen=True)
class Reference:
    """q_ref(t) along the path, and the reduced reference velocity v_ref(t), acceleration."""

    t: np.ndarray
    """Knot times t_k (N,)."""
    q: np.ndarray
    """Path configurations q_k (N, nq)."""
    steps: np.ndarray
    """Δσ_k (N − 1, n_reduced)."""
    sdot: np.ndarray
    """ṡ at the knots (N,)."""

    @property
    def duration(self) -> float:
        return self._knots[0][-1]

    @cached_property
    def _knots(self) -> tuple[list[float], list[float], list[float]]:
        """t_k, ṡ_k and s̈_k = (ṡ²_{k+1} − ṡ²_k)/2 as Python floats: the interpolation's scalar
        arithmetic without numpy's cost per scalar (x ** 2 is libm's pow either way)."""
        sdot = self.sdot.tolist()
        return (self.t.tolist(), sdot,
                [0.5 * (after ** 2 - before ** 2) for before, after in pairwise(sdot)])

    @cached_property
    def timing(self) -> np.ndarray:
        """``_knots`` as one (3, N) array: rows t_k, ṡ_k and s̈_k (its last entry 0, past the
        last segment), what the compiled ``segment_point`` reads
        (wmm.control.tracking_kernel.reference_point)."""
        times, sdots, sddots = self._knots
        return np.array([times, sdots, [*sddots, 0.0]], dtype=float)

    def _point(self, time: float) -> tuple[int, float, float, float]:
        """(k, f, ṡ, s̈_k) at ``time`` within [0, duration]: the segment, the path fraction
        s − k = ṡ_k τ + ½ s̈_k τ² along it (clipped to [0, 1]), the path rate ṡ_k + s̈_k τ
        (τ = time − t_k)."""
        times, sdots, sddots = self._knots
        k = min(max(bisect_right(times, time) - 1, 0), len(times) - 2)
        tau, sdot, sddot = time - times[k], sdots[k], sddots[k]
        fraction = min(max(sdot * tau + 0.5 * sddot * tau ** 2, 0.0), 1.0)
        return k, fraction, sdot + sddot * tau, sddot

    def segment_point(self, time: float) -> tuple[int, float, float, float]:
        """``_point`` at any time: before the start as at it, and k = N − 1 (the last knot,
        f = 1, at rest) once the reference has ended (wmm.planning.reference_kernel)."""
        if time >= self.duration:
            return len(self.t) - 1, 1.0, 0.0, 0.0
        return self._point(max(time, 0.0))

    def at(self, time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_ref, v_ref, v̇_ref) at ``time`` (held at the ends)."""
        n = self.steps.shape[1]
        q_ref, v_ref, a_ref = np.empty(self.q.shape[1]), np.empty(n), np.empty(n)
        segment_state(self.q, self.steps, *self.segment_point(time), q_ref, v_ref, a_ref)
        return q_ref, v_ref, a_ref

    def configuration_rates(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """(q̇_ref, q̈_ref): the time derivatives of ``at``'s q_ref, Δq_k (ṡ_k + s̈_k τ) and
        Δq_k s̈_k (zero outside [0, duration])."""
        if time >= self.duration or time < 0.0:
            rest = np.zeros(self.q.shape[1])
            return rest, rest.copy()
        k, _, rate, sddot = self._point(time)
        dq = self.q[k + 1] - self.q[k]
        return dq * rate, dq * sddot

    def waiting(self, knot: int, delay: float) -> Reference:
        """This reference with a wait of ``delay`` s at ``knot`` (where ṡ = 0: a stop of the
        timing pass), as a segment of zero length: q held, v = v̇ = 0."""
        if self.sdot[knot] != 0.0:
            raise ValueError(f"knot {knot} is not a stop of the reference")
        t = np.r_[self.t[:knot + 1], self.t[knot:] + delay]
        return Reference(t, np.insert(self.q, knot, self.q[knot], axis=0),
                         np.insert(self.steps, knot, 0.0, axis=0),
                         np.insert(self.sdot, knot, 0.0))

    def knot_at(self, time: float) -> int:
        """The last knot at or before ``time``."""
        return int(np.clip(np.searchsorted(self.t, time, side="right") - 1, 0, len(self.t) - 1))

    def travelled(self, time: float) -> np.ndarray:
        """σ(t): the reduced coordinates travelled since t = 0 (∫ v_ref dt)."""
        time = min(max(time, 0.0), self.duration)
        k, fraction, _, _ = self._point(time)
        return self.steps[:k].sum(axis=0) + fraction * self.steps[k]


def time_parameterize(robot: Robot, q: np.ndarray, speed: np.ndarray, torque: np.ndarray,
                      speed_fraction: float = 0.8, accel_fraction: float = 0.3,
                      stops: Sequence[int] = (), pace: BarrierPace | None = None,
                      speed_alpha: float | None = None) -> Reference:
    """The fastest reference along the path q within f·speed and the acceleration bounds, at
    rest at the knots ``stops`` too (indices into q once its zero steps are dropped: into the
    returned Reference.q), with ``pace`` no faster than the distance barriers allow, and with
    ``speed_alpha`` (the speed barriers' α) accelerating no faster than they allow: a_i ≤
    α (1 − f) c_i (module docstring)."""
    steps = reduced_steps(robot, q)
    keep = np.abs(steps).max(axis=1) > 1e-12
    steps, q = steps[keep], np.vstack([q[:1], q[1:][keep]])
    accel = accel_fraction * np.minimum(acceleration_bounds(robot, q[0], torque),
                                        acceleration_bounds(robot, q[-1], torque))
    if speed_alpha is not None:
        accel = np.minimum(accel, speed_alpha * (1.0 - speed_fraction) * speed)
    rate, bend = np.abs(steps), np.abs(np.diff(steps, axis=0))  # |σ'|, |σ''| (per ds = 1)
    with np.errstate(divide="ignore", invalid="ignore"):  # 0/0 where the mask discards it
        sdot_max = np.min(np.where(rate > 0, speed_fraction * speed / rate, np.inf), axis=1)
        sddot_max = np.min(np.where(rate > 0, accel / 2 / rate, np.inf), axis=1)
        curve_max = np.min(np.where(bend > 0, accel / 2 / bend, np.inf), axis=1)
    if pace is not None:
        sdot_max = np.minimum(sdot_max, pace.speed_caps(q))
    n = len(steps)
    v2 = np.zeros(n + 1)  # ṡ² at the path points; at rest at both ends
    cap = np.minimum(np.r_[sdot_max, 0.0], np.r_[0.0, sdot_max]) ** 2
    cap[1:-1] = np.minimum(cap[1:-1], curve_max)  # |σ''| ṡ² ≤ a/2 at the interior points
    cap[base_motion(robot).cusps(steps)] = 0.0  # v1 reverses (an axle's cusp): a stop
    cap[0] = cap[-1] = 0.0
    cap[list(stops)] = 0.0
    for k in range(n):  # forward: accelerate as allowed
        v2[k + 1] = min(cap[k + 1], v2[k] + 2 * sddot_max[k])
    for k in range(n - 1, -1, -1):  # backward: brake in time
        v2[k] = min(v2[k], v2[k + 1] + 2 * sddot_max[k])
    sdot = np.sqrt(v2)
    dt = 2.0 / np.maximum(sdot[:-1] + sdot[1:], 1e-12)
    t = np.r_[0.0, np.cumsum(dt)]
    if not math.isfinite(t[-1]):
        raise ValueError("the path cannot be timed within the limits")
    return Reference(t, q, steps, sdot)
