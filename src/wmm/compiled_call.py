"""A numba function's compiled entry point: calling it without numba's per-call type dispatch.

numba's dispatcher finds, at every call, the compiled overload for the arguments' types (typeof
of each argument, then a look-up); on a hot path with many array arguments that costs as much
as the arithmetic. Once the types are fixed — buffers made once by the caller — the overload's
``entry_point`` takes the arguments directly. The simulator's kernels (wmm.simulation.compiled,
wmm.simulation.dop853) and the planner's per-state check (wmm.planning.validity) call theirs so.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def entry_point(function: Any, *args: Any) -> Callable[..., Any]:
    """Call the numba function once (compiling it or loading it from the cache) and return
    its compiled overload for these argument types, callable without type dispatch: the caller
    must pass arguments of exactly these types (array layouts included) from then on."""
    function(*args)
    return function.overloads[tuple(function.typeof_pyval(a) for a in args)].entry_point
