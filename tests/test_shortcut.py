"""The shortcutter's polyline check (wmm.planning.shortcut.Shortcutter.polyline_clear) against
the formulation it replaces: each leg and turn keyed by its kind and its numbers' bytes joined
one part at a time (ndarray.tobytes, struct.pack of a heading), checked the first time met; a
polyline's headings (compiled) against the Python floats' formulation they replace; the
shortcuts' check (Shortcutter.polyline_valid) against that formulation's "no bad leg"; a dense
path (Shortcutter.dense, one batch) against its parts made one at a time; a polyline's
estimated time (compiled) against the numpy formulation it replaces, bit for bit.

Asserted exactly: the same bad legs, and the same validity calls (the configurations' bytes and
the order, in sequence: the planner's reference answers may depend on the states it was asked
before, wmm.planning.validity) over polylines that share legs and turns, as the shortcuts'
candidates do; the same answers of polyline_valid where each state's validity is a function of
the state, the shortcuts' candidates sharing their first legs with a valid polyline.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Callable
from typing import Any

import numpy as np

import wmm
from wmm.planning.base_motion import base_motion, wrap_angle
from wmm.planning.configurations import LEG, TURN, Configurations
from wmm.planning.shortcut import Polyline, Rates, Shortcutter, _coarse_to_fine, _numpy_sum

ROBOT = wmm.Robot.from_config("paper")


def _recording(calls: list[tuple[bytes, bytes]]) -> Callable[[np.ndarray, np.ndarray], int]:
    """A validity of batches that records each call and answers by the states' bytes (about
    one batch in five invalid: at its first state)."""
    def first_invalid(q: np.ndarray, order: np.ndarray) -> int:
        calls.append((q.tobytes(), order.tobytes()))
        return 0 if zlib.crc32(q.tobytes()) % 5 == 0 else len(order)

    return first_invalid


def _by_state(asked: list[int]) -> Callable[[np.ndarray, np.ndarray], int]:
    """A validity of states, a function of each state's bytes (about one in 150 invalid),
    checked in the order given up to the first invalid one; each call's count of states
    checked is appended to ``asked``."""
    def first_invalid(q: np.ndarray, order: np.ndarray) -> int:
        position = next((p for p, k in enumerate(order.tolist())
                         if zlib.crc32(q[k].tobytes()) % 150 == 0), len(order))
        asked.append(min(position + 1, len(order)))
        return position

    return first_invalid


def _leg(cutter: Shortcutter, a: np.ndarray, b: np.ndarray, heading: float, ja: np.ndarray,
         jb: np.ndarray) -> np.ndarray:
    """A leg's configurations, made alone."""
    return cutter.states(np.r_[LEG, a, b, heading, heading, ja, jb][None])[0]


def _turn(cutter: Shortcutter, p: np.ndarray, start: float, end: float,
          joints: np.ndarray) -> np.ndarray:
    """A turn's configurations, made alone."""
    return cutter.states(np.r_[TURN, p, p, start, end, joints, joints][None])[0]


def _former_polyline_clear(cutter: Shortcutter, line: Polyline,
                           cache: dict[tuple[str, bytes], bool]) -> list[int]:
    """The replaced formulation of polyline_clear."""
    def clear(states: Callable[..., Any], *motion: Any) -> bool:
        tag = (states.__name__, b"".join([part.tobytes() if isinstance(part, np.ndarray)
                                          else struct.pack("d", part) for part in motion]))
        if tag not in cache:
            cache[tag] = cutter.valid(states(*motion))
        return cache[tag]

    def leg(a: np.ndarray, b: np.ndarray, heading: float, ja: np.ndarray,
            jb: np.ndarray) -> np.ndarray:
        return _leg(cutter, a, b, heading, ja, jb)

    def turn(p: np.ndarray, start: float, end: float, joints: np.ndarray) -> np.ndarray:
        return _turn(cutter, p, start, end, joints)

    bad = []
    headings, turns = line.headings, line.turns
    for k, heading in enumerate(headings):
        a, b, ja, jb = line.points[k], line.points[k + 1], line.joints[k], line.joints[k + 1]
        ok = clear(leg, a, b, heading, ja, jb) and all(
            clear(turn, line.points[v], *turns[v], line.joints[v]) for v in (k, k + 1))
        if not ok:
            bad.append(k)
    return bad


def test_a_polylines_check_is_the_former_one_call_for_call() -> None:
    """60 random polylines (one with a repeated point: a leg that does not move) and 10 subsets
    of each (shared legs and turns, met again): the same answers and validity calls."""
    rng = np.random.default_rng(5)
    arm = list(ROBOT.arm_indices)
    configurations = Configurations(base_motion(ROBOT), ROBOT.random_configuration(rng), arm)
    calls: list[list[tuple[bytes, bytes]]] = [[], []]
    cutters = [Shortcutter(_recording(c), configurations, 0.7, 0.05) for c in calls]
    cache: dict[tuple[str, bytes], bool] = {}
    for trial in range(60):
        n = int(rng.integers(2, 10))
        points = rng.uniform(-2.0, 2.0, (n, 2))
        if trial == 0:
            points[1] = points[0]
        line = Polyline(points, rng.uniform(-2.0, 2.0, (n, len(arm))),
                        rng.uniform(-7.0, 7.0, n), *rng.uniform(-7.0, 7.0, 2).tolist())
        for _ in range(10):
            keep = np.flatnonzero(rng.uniform(size=n) < 0.7)
            candidate = line if len(keep) < 1 else line.subset(keep)
            assert (cutters[0].polyline_clear(candidate)
                    == _former_polyline_clear(cutters[1], candidate, cache))
            assert calls[0] == calls[1]
    assert len(calls[0]) > 500


def test_a_shortcuts_check_answers_as_the_former_polyline_check() -> None:
    """40 random polylines and 10 candidates of each (subsets; and, of a polyline with no bad
    leg, its vertices i and j > i + 1 joined, its first i legs shared): polyline_valid is
    ``not`` the former polyline_clear (its own cache, the same validity of states), in two
    validity calls at most (the coarse states, then the others), and checks fewer states over
    all of them."""
    rng = np.random.default_rng(7)
    arm = list(ROBOT.arm_indices)
    configurations = Configurations(base_motion(ROBOT), ROBOT.random_configuration(rng), arm)
    asked: list[list[int]] = [[], []]
    cutters = [Shortcutter(_by_state(a), configurations, 0.7, 0.05) for a in asked]
    cache: dict[tuple[str, bytes], bool] = {}
    answers, joined = [], 0
    for _ in range(40):
        n = int(rng.integers(3, 10))
        line = Polyline(rng.uniform(-1.0, 1.0, (n, 2)), rng.uniform(-1.0, 1.0, (n, len(arm))),
                        rng.uniform(-7.0, 7.0, n), *rng.uniform(-7.0, 7.0, 2).tolist())
        for _ in range(10):
            calls = len(asked[0])
            i, j = sorted(rng.choice(n, size=2, replace=False).tolist())
            if j - i > 1 and not _former_polyline_clear(cutters[1], line, cache):
                candidate, shared = line.subset(np.r_[0:i + 1, j:n]), i
                joined += 1
            else:
                keep = np.flatnonzero(rng.uniform(size=n) < 0.7)
                candidate, shared = line if len(keep) < 2 else line.subset(keep), 0
            expected = not _former_polyline_clear(cutters[1], candidate, cache)
            assert cutters[0].polyline_valid(candidate, shared) == expected
            assert len(asked[0]) - calls <= 2
            answers.append(expected)
    assert joined > 20 and 50 < sum(answers) < len(answers) - 50
    assert sum(asked[0]) < sum(asked[1])


def test_the_coarse_to_fine_order_is_every_8th_state_of_each_part_then_the_others() -> None:
    """_coarse_to_fine of 50 random part counts (2–40 states, 1–12 parts) is the readable
    formulation's: each part's own order numbered after the states of the parts before it."""
    rng = np.random.default_rng(9)
    for _ in range(50):
        counts = rng.integers(2, 41, int(rng.integers(1, 13)))
        starts = np.cumsum(counts) - counts
        coarse = [start + k for start, n in zip(starts, counts, strict=True)
                  for k in range(0, n, 8)]
        fine = [start + k for start, n in zip(starts, counts, strict=True)
                for k in range(n) if k % 8]
        order, first = _coarse_to_fine(counts)
        assert order.tolist() == coarse + fine and first == len(coarse)


def _former_duration(line: Polyline, rates: Rates) -> float:
    """The replaced formulation of Polyline.duration (numpy)."""
    lengths = np.hypot(*np.diff(line.points, axis=0).T)
    joint = np.abs(np.diff(line.joints, axis=0)) / rates.joints
    legs = np.maximum(lengths / rates.forward, joint.max(axis=1, initial=0.0))
    turning = np.array([abs(b - a) for a, b in line.turns])
    stops = np.count_nonzero(turning > 1e-6) + len(lengths)
    return float(legs.sum() + turning.sum() / rates.turn + stops * rates.stop)


def test_a_polylines_duration_is_the_former_one_bit_for_bit() -> None:
    """Polyline.duration of 1500 random polylines (1–300 vertices, some repeated: legs and
    turns of none) is the former numpy formulation's, bit for bit; the compiled sum is
    numpy's over 0–2000 terms and a few longer (to 50 000) of magnitudes over 6 decades."""
    rng = np.random.default_rng(10)
    rates = Rates(0.4, 0.8, np.array([0.7, 0.9]), 0.5)
    for trial in range(1500):
        n = int(rng.integers(1, 300)) if trial % 3 == 0 else int(rng.integers(1, 12))
        points = rng.uniform(-3.0, 3.0, (n, 2))
        joints = rng.uniform(-2.0, 2.0, (n, 2))
        if n > 2 and trial % 2 == 0:
            points[2], joints[2] = points[1], joints[1]
        line = Polyline(points, joints, rng.uniform(-7.0, 7.0, n),
                        *rng.uniform(-7.0, 7.0, 2).tolist())
        assert struct.pack("d", line.duration(rates)) == struct.pack(
            "d", _former_duration(line, rates))
    for n in [*range(2001), 8191, 8192, 8193, 20000, 50000]:
        values = rng.uniform(0.0, 1.0, n) * 10.0 ** rng.uniform(-3.0, 3.0, n)
        assert struct.pack("d", _numpy_sum(values, 0, n)) == struct.pack("d", values.sum())


def test_a_dense_path_is_its_turns_and_legs_one_after_the_other() -> None:
    """Shortcutter.dense of 30 random polylines (1–9 vertices) is the former formulation's:
    turn, leg, turn, ..., turn, each made alone, all but the first without its first state
    (the previous one's last), bit for bit."""
    rng = np.random.default_rng(8)
    arm = list(ROBOT.arm_indices)
    configurations = Configurations(base_motion(ROBOT), ROBOT.random_configuration(rng), arm)
    cutter = Shortcutter(lambda q, order: len(order), configurations, 0.7, 0.05)
    for _ in range(30):
        n = int(rng.integers(1, 10))
        line = Polyline(rng.uniform(-2.0, 2.0, (n, 2)), rng.uniform(-2.0, 2.0, (n, len(arm))),
                        rng.uniform(-7.0, 7.0, n), *rng.uniform(-7.0, 7.0, 2).tolist())
        parts: list[np.ndarray] = []
        for k in range(n):
            turn = _turn(cutter, line.points[k], *line.turns[k], line.joints[k])
            parts.append(turn[1:] if parts else turn)
            if k < n - 1:
                parts.append(_leg(cutter, line.points[k], line.points[k + 1], line.headings[k],
                                  line.joints[k], line.joints[k + 1])[1:])
        assert cutter.dense(line).tobytes() == np.vstack(parts).tobytes()


def _former_headings(line: Polyline) -> list[float]:
    """The replaced formulation of Polyline.headings (numpy's hypot, Python's floats)."""
    out, previous = [], line.start_heading
    steps = np.diff(line.points, axis=0)
    moving = (np.hypot(steps[:, 0], steps[:, 1]) > 1e-9).tolist()
    for (dx, dy), hint, moves in zip(steps.tolist(), line.hints[:-1].tolist(), moving,
                                     strict=True):
        if moves:
            ahead = math.atan2(dy, dx)
            facing = ahead if abs(wrap_angle(ahead - hint)) <= math.pi / 2 else ahead + math.pi
            previous = previous + wrap_angle(facing - previous)
        out.append(previous)
    return out


def test_a_polylines_headings_are_the_former_ones_bit_for_bit() -> None:
    """2000 random polylines of 1–12 vertices (points over ±3 m, some repeated or 1e-9 m
    apart: legs that do not move, or barely; hints and end headings over ±4π, some hints ±π/2
    from a leg's direction): the same headings, bit for bit."""
    rng = np.random.default_rng(6)
    for trial in range(2000):
        n = int(rng.integers(1, 13))
        points = rng.uniform(-3.0, 3.0, (n, 2))
        hints = rng.uniform(-4 * math.pi, 4 * math.pi, n)
        if n > 2 and trial % 3 == 0:
            points[2] = points[1] + rng.choice([0.0, 1e-9, 2e-9]) * np.array([0.6, 0.8])
        if n > 1 and trial % 5 == 0:
            dx, dy = points[1] - points[0]
            hints[0] = math.atan2(dy, dx) + rng.choice([-1.0, 1.0]) * math.pi / 2
        line = Polyline(points, np.zeros((n, 0)), hints, *rng.uniform(-4 * math.pi,
                                                                      4 * math.pi, 2).tolist())
        expected = _former_headings(line)
        assert np.array(line.headings).view(np.int64).tolist() == np.array(
            expected, dtype=float).view(np.int64).tolist()
