"""Turn–drive–turn paths: the planned path made a polyline of the axle midpoint, then shortcut.

A differential drive moves its axle midpoint P only along its heading (the rolling constraint,
eq. 1) and can turn in place (v1 = 0, v2 ≠ 0). So between two configurations a = (P_a, θ_a) and
b = (P_b, θ_b) it can always turn in place at P_a to face P_b (or away from it, then driving
backwards: v1 < 0), drive straight to P_b while the joints move from θ_a to θ_b, and turn in
place at P_b. A path is then a list of vertices (P_k, θ_k): the headings are those of the legs,
free at every vertex but the start and the goal, whose headings are kept.

Each leg faces forward or backward: the facing nearer the heading the planner's path had at
the leg's first vertex (so the polyline of the path itself faces as the path did), and every
turn in place is the shorter way round; the last turn goes to the goal's heading. Its time,
within the reference's limits (wmm.planning.reference: f·V_max, f·W_max, f·joint rates), is
estimated as

    T = Σ_legs max(|ΔP|/V, max_i |Δθ_i|/Θ_i) + Σ_turns |Δφ|/W + n_stops · t_stop

with a stop (the robot halts to turn in place, or at a vertex the leg leaves) costing
t_stop = V / a (braking and starting again at the acceleration a). The polyline starts from
the planner's collision-free path (wmm.planning.roadmap) sampled every ``spacing`` metres; legs
or turns that are not valid are split at the original path's points in between, until valid
(the original path is, so this ends). Then random shortcuts: vertices i < j are joined by one
leg when the polyline's estimated time decreases and every new leg and turn is valid, checked
densely (``resolution`` in metres of travel for a leg; for a turn, the angle that moves the
farthest body point ``resolution``): a candidate's new legs and turns at once, every 8th state
of each first, up to the first invalid state. The result is densified for the timing pass.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from wmm.planning.base_motion import wrap_angle
from wmm.planning.configurations import LEG, TURN, Configurations

FirstInvalid = Callable[[np.ndarray, np.ndarray], int]
"""The first position p of the order given whose configuration q_order[p] (rows of the plan's
layout) is not collision-free with the margin, the order's length if every one is (checked in
that order up to it)."""


@dataclass(frozen=True)
class Rates:
    """The reference's limits for the estimate: V (m/s), W (rad/s), joint rates Θ (rad/s),
    the base's acceleration a (m/s²), and for a holonomic base its lateral speed V_y (m/s)."""

    forward: float
    turn: float
    joints: np.ndarray
    acceleration: float
    lateral: float | None = None
    """V_y of a holonomic base (v = [v_x, v_y, ω, θ̇]); None: a base with an axle (v1, v2)."""

    def axes(self) -> np.ndarray:
        """The limits in the order of the reduced steps (wmm.planning.reference.reduced_steps):
        [V, W, Θ], or [V, V_y, W, Θ] for a holonomic base."""
        lateral = [] if self.lateral is None else [self.lateral]
        return np.r_[self.forward, lateral, self.turn, self.joints]

    @property
    def stop(self) -> float:
        return self.forward / self.acceleration


@dataclass
class Polyline:
    """Vertices (P_k, θ_k) between a start heading and a goal heading; never changed once made
    (its headings and turns are made once, when first asked)."""

    points: np.ndarray
    """P_k, (n, 2)."""
    joints: np.ndarray
    """θ_k, (n, number of driven joints)."""
    hints: np.ndarray
    """The heading the planner's path had at each vertex (n,): it picks each leg's facing."""
    start_heading: float
    goal_heading: float

    def subset(self, keep: np.ndarray) -> Polyline:
        return Polyline(self.points[keep], self.joints[keep], self.hints[keep],
                        self.start_heading, self.goal_heading)

    @cached_property
    def headings(self) -> list[float]:
        """Each leg's heading, unwrapped so that each turn is the shorter way round: a leg
        that moves P (by more than 1e-9 m) faces its direction or the opposite, whichever is
        nearer the hint at its first vertex, reached from the previous heading the shorter way
        round; one that does not keeps the previous heading (compiled: ``_headings``)."""
        out = np.empty(len(self.points) - 1)
        _headings(np.ascontiguousarray(self.points, dtype=float),
                  np.ascontiguousarray(self.hints, dtype=float), float(self.start_heading), out)
        return out.tolist()

    @cached_property
    def turns(self) -> list[tuple[float, float]]:
        """(from, to) heading at every vertex (unwrapped: to − from is the turn in place)."""
        legs = self.headings
        before = [self.start_heading, *legs]
        after = [*legs, legs[-1] + wrap_angle(self.goal_heading - legs[-1]) if legs
                 else self.goal_heading]
        return list(zip(before, after, strict=True))

    def duration(self, rates: Rates) -> float:
        """The estimate T of the module docstring, a stop at every leg and at every turn of
        more than 1e-6 rad (compiled: ``_duration``)."""
        return float(_duration(np.ascontiguousarray(self.points, dtype=float),
                               np.ascontiguousarray(self.joints, dtype=float),
                               np.array(self.turns, dtype=float), rates.forward,
                               np.asarray(rates.joints, dtype=float), rates.turn, rates.stop))


class Shortcutter:
    """Validity of legs and turns at a resolution, with a cache (a leg is checked once).

    Legs and turns are parts, rows (kind, x_a, y_a, x_b, y_b, φ_a, φ_b, θ_a, θ_b) of
    wmm.planning.configurations (``Configurations.legs_and_turns``): a leg from (P_a, θ_a) to
    (P_b, θ_b) at the heading φ_a (= φ_b), a turn at (P_a, θ_a) (= (P_b, θ_b)) from φ_a to φ_b.
    Each one's cache key is the bytes of its numbers (a leg's a, b, heading, θ_a, θ_b; a
    turn's p, start, end, θ)."""

    def __init__(self, first_invalid: FirstInvalid, configurations: Configurations,
                 body_radius: float, resolution: float):
        self.first_invalid, self.configurations = first_invalid, configurations
        self.angle_step = resolution / max(body_radius, resolution)
        self.resolution = resolution
        self._legs: dict[bytes, bool] = {}
        """Each leg's validity, by its numbers' bytes."""
        self._turns: dict[bytes, bool] = {}
        """Each turn's validity, by its numbers' bytes."""

    def counts(self, parts: np.ndarray) -> np.ndarray:
        """Each part's number of states: a leg's steps of at most ``resolution`` in metres of
        travel and ``angle_step`` in each joint's rad, a turn's of at most ``angle_step`` (the
        angle that moves the farthest body point ``resolution``): n = max(1, ⌈max(|P_b − P_a|
        / resolution, max_i |θ_b,i − θ_a,i| / angle_step)⌉) + 1, n = max(1, ⌈|φ_b − φ_a| /
        angle_step⌉) + 1 (compiled: ``_counts``)."""
        counts = np.empty(len(parts), dtype=np.int64)
        _counts(parts, self.resolution, self.angle_step, counts)
        return counts

    def states(self, parts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The configurations along the parts (rows q, each part's after those before it)
        and each part's number of states (``counts``)."""
        parts = np.ascontiguousarray(parts, dtype=float)
        counts = self.counts(parts)
        return self.configurations.legs_and_turns(parts, counts), counts

    def valid(self, q: np.ndarray) -> bool:
        """Whether every configuration of a leg or a turn (rows q) is valid: coarse to fine
        (every 8th first, then the others)."""
        order, _ = _coarse_to_fine(np.array([len(q)]))
        return self.first_invalid(q, order) == len(order)

    def polyline_clear(self, line: Polyline) -> list[int]:
        """Indices k of the legs k → k+1 that are not valid, with the turns at their ends: leg
        k, then (if valid) the turns at k and k + 1, each checked (``valid``) the first time
        its numbers are met and then answered from its cache."""
        bad = []
        legs, turns = _leg_parts(line, 0), _turn_parts(line, 0)
        leg_tags, turn_tags = _leg_tags(legs), _turn_tags(turns)
        for k in range(len(legs)):
            ok = self._legs.get(leg_tags[k])
            if ok is None:
                ok = self._legs[leg_tags[k]] = self.valid(self.states(legs[k:k + 1])[0])
            for v in (k, k + 1):
                if not ok:
                    break
                ok = self._turns.get(turn_tags[v])
                if ok is None:
                    ok = self._turns[turn_tags[v]] = self.valid(
                        self.states(turns[v:v + 1])[0])
            if not ok:
                bad.append(k)
        return bad

    def polyline_valid(self, line: Polyline, shared: int = 0) -> bool:
        """Whether every leg and turn of the line is valid, those of its first ``shared`` legs
        and the turns at their first vertices known to be (a valid polyline's, which it
        shares: not looked at). A leg or turn met before answers from its cache (one invalid:
        the line is not); the others are checked at once, coarse to fine over all of them
        (every 8th state of each, in the line's order: leg k, the turns at k and k + 1; then
        the others, in that order) up to the first invalid state, whose leg or turn is cached
        invalid (all of them valid if none is); the coarse states are made first, the others
        only if they are valid. The same answer as ``not polyline_clear`` where each state's
        validity is a function of the state."""
        legs, turns = _leg_parts(line, shared), _turn_parts(line, shared)
        leg_tags, turn_tags = _leg_tags(legs), _turn_tags(turns)
        met = [(self._turns, turn_tags[0], turns[0])] if len(legs) else []
        for k in range(len(legs)):
            met += [(self._legs, leg_tags[k], legs[k]), (self._turns, turn_tags[k + 1],
                                                         turns[k + 1])]
        unknown: dict[bytes, tuple[dict[bytes, bool], np.ndarray]] = {}
        for cache, tag, part in met:
            ok = cache.get(tag)
            if ok is False:
                return False
            if ok is None:
                unknown[tag] = cache, part
        if not unknown:
            return True
        parts = np.array([part for _, part in unknown.values()])
        counts = self.counts(parts)
        order, coarse = _coarse_to_fine(counts)
        for which in (order[:coarse], order[coarse:]):
            states = self.configurations.legs_and_turns(parts, counts, which)
            position = self.first_invalid(states, np.arange(len(which)))
            if position < len(which):
                starts = np.cumsum(counts) - counts
                bad = int(np.searchsorted(starts, which[position], "right")) - 1
                tag, (cache, _) = list(unknown.items())[bad]
                cache[tag] = False
                return False
        for tag, (cache, _) in unknown.items():
            cache[tag] = True
        return True

    def dense(self, line: Polyline) -> np.ndarray:
        """The whole path, densely (rows q): turn, leg, turn, ..., turn."""
        legs, turns = _leg_parts(line, 0), _turn_parts(line, 0)
        parts = np.empty((len(legs) + len(turns), turns.shape[1]))
        parts[0::2], parts[1::2] = turns, legs
        states, counts = self.states(parts)
        firsts = (np.cumsum(counts) - counts)[1:]
        return np.delete(states, firsts, axis=0)


def _leg_parts(line: Polyline, first: int) -> np.ndarray:
    """The parts (Shortcutter) of the line's legs k ≥ first."""
    points, joints, headings = line.points[first:], line.joints[first:], line.headings[first:]
    return np.column_stack((np.full(len(headings), LEG), points[:-1], points[1:], headings,
                            headings, joints[:-1], joints[1:]))


def _turn_parts(line: Polyline, first: int) -> np.ndarray:
    """The parts (Shortcutter) of the line's turns at its vertices v ≥ first."""
    points, joints = line.points[first:], line.joints[first:]
    return np.column_stack((np.full(len(points), TURN), points, points, line.turns[first:],
                            joints, joints))


def _leg_tags(parts: np.ndarray) -> list[bytes]:
    """The cache keys of legs (parts): their a, b, heading, θ_a, θ_b."""
    return _row_bytes(np.delete(parts, (0, 6), axis=1))


def _turn_tags(parts: np.ndarray) -> list[bytes]:
    """The cache keys of turns (parts): their p, start, end, θ."""
    driven = (parts.shape[1] - 7) // 2
    return _row_bytes(np.delete(parts[:, :7 + driven], (0, 3, 4), axis=1))


def _coarse_to_fine(counts: np.ndarray) -> tuple[np.ndarray, int]:
    """The order of the states of parts of counts[m] states each, numbered one part after
    the other: every 8th state of each part (its 0th, 8th, ...), part after part, then the
    others (each in ascending order); and the number of the first ones (compiled:
    ``_coarse_then_fine``)."""
    order = np.empty(int(counts.sum()), dtype=np.int64)
    return order, _coarse_then_fine(counts, order)


@njit(cache=True)
def _coarse_then_fine(counts, out):
    """out = the order of ``_coarse_to_fine``; returns the number of coarse states."""
    r = first = 0
    for m in range(len(counts)):
        for k in range(0, counts[m], 8):
            out[r] = first + k
            r += 1
        first += counts[m]
    coarse, first = r, 0
    for m in range(len(counts)):
        for k in range(counts[m]):
            if k % 8 != 0:
                out[r] = first + k
                r += 1
        first += counts[m]
    return coarse


@njit(cache=True)
def _counts(parts, resolution, angle_step, out):
    """out[m] = the number of states of part m (Shortcutter.states), its arithmetic numpy's
    (libm's hypot, as numpy's)."""
    driven = (parts.shape[1] - 7) // 2
    for m in range(len(parts)):
        row = parts[m]
        if row[0] == LEG:
            joint = 0.0
            for j in range(driven):
                joint = max(joint, abs(row[7 + driven + j] - row[7 + j]))
            steps = max(math.hypot(row[3] - row[1], row[4] - row[2]) / resolution,
                        joint / angle_step)
        else:
            steps = abs(row[6] - row[5]) / angle_step
        out[m] = max(1, math.ceil(steps)) + 1


@njit(cache=True)
def _wrap(angle):
    """wrap_angle (wmm.planning.base_motion), compiled: the same float operations (numba's %
    is Python's)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def _headings(points, hints, start, out):
    """out[k] = leg k's heading (Polyline.headings), its arithmetic in Python's order (libm's
    atan2 and hypot, as Python's math and numpy's)."""
    previous = start
    for k in range(len(out)):
        dx, dy = points[k + 1, 0] - points[k, 0], points[k + 1, 1] - points[k, 1]
        if math.hypot(dx, dy) > 1e-9:
            ahead = math.atan2(dy, dx)
            facing = ahead if abs(_wrap(ahead - hints[k])) <= math.pi / 2 else ahead + math.pi
            previous = previous + _wrap(facing - previous)
        out[k] = previous


@njit(cache=True)
def _duration(points, joints, turns, forward, joint_rates, turn, stop):
    """Polyline.duration, its arithmetic numpy's: per leg max(|ΔP|/V, max_i |Δθ_i|/Θ_i)
    (libm's hypot, as numpy's), per turn |Δφ|, their sums numpy's (``_numpy_sum``)."""
    legs = np.empty(len(points) - 1)
    for k in range(len(legs)):
        joint = 0.0
        for i in range(joints.shape[1]):
            joint = max(joint, abs(joints[k + 1, i] - joints[k, i]) / joint_rates[i])
        legs[k] = max(math.hypot(points[k + 1, 0] - points[k, 0],
                                 points[k + 1, 1] - points[k, 1]) / forward, joint)
    turning = np.empty(len(turns))
    stops = len(legs)
    for v in range(len(turns)):
        turning[v] = abs(turns[v, 1] - turns[v, 0])
        if turning[v] > 1e-6:
            stops += 1
    return _numpy_sum(legs, 0, len(legs)) + _numpy_sum(turning, 0, len(turning)) / turn \
        + stops * stop


@njit(cache=True)
def _numpy_sum(values, first, count):
    """values[first:first + count].sum() as numpy sums a contiguous float64 array, bit for
    bit: 0 + its pairwise sum (fewer than 8 terms in order from −0; up to 128 in 8 running
    sums, added ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7)), then the rest in order;
    more split in two halves, the first a multiple of 8 long)."""
    return 0.0 + _pairwise(values, first, count)


@njit(cache=True)
def _pairwise(values, first, count):
    """numpy's pairwise sum of values[first:first + count] (``_numpy_sum``): its recursion
    over halves walked with a stack (numba's cache cannot load a recursive function)."""
    firsts, counts = np.empty(64, np.int64), np.empty(64, np.int64)
    lefts, second = np.empty(64), np.zeros(64, np.bool_)
    firsts[0], counts[0], top = first, count, 1
    while True:
        start, size = firsts[top - 1], counts[top - 1]
        if size > 128:  # its first half
            half = size // 2 - (size // 2) % 8
            firsts[top], counts[top], second[top] = start, half, False
            top += 1
            continue
        total = _block_sum(values, start, size)
        top -= 1
        while top > 0 and second[top - 1]:  # a second half: the sum of its parent
            total = lefts[top - 1] + total
            top -= 1
        if top == 0:
            return total
        parent = top - 1  # a first half: its parent's second half next
        half = counts[parent] // 2 - (counts[parent] // 2) % 8
        lefts[parent], second[parent] = total, True
        firsts[top], counts[top], second[top] = firsts[parent] + half, counts[parent] - half, False
        top += 1


@njit(cache=True)
def _block_sum(values, first, count):
    """numpy's sum of at most 128 terms values[first:first + count] (``_numpy_sum``)."""
    if count < 8:
        total = -0.0
        for i in range(first, first + count):
            total += values[i]
        return total
    sums = values[first:first + 8].copy()
    end = first + count - count % 8
    for i in range(first + 8, end, 8):
        for j in range(8):
            sums[j] += values[i + j]
    total = ((sums[0] + sums[1]) + (sums[2] + sums[3])) + ((sums[4] + sums[5])
                                                           + (sums[6] + sums[7]))
    for i in range(end, first + count):
        total += values[i]
    return total


def _row_bytes(rows: np.ndarray) -> list[bytes]:
    """Each row's doubles' bytes (a leg's or a turn's numbers in order: its cache key)."""
    data, width = rows.tobytes(), rows.shape[1] * rows.itemsize
    return [data[start:start + width] for start in range(0, len(data), width)]


def polyline_from_path(shortcutter: Shortcutter, points: np.ndarray, joints: np.ndarray,
                       headings: np.ndarray, spacing: float) -> Polyline:
    """The path's points every ``spacing`` m of travel, split where a leg or turn is invalid."""
    travel = np.r_[0.0, np.cumsum(np.hypot(*np.diff(points, axis=0).T)
                                  + np.abs(np.diff(joints, axis=0)).sum(axis=1))]
    chosen = sorted(set(np.searchsorted(travel, np.arange(0.0, travel[-1], spacing)).tolist())
                    | {0, len(points) - 1})
    for _ in range(len(points)):
        line = Polyline(points[chosen], joints[chosen], headings[chosen], float(headings[0]),
                        float(headings[-1]))
        bad = shortcutter.polyline_clear(line)
        if not bad:
            return line
        split = set(chosen)
        for k in bad:
            lo, hi = chosen[k], chosen[k + 1]
            if hi - lo > 1:
                split.add((lo + hi) // 2)
            elif k > 0 and chosen[k] - chosen[k - 1] > 1:  # adjacent points: split a neighbour
                split.add((chosen[k - 1] + chosen[k]) // 2)
        if split == set(chosen):
            break
        chosen = sorted(split)
    raise ValueError("the planned path could not be turned into valid turn–drive–turn legs")


def _point_on(line: Polyline, leg: int, w: float) -> Polyline:
    """A one-vertex polyline at fraction w of the leg ``leg`` (its hint: the leg's heading)."""
    heading = line.headings[leg]
    a, b = leg, leg + 1
    return Polyline(line.points[a] + w * (line.points[b] - line.points[a])[None],
                    line.joints[a] + w * (line.joints[b] - line.joints[a])[None],
                    np.array([heading]), line.start_heading, line.goal_heading)


def _join(*parts: Polyline) -> Polyline:
    first = parts[0]
    return Polyline(np.vstack([p.points for p in parts]), np.vstack([p.joints for p in parts]),
                    np.concatenate([p.hints for p in parts]), first.start_heading,
                    first.goal_heading)


def shortcut(shortcutter: Shortcutter, line: Polyline, rates: Rates, attempts: int,
             rng: np.random.Generator) -> Polyline:
    """Random shortcuts that shorten the estimated time and stay valid (module docstring):
    half join two vertices, half two points inside legs (new vertices there)."""
    best = line.duration(rates)
    for attempt in range(attempts):
        n = len(line.points)
        if attempt % 2:  # between two points inside legs i < j
            i, j = sorted(rng.choice(n - 1, size=2, replace=n - 1 < 2))
            if j <= i:
                continue
            u, w = rng.uniform(0.0, 1.0, 2)
            candidate = _join(line.subset(np.arange(i + 1)), _point_on(line, i, u),
                              _point_on(line, j, w), line.subset(np.arange(j + 1, n)))
        else:  # between two vertices i < j − 1
            if n <= 2:
                continue
            i, j = sorted(rng.choice(n, size=2, replace=False))
            if j - i < 2:
                continue
            candidate = line.subset(np.concatenate((np.arange(i + 1), np.arange(j, n))))
        time = candidate.duration(rates)
        if time < best - 1e-9 and shortcutter.polyline_valid(candidate, shared=i):
            line, best = candidate, time
    return line
