"""Waiting for moving obstacles: the path–velocity decomposition (Kant & Zucker, 1986).

The path (wmm.planning.roadmap) avoids the static obstacles and the moving ones where they come
to rest (``World.at_rest``); the moving ones are known functions of time p_o(t)
(wmm.world.obstacles). So the time law, not the path, must keep the robot clear of them: the
timed reference q_ref(t) (wmm.planning.reference) is checked every ``step`` seconds against the
obstacles placed at that time (coal collisions with the margin, wmm.world.proximity ``clear``).
At the first conflict, at t_c, the robot instead stops at the knot it reaches ``back`` seconds
earlier and waits there Δ (a segment of zero length: q held, v = v̇ = 0), Δ = ``delay``,
2 ``delay``, ... until the reference is clear up to the end of that conflict; when the waiting
robot is itself in the way, or the wait grows past ``max_wait``, the stop moves ``back`` further
back. Then the next conflict, and so on. The result is a reference within the same limits
(the stops are those of the timing pass) that clears every obstacle at every checked instant,
or, when none is found, :class:`Blocked` — the caller keeps the reference without waits and
the distance barriers (wmm.control.distance_barrier) keep the clearance.

Between two checked instants an obstacle moves at most |ṗ_o| step and the robot at most its
speed limit times step; the margin of the plan (``[planner] margin``) exceeds that sum for the
defaults (0.05 s × (1 m/s + 0.6 m/s) = 0.08 m < 0.1 m).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from wmm.planning.reference import Reference
from wmm.world.proximity import ObstacleDistances

MAX_WAITS = 8
"""Waits at most (each resolves one conflict)."""


class Blocked(RuntimeError):
    """No waiting schedule clears the moving obstacles within the bounds."""


def first_conflict(reference: Reference, distances: ObstacleDistances, margin: float,
                   step: float) -> tuple[float, float] | None:
    """(first, last) time of the first run of checked instants at which the reference is
    closer than ``margin`` to an obstacle placed at that time; None: clear."""
    times = np.arange(0.0, reference.duration + step, step)
    first = None
    for t in times:
        blocked = not distances.clear(reference.at(float(t))[0], float(t), margin)
        if blocked and first is None:
            first = float(t)
        elif not blocked and first is not None:
            return first, float(t)
    return None if first is None else (first, float(times[-1]))


def wait_for_moving(reference: Reference, retime: Callable[[list[int]], Reference],
                    distances: ObstacleDistances, margin: float, step: float = 0.05,
                    back: float = 2.0, delay: float = 1.0, max_wait: float = 60.0
                    ) -> tuple[Reference, list[tuple[float, float]]]:
    """The reference with waits (module docstring) and the waits as (time, duration) pairs;
    ``retime(stops)`` times the same path with rest at those knots. Raises Blocked."""
    stops: list[tuple[int, float]] = []  # (knot of the un-waited reference, wait)
    for _ in range(MAX_WAITS + 1):
        timed = _with_waits(retime, stops, reference)
        conflict = first_conflict(timed, distances, margin, step)
        if conflict is None:
            return timed, [(float(timed.t[knot + k]), wait)
                           for k, (knot, wait) in enumerate(sorted(stops))]
        if len(stops) == MAX_WAITS:
            break
        found = False
        offset = back
        while not found and offset <= conflict[0] + back:
            earlier = float(timed.t[0]) if conflict[0] - offset <= 0 else conflict[0] - offset
            knot = _plain_knot(timed, stops, earlier)
            wait = delay
            while wait <= max_wait:
                trial = _with_waits(retime, [*stops, (knot, wait)], reference)
                again = first_conflict(trial, distances, margin, step)
                if again is None or again[0] > conflict[1] + wait:
                    stops.append((knot, wait))
                    found = True
                    break
                wait += delay
            offset += back
        if not found:
            raise Blocked(f"no wait clears the moving obstacles at t = {conflict[0]:.2f} s")
    raise Blocked(f"more than {MAX_WAITS} waits needed")


def _with_waits(retime: Callable[[list[int]], Reference], stops: list[tuple[int, float]],
                base: Reference) -> Reference:
    """The path timed with rest at the stops' knots, then each wait inserted."""
    if not stops:
        return base
    timed = retime(sorted({knot for knot, _ in stops}))
    for k, (knot, wait) in enumerate(sorted(stops)):
        timed = timed.waiting(knot + k, wait)  # earlier waits shifted the knots by one each
    return timed


def _plain_knot(timed: Reference, stops: list[tuple[int, float]], time: float) -> int:
    """The knot of the un-waited path that ``timed`` (with ``stops`` inserted) is at, at time."""
    knot = timed.knot_at(time)
    inserted = sum(1 for k, (plain, _) in enumerate(sorted(stops)) if plain + k < knot)
    return max(0, knot - inserted)
