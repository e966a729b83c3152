"""Tracking a planned whole-body reference (wmm.planning), then settling on the task goal.

The reference gives q_ref(t), v_ref(t), v̇_ref(t) (wmm.planning.reference). The base is a
unicycle at the axle midpoint P (Ṗ = v1 e_f, φ̇ = v2, eq. 1–4); its pose error in the platform
frame, e = [e_x, e_y, e_φ] = R(φ)ᵀ(P_ref − P), φ_ref − φ, is steered by Kanayama's law with a
reversing-safe heading term:

    v1_c = v1_ref cos e_φ + k_x e_x
    v2_c = v2_ref + k_y v1_ref e_y + (k_φ |v1_ref| + k_φ0) sin e_φ

For the kinematic loop (v = v_c) the function W = ½(e_x² + e_y²) + (1 − cos e_φ)/k_y has
Ẇ = −k_x e_x² − (k_φ |v1_ref| + k_φ0) sin² e_φ / k_y ≤ 0 for either sign of v1_ref (Kanayama et
al. 1990 need v1_ref > 0; the |v1_ref| and k_φ0 terms keep W decreasing when the reference
reverses at a Reeds–Shepp cusp or turns in place), and e_y → 0 while v1_ref ≠ 0 (LaSalle). The
dynamic loop makes v follow v_c by computed torque on the exact reduced dynamics (wmm.dynamics):

    v̇_des = v̇_ref + K_v (v_c − v)    (base rows; joints: θ̈_ref + K_D(θ̇_ref − θ̇) + K_P(θ_ref − θ))
    τ = (Sᵀ B)⁻¹ (Sᵀ M S v̇_des + Sᵀ h)

which gives v̇ = v̇_des exactly (v − v_c decays like e^(−K_v t) up to the neglected v̇_c − v̇_ref),
and joint errors with ë + K_D ė + K_P e = 0. Once the reference has ended and the tracking error
is below ``settle_error``, the controller hands over to the paper's APF law toward X_d
(wmm.control.apf, eq. 19; its goal heading taken on the robot's 2π branch, on_heading_branch)
to remove what the base's nonholonomy leaves (e_y at rest): its Lyapunov function
V = ½ eᵀ K e + ½ vᵀ SᵀMS v decreases from then on (dV/dt = −Ẋᵀ K_D Ẋ).

Safety is not this law's job: the limit QP (wmm.control.limits) filters its torque with the
torque box, the speed barriers (eq. 4, joint rates), the joint ranges and the distance barriers
(wmm.control.distance_barrier), whose forward invariance (a CBF argument) keeps every clearance
above the margin whatever the tracking error. The reference itself clears the obstacles by the
planning margin and respects the speed limits (wmm.planning.reference).

Held-back reference. When the robot falls behind — the filter holds it at a barrier, or a
push — a reference that runs on would pull it across what held it. So the reference's clock
τ = t − lag stops while the robot is behind its reference by more than ``hold_error`` along the
reference's own motion — e_x (forward, in the platform frame), e_φ or a joint's e_θ, each signed
by the reference's velocity on that axis (a lateral error e_y does not stop it: Kanayama's
law removes e_y only while the reference moves on, so stopping for it could wait forever):
after every integrator step (``after_step``, between steps, so within a step τ̇ = 1 and the
torque is a function of the state and t) the step's length is added to ``lag``; the robot
catches up with a waiting reference, then it runs on. summary.json's ``plan.reference_lag_s``
says how long it waited.

Replanning. A robot held where its path cannot go on (a barrier it cannot pass, the tracking
law and the filter holding each other still) would wait forever. With a ``replanner`` and
``replan_after`` (``[planner] replan_after``), once the clock has been held that long since the
last plan the robot plans again from where it is (wmm.scenario.controller: the same planner,
goal configuration and timing, no waits for moving obstacles — the distance barriers keep the
clearance from them) and tracks the new reference from that instant: τ = t − start − lag with
start = the replanning time and lag = 0. ``plan.replans`` lists [time, found] for each.

The monitored function ``lyapunov`` is W + ½ ė_θᵀ ė_θ + ½ e_θᵀ K_P e_θ while tracking (the
tracking error's energy, not guaranteed monotone with the approximation above) and the APF's V
after the hand-over.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from wmm.control.apf import APFController
from wmm.control.controller import Recorder
from wmm.control.tracking_kernel import (
    REFERENCE_ERROR_JOINTS,
    reference_ahead,
    reference_errors_at,
    reference_torque,
    tracking_energy,
    write_tracking_torque,
)
from wmm.control.tracking_kernel import reference_error as compiled_reference_error
from wmm.model.robot import Robot, Terms
from wmm.planning.reference import Reference
from wmm.world.proximity import ObstacleDistances

STANDING_SPEED = 1e-6
"""m/s: |v1_ref| at or below which the reference's base counts as standing (turns, stops)."""


def on_heading_branch(law: APFController, heading: float) -> APFController:
    """The APF law with its goal heading φ_d moved by the multiple of 2π nearest ``heading``.

    The plan's headings are unwrapped along the path (a turn through ±π goes on past it), so
    the robot may end the reference at φ_d + 2πk; X_d − X would then hold a heading error of
    2πk, and the APF law would turn the robot round k times (on room_070 it turned back 1.9
    rad, then rested 0.6 m off). Both headings describe the same goal pose."""
    goal = law.goal.copy()
    goal[3] += 2 * math.pi * round((heading - goal[3]) / (2 * math.pi))
    return dataclasses.replace(law, goal=goal)


@dataclass(frozen=True)
class TrackingGains:
    """Kanayama gains (k_x 1/s, k_y 1/m², k_φ 1/m, k_φ0 1/s), the base velocity loop K_v (1/s)
    and the joints' PD (K_P 1/s², K_D 1/s)."""

    k_x: float = 1.0
    k_y: float = 4.0
    k_phi: float = 2.0
    k_phi0: float = 0.5
    K_v: float = 4.0
    K_P: float = 4.0
    K_D: float = 4.0

    @cached_property
    def array(self) -> np.ndarray:
        """The gains in field order, as wmm.control.tracking_kernel reads them (K_X, ..., K_D)."""
        return np.array(dataclasses.astuple(self), dtype=float)


@dataclass
class TrackingController:
    """Follow a planned reference, then the APF law to X_d: a simulate Controller."""

    robot: Robot
    reference: Reference
    final: APFController
    gains: TrackingGains = field(default_factory=TrackingGains)
    settle_error: float = 0.05
    """m (and rad): tracking error below which the APF takes over after the reference ends."""
    handed_over: float | None = None
    """The time of the hand-over to the APF law, once it happened."""
    distances: ObstacleDistances | None = None
    """The world's distances, for the ``clearance`` record (None: no obstacles)."""
    plan: dict[str, Any] = field(default_factory=dict)
    """What planning found, for summary.json (wmm.scenario.controller)."""
    hold_error: float = 0.1
    """m (and rad): tracking error above which the reference's clock stops."""
    lag: float = 0.0
    """s the reference's clock has been held back since ``start`` (module docstring)."""
    replanner: Callable[[np.ndarray], Reference | None] | None = None
    """A new reference from a configuration (None: none found), for replanning."""
    replan_after: float = math.inf
    """s of held clock since the last plan after which the robot replans from where it is."""
    start: float = 0.0
    """s: when the current reference started (0, or the last replanning)."""
    held: float = 0.0
    """s the clock was held under the references before the current one."""
    replans: list[list[float | bool]] = field(default_factory=list)
    """[time, found] of every replanning."""
    _last_step: float = 0.0
    _last_errors: tuple[Any, ...] | None = field(default=None, repr=False, compare=False)

    def error(self, X: np.ndarray) -> np.ndarray:
        return self.final.error(X)

    def _errors(self, terms: Terms) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Base error [e_x, e_y, e_φ], joint error e_θ, and the reference (v_ref, v̇_ref)."""
        return self._errors_once(terms.q, terms.t)

    def _errors_once(self, q: np.ndarray, t: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``_errors_at``, computed once per (reference, clock, q): a step's end state is asked
        for by ``after_step``, then by the records' torque and the records, and again by the
        next step's first stage (the returned arrays are read only)."""
        clock, state = self._clock(t), q.tobytes()
        errors = self._known_errors(clock, state)
        if errors is None:
            errors = self._errors_at(q, t)
            self._last_errors = (self.reference, clock, state, errors)
        return errors

    def _known_errors(self, clock: float, state: bytes
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The cached errors if they are those of the current reference at ``clock`` and the q
        whose bytes are ``state``, else None."""
        cached = self._last_errors
        if cached is None or cached[0] is not self.reference or cached[1] != clock or \
                cached[2] != state:
            return None
        return cached[3]

    def _errors_at(self, q: np.ndarray, t: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``reference.at(clock)``'s v_ref, v̇_ref and the errors of q from its q_ref, in one
        compiled call, the segment point's search included
        (wmm.control.tracking_kernel.reference_errors_at)."""
        reference, errors = self.reference, self._new_errors()
        reference_errors_at(reference.timing, self._clock(t), 2.0, reference.q, reference.steps,
                            q, self._offset, self._arm, *errors)
        return errors

    def _new_errors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Arrays for the base error, e_θ, v_ref and v̇_ref ([v1, v2, θ̇]) to be filled."""
        joints = len(self._arm)
        return np.empty(3), np.empty(joints), np.empty(2 + joints), np.empty(2 + joints)

    @cached_property
    def _torque_errors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``torque``'s arrays for the errors it computes, filled anew at every state it caches
        them for: the cached errors are read at once (by the torque, the records, ``after_step``
        and ``lyapunov``), never kept over a later evaluation."""
        return self._new_errors()

    @cached_property
    def _arm(self) -> np.ndarray:
        """The arm joints' positions in q."""
        return np.array(self.robot.arm_indices, dtype=np.int64)

    @cached_property
    def _offset(self) -> np.ndarray:
        """The axle midpoint P's offset o from the platform's origin (platform frame)."""
        return np.array(self.robot.axle.offset, dtype=float)

    def after_step(self, robot: Robot, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Hold the reference's clock back by this step while the error exceeds hold_error."""
        step, self._last_step = t - self._last_step, t
        if self.handed_over is not None or self._clock(t) >= self.reference.duration:
            return
        if self._behind(*self._errors_once(q, t)[:3]) > self.hold_error:
            self.lag += step
            if self.replanner is not None and self.lag >= self.replan_after:
                self._replan(t, q)

    def _behind(self, base: np.ndarray, joints: np.ndarray, v_ref: np.ndarray) -> float:
        """How far the reference is ahead along its own motion: the largest of e_x, e_φ and
        e_θ signed by the reference's velocity on that axis (|e_x| where its base stands: a
        turn in place, or a stop, reaches its point first)."""
        return float(reference_ahead(base, joints, v_ref, STANDING_SPEED))

    def _clock(self, t: float) -> float:
        """τ: the current reference's time at simulation time t."""
        return t - self.start - self.lag

    def _replan(self, t: float, q: np.ndarray) -> None:
        """Plan again from q (module docstring); with no path, the robot goes on waiting and
        does not replan again."""
        assert self.replanner is not None
        reference = self.replanner(np.array(q, dtype=float))
        self.replans.append([t, reference is not None])
        if reference is None:
            self.replan_after = math.inf
            return
        self.reference, self.held = reference, self.held + self.lag
        self.start, self.lag = t, 0.0

    def _tracking(self, terms: Terms) -> bool:
        if self.handed_over is not None and terms.t >= self.handed_over:
            return False
        if self._clock(terms.t) < self.reference.duration:
            return True
        base, joints, _, _ = self._errors(terms)
        if max(np.abs(base).max(), np.abs(joints).max()) < self.settle_error:
            self.handed_over = terms.t
            self.final = on_heading_branch(self.final, float(terms.X[3]))
            return False
        return True

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        """The APF law's after the hand-over; while tracking, the law at ``_errors``' errors
        (wmm.control.tracking_kernel.write_tracking_torque, into a new τ): where they are not
        cached yet, computed with the torque in one compiled call (reference_torque, into
        ``_torque_errors``) and cached as ``_errors_once`` does."""
        if not self._tracking(terms):
            return self.final.torque(robot, terms)
        q, v, clock = terms.q, terms.v, self._clock(terms.t)
        state, inverse = q.tobytes(), robot.reduced_input_inverse
        tau = np.empty(len(inverse))
        law = (self.gains.array, terms.reduced_mass, terms.reduced_bias, inverse, tau)
        errors = self._known_errors(clock, state)
        if errors is not None:
            base, e_theta, v_ref, a_ref = errors
            write_tracking_torque(base, e_theta, v, v_ref, a_ref, *law)
            return tau
        reference, errors = self.reference, self._torque_errors
        reference_torque(reference.timing, clock, 2.0, reference.q, reference.steps, q,
                         self._offset, self._arm, v, *law, *errors)
        self._last_errors = (reference, clock, state, errors)
        return tau

    def lyapunov(self, terms: Terms) -> float:
        if not self._tracking(terms):
            return self.final.lyapunov(terms)
        base, e_theta, v_ref, _ = self._errors(terms)
        e_x, e_y, e_phi = base.tolist()  # Python floats: ** 2 is libm's pow, as numpy's
        W = 0.5 * (e_x ** 2 + e_y ** 2) + (1 - math.cos(e_phi)) / self.gains.k_y
        return float(tracking_energy(W, e_theta, terms.v, v_ref, self.gains.array))


    def recorders(self) -> dict[str, Recorder]:
        """``clearance`` (with obstacles) and ``reference_error``: |P_ref − P| + |θ_ref − θ|
        (compiled up to REFERENCE_ERROR_JOINTS joints, numpy's numbers)."""
        compiled = len(self._arm) <= REFERENCE_ERROR_JOINTS

        def reference_error(robot: Robot, terms: Terms, tau: np.ndarray, t: float) -> float:
            base, joints, _, _ = self._errors(terms)
            if compiled:
                return compiled_reference_error(base, joints)
            return float(np.hypot(base[0], base[1]) + np.abs(joints).sum())

        records: dict[str, Recorder] = {"reference_error": reference_error}
        if self.distances is not None:
            distances = self.distances
            records["clearance"] = lambda robot, terms, tau, t: distances.clearance(terms.q, t)
        return records

    def report(self, robot: Robot, arrays: Mapping[str, np.ndarray],
               extremes: Mapping[str, np.ndarray]) -> dict[str, Any]:
        """The ``plan`` entry of summary.json (the reference error's maximum over every step)."""
        return {"plan": {**self.plan, "reference_duration_s": self.reference.duration,
                         "reference_lag_s": self.held + self.lag, "replans": self.replans,
                         "handed_over_s": self.handed_over,
                         "max_reference_error": float(extremes["reference_error"].max())}}
