"""Arrays packed into a few flat buffers for a compiled call, and their blocks read back.

numba unboxes every array argument of a compiled call at every call, whether the array changed
or not: a call that takes its fixed arrays as three flat buffers (ints, floats, work) costs
three unboxings, not one per array. ``pack_blocks`` builds the buffers, a header
at the start of ``ints`` (per block its start in its buffer and its shape padded to three
dimensions) and each array as a view of its buffer, so that Python reads and writes the
arrays in place; ``block`` is the compiled side's view of a block (``vector`` that of a block
of at most one axis, cheaper). The blocks are the same
memory in the same layout (C order) as the arrays they replace: a kernel reads the same
numbers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def pack_blocks(floats: list[np.ndarray], ints: list[np.ndarray], work: list[np.ndarray]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[np.ndarray]]:
    """Arrays packed into three flat buffers for a compiled call: (ints, floats, work) and each
    array as a view of its buffer (its own shape). The blocks are numbered floats first, then
    ints, then work; ``ints`` starts with the header, per block its start in its buffer and
    its shape padded to three dimensions (``block`` reads it). numba unboxes every array
    argument at every call: a few buffers cost less than many arrays."""
    groups = (floats, ints, work)
    count = sum(map(len, groups))
    header = np.zeros(4 * count, dtype=np.int64)
    layout, number = [], 0
    for group, arrays in enumerate(groups):
        used = len(header) if group == 1 else 0
        for array in arrays:
            header[4 * number:4 * number + 4] = used, *((1,) * (3 - array.ndim) + array.shape)
            layout.append((group, used, array.shape))
            used += array.size
            number += 1
    buffers = (np.concatenate([np.zeros(0), *[a.ravel() for a in floats]]),
               np.concatenate([header, *[a.ravel() for a in ints]]).astype(np.int64),
               np.concatenate([np.zeros(0), *[a.ravel() for a in work]]))
    views = [buffers[group][start:start + math.prod(shape)].reshape(shape)
             for group, start, shape in layout]
    return buffers[1], buffers[0], buffers[2], views


@njit(cache=True, inline="always")
def block(buffer, ints, number):
    """Block ``number`` of ``buffer`` (packed by ``pack_blocks``) as a 3-d view (its shape from
    the header); inlined (each block number is a literal: called, it would compile once per
    block)."""
    start, a, b, c = ints[4 * number], ints[4 * number + 1], ints[4 * number + 2], \
        ints[4 * number + 3]
    return buffer[start:start + a * b * c].reshape((a, b, c))


@njit(cache=True, inline="always")
def vector(buffer, ints, number):
    """Block ``number`` of ``buffer`` as a 1-d view, for a block of at most one axis (``block``'s
    [0, 0], the same memory): a slice, without numba's reshape (~40 ns a call, most of a small
    kernel's reads)."""
    start = ints[4 * number]
    return buffer[start:start + ints[4 * number + 3]]
