"""The APF law with whole-body obstacle repulsion, and the ``[planner]`` scenario section.

In reduced velocities (wmm.control.apf for the attractive part, eq. 19 without J⁻¹)::

    u = Sᵀ G + Jᵀ (K e − K_D Ẋ) + u_rep [+ u_vortex],     τ = (Sᵀ B)⁻¹ u

u_rep is the FIRAS force of every (control body, obstacle) pair within ρ0 (wmm.control.repulsion);
u_vortex the tangential escape field (wmm.control.vortex), only for ``method = "vortex"``. The
monitored function is V = φ_art + Σ φ_rep + ½ vᵀ Sᵀ M S v (non-increasing for "apf" with
static obstacles).

    [planner]
    method = "apf"        # "apf" (attractive + repulsive) | "vortex" (plus the vortex field)
    eta = 1.0             # FIRAS gain η (N m²... so that f = η (1/ρ − 1/ρ0)/ρ² is in N)
    rho0 = 0.5            # influence distance ρ0 (m)
    vortex = 1.0          # κ: vortex strength relative to f; sign = circulation sense

Moving obstacles are seen where they are at the state's time ``terms.t`` (set by the
simulator at every right-hand-side evaluation), so any integrator handles them exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from wmm.control.apf import APFController
from wmm.control.controller import Recorder
from wmm.control.repulsion import FIRAS
from wmm.control.vortex import vortex_force
from wmm.errors import InputError, shown
from wmm.files.tomlfile import check_positive, is_number
from wmm.model.robot import Robot, Terms
from wmm.world.obstacles import World
from wmm.world.proximity import ObstacleDistances, Proximity

METHODS = ("apf", "vortex", "plan")


@dataclass(frozen=True)
class Planner:
    """The ``[planner]`` section: which method; the repulsion and vortex gains ("apf",
    "vortex"); the global plan's settings ("plan", wmm.planning and wmm.control.tracking)."""

    method: str = "apf"
    eta: float = 1.0
    rho0: float = 0.5
    vortex: float = 1.0
    plan_time: float = 5.0
    """s: the bound of each OMPL search (a tree, each part of the stowed plan; its solve and
    its simplification, each)."""
    trees: int = 6
    """RRTConnect trees grown (a fixed number, so plans are reproducible: wmm.planning.roadmap)."""
    replan_after: float | None = None
    """s of held-back reference after which a planned run plans again from where the robot is
    (wmm.control.tracking); None: never."""
    margin: float = 0.1
    """m: the clearance the plan and the goal configuration keep from every obstacle."""
    turning_radius: float = 0.2
    """m: the Reeds–Shepp radius of the base's local paths."""
    speed_fraction: float = 0.8
    """The reference's share of the speed limits."""
    accel_fraction: float = 0.3
    """The reference's share of the accelerations the torque box allows."""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError(f"planner.method: unknown method {shown(self.method)}; use one of "
                             f"{list(METHODS)}")
        if not (is_number(self.vortex) and np.isfinite(self.vortex)):
            raise InputError(f"planner.vortex must be a finite number, got {shown(self.vortex)}")
        check_positive("planner", self, ("plan_time", "margin", "turning_radius",
                                         "speed_fraction", "accel_fraction"))
        if self.replan_after is not None:
            check_positive("planner", self, ("replan_after",))
        if not (isinstance(self.trees, int) and not isinstance(self.trees, bool)
                and self.trees >= 1):
            raise InputError(f"planner.trees must be a positive integer, got "
                             f"{shown(self.trees)}")
        for name in ("speed_fraction", "accel_fraction"):
            if getattr(self, name) > 1:
                raise InputError(f"planner.{name} must be at most 1, got {getattr(self, name)}")
        FIRAS(self.eta, self.rho0)  # validates eta and rho0


PLANNER_KEYS = {f.name for f in fields(Planner)}


def parse_planner(raw: dict[str, Any], origin: str) -> Planner:
    """Validate the ``[planner]`` table (keys checked by wmm.scenario.scenario)."""
    try:
        return Planner(**raw)
    except InputError as exc:
        raise InputError(f"{origin}: {exc}") from None


def check_world(robot: Robot, world: World, q0: np.ndarray, goal: np.ndarray,
                origin: str) -> None:
    """Start and goal outside every obstacle."""
    if not world.obstacles:
        return
    inside = world.obstacle_containing(goal[:3])
    if inside is not None:
        raise InputError(f"{origin}: goal.X {np.round(goal[:3], 6).tolist()} is inside "
                         f"obstacles[{inside}]")
    distances = ObstacleDistances(robot, world)
    rho = distances.distances(q0, 0.0)
    worst = int(np.argmin(rho))
    if rho[worst] <= 0:
        body, k = distances.pairs[worst]
        raise InputError(f"{origin}: the start is inside obstacles[{k}] (robot body "
                         f"'{distances.body_names[body]}', distance {rho[worst]:.3g} m)")


@dataclass
class ObstacleAPFController:
    """APF + FIRAS repulsion on the control bodies (+ vortex field): a simulate Controller."""

    apf: APFController
    distances: ObstacleDistances
    firas: FIRAS
    vortex_gain: float

    @classmethod
    def create(cls, robot: Robot, world: World, planner: Planner,
               apf: APFController) -> ObstacleAPFController:
        """Wrap an APF controller with the world's repulsion, as the planner asks."""
        gain = planner.vortex if planner.method == "vortex" else 0.0
        return cls(apf, ObstacleDistances(robot, world), FIRAS(planner.eta, planner.rho0), gain)

    def error(self, X: np.ndarray) -> np.ndarray:
        """e = X_d − X."""
        return self.apf.error(X)

    def proximities(self, terms: Terms) -> list[Proximity]:
        """The pairs within the influence distance ρ0, at the state's time."""
        return self.distances.proximities(terms.q, terms.t, within=self.firas.rho0)

    def obstacle_force(self, q: np.ndarray, t: float, size: int) -> np.ndarray:
        """u_rep + u_vortex at (q, t), (n−1,)."""
        near = self.distances.proximities(q, t, within=self.firas.rho0)
        force = self.firas.reduced_force(near, size)
        if self.vortex_gain:
            force += vortex_force(self.firas, self.vortex_gain, near, size)
        return force

    def obstacle_potential(self, q: np.ndarray, t: float) -> float:
        """Σ φ_rep at (q, t)."""
        return self.firas.total_potential(
            self.distances.proximities(q, t, within=self.firas.rho0))

    def reduced_force(self, terms: Terms) -> np.ndarray:
        """u = Sᵀ G + Jᵀ (K e − K_D Ẋ) + u_rep + u_vortex."""
        return self.apf.reduced_force(terms) + self.obstacle_force(terms.q, terms.t,
                                                                   len(terms.v))

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        """τ = (Sᵀ B)⁻¹ u."""
        return robot.reduced_input_inverse @ self.reduced_force(terms)

    def lyapunov(self, terms: Terms) -> float:
        """V = φ_art + Σ φ_rep + ½ vᵀ Sᵀ M S v."""
        return self.apf.lyapunov(terms) + self.obstacle_potential(terms.q, terms.t)

    def recorders(self) -> dict[str, Recorder]:
        """``clearance``: the minimum signed distance to any obstacle at the true sample time."""
        return {"clearance": lambda robot, terms, tau, t: self.distances.clearance(terms.q, t)}
