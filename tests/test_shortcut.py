"""The shortcutter's polyline check (wmm.planning.shortcut.Shortcutter.polyline_clear) against
the formulation it replaces: each leg and turn keyed by its kind and its numbers' bytes joined
one part at a time (ndarray.tobytes, struct.pack of a heading), checked the first time met.

Asserted exactly: the same bad legs, and the same validity calls (the configurations' bytes and
the order, in sequence: the planner's reference answers may depend on the states it was asked
before, wmm.planning.validity) over polylines that share legs and turns, as the shortcuts'
candidates do.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable
from typing import Any

import numpy as np

import wmm
from wmm.planning.base_motion import base_motion
from wmm.planning.configurations import Configurations
from wmm.planning.shortcut import Polyline, Shortcutter

ROBOT = wmm.Robot.from_config("paper")


def _recording(calls: list[tuple[bytes, bytes]]) -> Callable[[np.ndarray, np.ndarray], bool]:
    """A validity of batches that records each call and answers by the states' bytes (about
    one batch in five invalid)."""
    def all_valid(q: np.ndarray, order: np.ndarray) -> bool:
        calls.append((q.tobytes(), order.tobytes()))
        return zlib.crc32(q.tobytes()) % 5 != 0

    return all_valid


def _former_polyline_clear(cutter: Shortcutter, line: Polyline,
                           cache: dict[tuple[str, bytes], bool]) -> list[int]:
    """The replaced formulation of polyline_clear."""
    def clear(states: Callable[..., Any], *motion: Any) -> bool:
        tag = (states.__name__, b"".join([part.tobytes() if isinstance(part, np.ndarray)
                                          else struct.pack("d", part) for part in motion]))
        if tag not in cache:
            cache[tag] = cutter.valid(states(*motion))
        return cache[tag]

    bad = []
    headings, turns = line.headings, line.turns
    for k, heading in enumerate(headings):
        a, b, ja, jb = line.points[k], line.points[k + 1], line.joints[k], line.joints[k + 1]
        ok = clear(cutter.leg, a, b, heading, ja, jb) and all(
            clear(cutter.turn, line.points[v], *turns[v], line.joints[v]) for v in (k, k + 1))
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
