"""Controllers: the torque law, the terms added to it, and the filter that keeps it within limits.

- :mod:`wmm.control.controller`: the ``Controller`` protocol the simulator runs (τ, V, error);
- :mod:`wmm.control.apf`: the paper's APF law, PD plus gravity (17)–(19) without J⁻¹, with
  null-space terms for redundant robots;
- :mod:`wmm.control.repulsion`, :mod:`wmm.control.vortex`, :mod:`wmm.control.obstacle_apf`:
  FIRAS repulsion on the whole body, the vortex escape field, and the obstacle controller;
- :mod:`wmm.control.limits`, :mod:`wmm.control.distance_barrier`: the limit QP with its speed,
  joint-range and distance barriers; :mod:`wmm.control.active_set`: its exact QP solver (numba);
- :mod:`wmm.control.friction_barrier`, :mod:`wmm.control.zmp_barrier`,
  :mod:`wmm.control.com_barrier`: the ground contact's rows (friction pyramid, ZMP, centre of
  mass over the support polygon);
- :mod:`wmm.control.tracking`, :mod:`wmm.control.holonomic_tracking`: following a planned
  reference (wmm.planning) on a base with an axle, and on an omnidirectional one.

May import :mod:`wmm.planning`, :mod:`wmm.world`, :mod:`wmm.dynamics`, :mod:`wmm.model` and
:mod:`wmm.files` (docs/architecture.md). Only the light names are re-exported here; the QP and
the obstacle terms (numba, coal) are imported from their modules, on the path that needs them.
"""

from wmm.control.apf import APFController
from wmm.control.controller import Controller, Recorder

__all__ = ["APFController", "Controller", "Recorder"]
