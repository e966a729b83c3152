"""The closed loop in time: integrating the reduced dynamics under a controller, and reading it.

- :mod:`wmm.simulation.simulate`: ``simulate()`` with DOP853 / RK45 / RK4, the per-sample
  records, stopping on NaN, divergence, integrator failure, Ctrl-C or a ``stop`` request;
- :mod:`wmm.simulation.budget`: samples, steps and memory of a run, counted before it starts;
- :mod:`wmm.simulation.singularity`: the passages through det J = 0 found in a run;
- :mod:`wmm.simulation.compiled`, :mod:`wmm.simulation.kernel`, :mod:`wmm.simulation.dop853`:
  the compiled closed loop (numba) that ``simulate()`` runs for the controllers it knows, tested
  against the readable one (``ClosedLoop``), and DOP853 with its step arithmetic compiled.

May import :mod:`wmm.control`, :mod:`wmm.world`, :mod:`wmm.dynamics`, :mod:`wmm.model`,
:mod:`wmm.files` (docs/architecture.md).
"""

from wmm.simulation.simulate import SimulationOptions, SimulationResult, simulate

__all__ = ["SimulationOptions", "SimulationResult", "simulate"]
