"""What a run will cost, counted before it starts: samples, right-hand-side evaluations, memory.

Samples: a run records one row of every array at 0, Δ, 2Δ, … ≤ t_final (Δ =
simulation.sample_dt), n = ⌈t_final/Δ + ½⌉ rows; more than MAX_SAMPLES is refused outright.

Evaluations of the closed loop y ↦ ẏ: RK4 takes t_final/h steps of h = simulation.rk4_step, 4
evaluations each. An adaptive explicit method cannot take steps much longer than its stability
limit, h ρ ≲ c, where ρ is the spectral radius of ∂ẏ/∂y (the closed loop's fastest mode): on a
long run it evaluates the loop about t_final · ρ · ADAPTIVE_RATE[method] times (measured on the
paper's scenario, K = I: beyond t = 4000 s, DOP853 makes 1.652 evaluations per second with
ρ = 0.549 /s at the goal, h ρ ≈ 4.0; RK45 1.185, h ρ ≈ 2.8). ρ is taken at the start, where the
paper's scenario has 0.846 /s, so the estimate errs high there (by 1.5×). A run estimated at
more than MAX_EVALUATIONS evaluations is refused: at the paper robot's 33 µs per evaluation
that is about 37 hours, a run that would not finish.

Memory: a sample of F numbers is held as one row (ROW_OVERHEAD bytes of numpy header and list
slot, 8 F of data) while the run goes on, then as COPIES − 1 further copies of 8 F bytes (the
stacked table, the arrays cut from it, the CSV's table): about n (ROW_OVERHEAD + 8 F · COPIES)
bytes at the peak. A run whose estimate exceeds the memory available now (MemAvailable of
/proc/meminfo, else the physical memory) is refused with the numbers.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from wmm.errors import InputError

MAX_SAMPLES = 10**9
MAX_EVALUATIONS = 4 * 10**9
ADAPTIVE_RATE = {"DOP853": 3.0, "RK45": 2.2}
"""Evaluations per simulated second and per 1/s of ρ (1.652 / 0.549 and 1.185 / 0.549,
rounded up; see the module docstring)."""
ROW_OVERHEAD = 120
"""Bytes per sample besides the numbers: the row array's header (112) and its list slot (8)."""
COPIES = 4
"""How many 8-byte copies of each number exist at the peak (see the module docstring)."""


def sample_count(t_final: float, sample_dt: float) -> int:
    """n = ⌈t_final/Δ + ½⌉: the samples 0, Δ, … ≤ t_final (+ Δ/2, as sample_times counts)."""
    ratio = t_final / sample_dt
    if not ratio < MAX_SAMPLES:
        raise InputError(f"simulation: t_final / sample_dt = {ratio:.3g} samples, more than the "
                         f"{MAX_SAMPLES:.0e} a run can hold; raise sample_dt or lower t_final")
    return math.ceil(ratio + 0.5)


def _refuse(evaluations: float, why: str, remedy: str) -> None:
    if evaluations > MAX_EVALUATIONS:
        raise InputError(f"simulation: {why} take about {evaluations:.2g} evaluations of the "
                         f"closed loop, more than the {MAX_EVALUATIONS:.0e} a run may take (it "
                         f"would not finish); {remedy}")


def check_rk4_steps(samples: int, steps_per_sample: int) -> None:
    """Refuse RK4 runs beyond MAX_EVALUATIONS (4 per step)."""
    steps = (samples - 1) * steps_per_sample
    _refuse(4.0 * steps, f"t_final / rk4_step = {steps:.3g} RK4 steps", "raise rk4_step or "
            "lower t_final")


def spectral_radius(rate: Callable[[np.ndarray], np.ndarray], y: np.ndarray) -> float:
    """ρ(∂ẏ/∂y) at y by central differences (step 1e-6 max(1, |y_i|))."""
    columns = []
    for i in range(len(y)):
        step = 1e-6 * max(1.0, abs(float(y[i])))
        e = np.zeros(len(y))
        e[i] = step
        columns.append((rate(y + e) - rate(y - e)) / (2 * step))
    return float(np.abs(np.linalg.eigvals(np.column_stack(columns))).max())


def check_adaptive_evaluations(method: str, t_final: float, rho: float) -> None:
    """Refuse adaptive runs estimated beyond MAX_EVALUATIONS (t_final · ρ · ADAPTIVE_RATE)."""
    _refuse(t_final * rho * ADAPTIVE_RATE[method], f"{method}'s steps over t_final = "
            f"{t_final:.3g} s (their length held by the closed loop's fastest mode, ρ = "
            f"{rho:.3g} /s)", "lower t_final")


def record_bytes(samples: int, floats: int) -> int:
    """The peak memory of the records of ``samples`` rows of ``floats`` numbers (bytes)."""
    return samples * (ROW_OVERHEAD + 8 * COPIES * floats)


def available_memory() -> int | None:
    """Bytes of memory available now (MemAvailable), else physical memory, else None."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def check_memory(samples: int, floats: int) -> None:
    """Refuse a run whose records would not fit in the memory available now."""
    available = available_memory()
    need = record_bytes(samples, floats)
    if available is not None and need > available:
        raise InputError(f"simulation: {samples:.3g} samples (t_final / sample_dt) of {floats} "
                         f"numbers need about {need / 1e9:.3g} GB of memory, more than the "
                         f"{available / 1e9:.3g} GB available; raise sample_dt or lower t_final")
