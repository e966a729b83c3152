"""The compiled calls whose fixed arrays travel in flat buffers (wmm.flat_buffers) against the
same kernels called with the arrays one by one: the distance screen
(wmm.control.distance_kernel.screen), the planned stack's assembly
(wmm.control.qp_assembly.packed_stack) and the limit QP's step (packed_limit_step), on random
inputs, with every output and buffer bit for bit (np.array_equal and the signs of zeros).
"""

from __future__ import annotations

import numpy as np

from wmm.control.barrier_kernels import distance_screen
from wmm.control.distance_kernel import screen
from wmm.control.qp_assembly import assemble_stack, limit_step, packed_limit_step, packed_stack
from wmm.flat_buffers import block, pack_blocks, vector


def _same(ours: np.ndarray, theirs: np.ndarray) -> bool:
    return bool(np.array_equal(ours, theirs) and np.array_equal(np.signbit(ours),
                                                                 np.signbit(theirs)))


def test_packed_blocks_are_views_of_their_buffers_with_the_arrays_numbers_and_shapes():
    """pack_blocks' views hold the arrays (their shapes, dtypes, numbers); a write through a
    view is the buffer's; ``block`` (compiled) reads each block, shape padded to three axes,
    ``vector`` those of at most one axis."""
    from numba import njit

    rng = np.random.default_rng(3)
    floats = [rng.normal(size=(2, 3)), np.zeros((0, 2)), rng.normal(size=4)]
    ints = [np.arange(5, dtype=np.int64), np.zeros(0, dtype=np.int64)]
    work = [rng.normal(size=(3, 2, 2))]
    ints_buffer, floats_buffer, work_buffer, views = pack_blocks(floats, ints, work)
    read = njit(lambda buffer, ints, number: block(buffer, ints, number).copy())
    buffers = [floats_buffer] * 3 + [ints_buffer] * 2 + [work_buffer]
    for number, (array, view, buffer) in enumerate(zip([*floats, *ints, *work], views, buffers,
                                                      strict=True)):
        assert view.shape == array.shape and view.dtype == array.dtype
        assert np.array_equal(view, array)
        assert view.size == 0 or np.shares_memory(view, buffer)
        assert np.array_equal(read(buffer, ints_buffer, number),
                              array.reshape((1,) * (3 - array.ndim) + array.shape))
    views[-1][1, 0, 1] = 7.0
    assert read(work_buffer, ints_buffer, 5)[1, 0, 1] == 7.0
    read_vector = njit(lambda buffer, ints, number: vector(buffer, ints, number).copy())
    for number in (2, 3, 4):  # the blocks of at most one axis: block's [0, 0]
        expected = read(buffers[number], ints_buffer, number)[0, 0]
        assert np.array_equal(read_vector(buffers[number], ints_buffer, number), expected)


def test_the_packed_screen_is_distance_screen_bit_for_bit():
    """screen against distance_screen with the same arrays, with and without a reference (its
    blocks NaN where there is none: not read), with drifting obstacles (the positions it sets)
    and without moving ones: reach, the answer, the positions, and h = reach − margin as
    numpy's subtraction."""
    rng = np.random.default_rng(5)
    answers = set()
    for case in range(40):
        joints, pairs, obstacles = 5, int(rng.integers(1, 8)), 3
        moving = np.arange(case % 3, dtype=np.int64)  # obstacles 0 … (none, one, two)
        drifting = np.arange(len(moving), dtype=np.int64)[::2].copy()
        velocities = rng.normal(0.0, 0.3, (joints, 6))
        placements = rng.normal(size=(joints, 12))
        joint_of_pair = rng.integers(1, joints, pairs).astype(np.int64)
        arrays = dict(
            radius=rng.uniform(0.0, 0.5, pairs), starts=rng.normal(size=(len(moving), 3)),
            drifts=rng.normal(size=(len(moving), 3)),
            constants=np.array([0.05, 0.7, 0.1, 1e-3]),
            joints=np.unique(joint_of_pair), joint_of_pair=joint_of_pair,
            obstacle_of_pair=rng.integers(0, obstacles, pairs).astype(np.int64),
            moving=moving, drifting=drifting, speed=rng.uniform(0.0, 0.4, obstacles),
            positions=rng.normal(size=(len(moving), 3)))
        positions = arrays["positions"].copy()
        reference = (case % 2 == 0)
        before = placements + rng.normal(0.0, 0.01, placements.shape) if reference else placements
        distances = rng.uniform(0.5, 8.0, pairs) if reference else np.zeros(0)
        then = positions + rng.normal(0.0, 0.01, positions.shape) if reference else positions
        ints, floats, work, views = pack_blocks(
            [arrays[k] for k in ("radius", "starts", "drifts", "constants")],
            [*[arrays[k] for k in ("joints", "joint_of_pair", "obstacle_of_pair", "moving",
                                   "drifting")], np.array([int(reference)]),
             np.full(pairs, -1, dtype=np.int64)],
            [*[arrays[k] for k in ("speed", "positions")], np.full(pairs, np.nan),
             np.full(pairs, np.nan), before if reference else np.full_like(before, np.nan),
             then if reference else np.full_like(then, np.nan),
             distances if reference else np.full(pairs, np.nan),
             *[np.zeros((pairs, 3)), np.zeros(pairs)] * 2, np.zeros(pairs)])
        t, expected_reach = float(rng.uniform(0, 10)), np.empty(pairs)
        margin, alpha, buffer, sure = arrays["constants"]
        expected = distance_screen(velocities, placements, arrays["joints"], arrays["speed"],
                                   joint_of_pair, arrays["obstacle_of_pair"], arrays["radius"],
                                   margin, alpha, buffer, before, distances, moving, drifting,
                                   arrays["starts"], arrays["drifts"], t, positions,
                                   then if reference else positions, sure, expected_reach)
        answer = screen(velocities, placements, ints, floats, work, t)
        answers.add(answer)
        reach, h = views[-10], views[-9]
        assert answer == expected
        assert _same(reach, expected_reach) and _same(views[-11], positions)
        assert _same(h, expected_reach - margin)
    assert answers == {True, False}


def _stack_arguments(rng: np.random.Generator, n: int, m: int, nv: int):
    """A random planned stack (speed rows, joint ranges, edges, given rows) and a state."""
    bounded, ranges, edges, given = (int(k) for k in rng.integers(0, 4, 4))
    size = 2 * bounded + ranges + edges + given
    root = rng.normal(size=(n, n))
    fixed_floats = [rng.uniform(0.1, 1.0, bounded), rng.choice([-1.0, 1.0], ranges),
                    rng.normal(size=ranges), rng.normal(size=(edges, 2)),
                    rng.normal(size=edges), np.array([0.05]), rng.uniform(0.5, 2.0, 7),
                    rng.normal(size=(n, m))]
    fixed_ints = [rng.choice(n, bounded, replace=False).astype(np.int64),
                  rng.integers(0, nv, ranges).astype(np.int64)]
    work = [np.empty((size, n)), np.empty(size), np.zeros((size, m)), np.empty((m, m)),
            np.empty((size, m)), np.empty(size)]
    state = [rng.normal(size=n), rng.normal(size=nv), rng.normal(size=(nv, n)),
             rng.normal(size=nv), rng.normal(size=nv)]
    com = [rng.normal(size=3), rng.normal(size=3), rng.normal(size=3), rng.normal(size=(3, nv))]
    rows = [rng.normal(size=given), rng.normal(size=(given, n)), rng.normal(size=given),
            rng.normal(size=given)]
    dynamics = [root @ root.T + 0.1 * np.eye(n), rng.normal(size=n)]
    return fixed_floats, fixed_ints, work, state, com, rows, dynamics


def test_the_packed_stack_is_assemble_stack_bit_for_bit():
    """packed_stack against assemble_stack with the same arrays (each kind of row present or
    not): the answer, W, Â, b̂ and the scratch rows."""
    rng = np.random.default_rng(7)
    for _ in range(40):
        floats, ints, work, state, com, rows, dynamics = _stack_arguments(rng, 4, 4, 7)
        ints_buffer, floats_buffer, work_buffer, views = pack_blocks(floats, ints, work)
        speed_bounds, sign, offset, normals, edges, margin, alphas, reduced_input = floats
        expected = assemble_stack(*state, ints[0], speed_bounds, ints[1], sign, offset, normals,
                                  edges, float(margin[0]), *com, *rows, alphas, dynamics[0],
                                  reduced_input, dynamics[1], *work)
        answer = packed_stack(*state, *com, *rows, *dynamics, ints_buffer, floats_buffer,
                              work_buffer)
        assert answer == expected
        for ours, theirs in zip(views[-6:], work, strict=True):
            assert _same(ours, theirs)


def test_the_packed_limit_step_is_limit_step_bit_for_bit():
    """packed_limit_step against limit_step with the same arrays, along sequences of random
    problems (warm starts carried over), with and without a spin term: the status, the largest
    slack, τ, δ and every QP buffer."""
    rng = np.random.default_rng(11)
    statuses = set()
    for sequence in range(30):
        n, p = 5, int(rng.integers(0, 8))
        torque = rng.uniform(0.5, 3.0, n)
        spin = np.zeros((0, 0))
        if sequence % 3 == 0:
            axis = rng.normal(size=(n, 1))
            spin = axis @ axis.T / float((axis.T @ axis)[0, 0])
        H, g = np.zeros((n + p, n + p)), np.zeros(n + p)
        H[n:, n:], g[n:] = 1e-4 * np.eye(p), 100.0
        G = np.zeros((2 * p + 2 * n, n + p))
        G[:p, n:] = G[p:2 * p, n:] = np.eye(p)
        G[2 * p:2 * p + n, :n], G[2 * p + n:, :n] = np.eye(n), -np.eye(n)
        low = np.concatenate((np.zeros(2 * p), -torque, -torque))
        sets = [np.zeros(2 * p + 2 * n, dtype=np.int64) for _ in range(2)]
        qp = [H, g, G, low, np.zeros(n + p), np.zeros(n + p)]
        ints, floats, work, views = pack_blocks([torque, spin], [np.array([200]), *sets],
                                                [array.copy() for array in qp])
        for _ in range(10):
            root = rng.normal(size=(n, n))
            W = root @ root.T + 0.1 * np.eye(n)
            A = rng.normal(size=(p, n))
            tau_nominal = rng.normal(0.0, 2.0, n)
            b = A @ tau_nominal + rng.normal(0.0, 0.5, p) - 0.3
            factor = 1e-6 * float(np.diag(W).mean()) if spin.size else 0.0
            tau, slack, expected_tau, expected_slack = (np.zeros(n), np.zeros(p), np.zeros(n),
                                                        np.zeros(p))
            H, g, G, low, start, x = qp
            expected = limit_step(tau_nominal, torque, W, A, b, spin, factor, H, g, G, low,
                                  sets[0], start, sets[1], x, 200, expected_tau, expected_slack)
            answer = packed_limit_step(tau_nominal, W, A, b, factor, ints, floats, work, tau,
                                       slack)
            statuses.add(expected[0])
            assert answer == expected
            assert _same(tau, expected_tau) and _same(slack, expected_slack)
            for ours, theirs in zip(views[3:], [*sets, *qp], strict=True):
                assert _same(ours, theirs)
    assert len(statuses) > 1  # τ_nom feasible (NOMINAL) and QPs solved


def test_the_compiled_least_and_closer_are_numpys():
    """proximity's _least and _closer against ``min(initial=inf)`` and ``flatnonzero``: random
    entries, ties, infinities, NaN (propagated, as numpy's), none."""
    from wmm.world.proximity import _closer, _least

    rng = np.random.default_rng(13)
    cases = [np.zeros(0), np.array([np.inf, 1.0]), np.array([2.0, np.nan, -1.0]),
             np.array([-np.inf, 0.5]), *[rng.normal(size=int(rng.integers(1, 9)))
                                         for _ in range(30)]]
    for values in cases:
        expected = float(values.min(initial=np.inf))
        assert _least(values) == expected or (np.isnan(expected) and np.isnan(_least(values)))
        other = np.round(rng.normal(size=len(values)), 1)
        closer = _closer(other, np.round(values, 1))
        assert closer.dtype == np.int64
        assert np.array_equal(closer, np.flatnonzero(other < np.round(values, 1)))
