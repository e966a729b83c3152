"""Equations of motion of the constrained robot, three equivalent forms.

- :mod:`wmm.dynamics.reduced`: Sᵀ M S v̇ = Sᵀ B τ − Sᵀ h in reduced velocities (the simulator's
  form, defined through singularities);
- :mod:`wmm.dynamics.task_space`: the paper's task-space form (10)–(12), needs J⁻¹;
- :mod:`wmm.dynamics.kkt`: eq. (9) with the multipliers λ (tyre forces);
- :mod:`wmm.dynamics.contact`: the ground wrench (centroidal momentum rate), the normal loads,
  ZMP, tip margin, force angle and friction use.

May import :mod:`wmm.model` and :mod:`wmm.files` (docs/architecture.md).
"""

from wmm.dynamics.reduced import reduced_acceleration, solve_spd

__all__ = ["reduced_acceleration", "solve_spd"]
