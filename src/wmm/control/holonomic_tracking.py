"""Tracking a planned reference on a holonomic (omnidirectional) base: computed-torque PD in q.

On an omnidirectional base (m = 0, wmm.model.omni_base) q = [x, y, φ, θ] has no constraint and
q̇ = S v with S = R̃(φ) ⊕ I square and orthogonal, so every coordinate of q, the base's included,
can follow its reference by the joints' law of wmm.control.tracking. With e = q_ref − q (its
heading entry wrapped to [−π, π)), ė = q̇_ref − q̇, and q̇_ref, q̈_ref the exact time derivatives
of the timed reference on its segment (wmm.planning.reference.Reference.configuration_rates):

    q̈_des = q̈_ref + K_D ė + K_P e
    v̇_des = Sᵀ (q̈_des − Ṡ v)                  (q̈ = S v̇ + Ṡ v and S⁻¹ = Sᵀ)
    τ = (Sᵀ B)⁺ (Sᵀ M S v̇_des + Sᵀ h)

gives q̈ = q̈_des exactly (the reduced dynamics SᵀMS v̇ + Sᵀh = SᵀB τ, and Sᵀ B (Sᵀ B)⁺ = I,
wmm.model.omni_robot): every coordinate's error obeys ë + K_D ė + K_P e = 0 inside a segment,
and W = ½ ėᵀė + ½ K_P eᵀe has dW/dt = ėᵀ(−K_D ė − K_P e) + K_P eᵀė = −K_D |ė|² ≤ 0 there (the
monitored ``lyapunov``; at a knot the reference's velocity turns with the path, a jump of ė that
the timing's bending bound keeps small). In the platform frame this is the body-twist law
v̇_xy = R(φ)ᵀ (p̈_ref + K_D ė_p + K_P e_p) − ω J v_xy (J the quarter turn, p = (x, y)),
ω̇ = φ̈_ref + K_D ė_φ + K_P e_φ. No Kanayama term: nothing is nonholonomic, a lateral error is
removed like any other, also at rest.

The rest — the held-back clock (the platform-frame errors [e_x, e_y, e_φ] and e_θ, each signed
by the reference's velocity on that axis [v_x, v_y, ω, θ̇]), replanning, the hand-over to the
APF law, the records and the report — is wmm.control.tracking's, and the limit QP
(wmm.control.limits) filters this law's torque as it filters the differential tracker's.
"""

from __future__ import annotations

import math

import numpy as np

from wmm.control.tracking import TrackingController
from wmm.model.robot import Robot, Terms
from wmm.planning.base_motion import wrap_angle


class HolonomicTrackingController(TrackingController):
    """Follow a planned reference with an omnidirectional base, then the APF law to X_d."""

    def _errors_at(self, q: np.ndarray, t: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """[e_x, e_y, e_φ] in the platform frame, e_θ, and the reference's (v_ref, v̇_ref)."""
        q_ref, v_ref, a_ref = self.reference.at(self._clock(t))
        c, s = math.cos(q[2]), math.sin(q[2])
        dx, dy = q_ref[0] - q[0], q_ref[1] - q[1]
        base = np.array([c * dx + s * dy, -s * dx + c * dy, wrap_angle(q_ref[2] - q[2])])
        return base, (q_ref - q)[self._arm], v_ref, a_ref

    def _behind(self, base: np.ndarray, joints: np.ndarray, v_ref: np.ndarray) -> float:
        """The largest error signed by the reference's velocity on its axis (> 0: ahead)."""
        return float((np.r_[base, joints] * np.sign(v_ref)).max())

    def _pd_errors(self, terms: Terms) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(e, ė, q̈_ref) in the coordinates q (module docstring)."""
        clock = self._clock(terms.t)
        q_ref = self.reference.at(clock)[0]
        qdot_ref, qddot_ref = self.reference.configuration_rates(clock)
        e = q_ref - terms.q
        e[2] = wrap_angle(float(e[2]))
        return e, qdot_ref - terms.qdot, qddot_ref

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        if not self._tracking(terms):
            return self.final.torque(robot, terms)
        g = self.gains
        e, edot, qddot_ref = self._pd_errors(terms)
        qddot = qddot_ref + g.K_D * edot + g.K_P * e
        vdot = terms.S.T @ (qddot - terms.drift)
        return robot.reduced_input_inverse @ (terms.reduced_mass @ vdot + terms.reduced_bias)

    def lyapunov(self, terms: Terms) -> float:
        if not self._tracking(terms):
            return self.final.lyapunov(terms)
        e, edot, _ = self._pd_errors(terms)
        return float(0.5 * edot @ edot + 0.5 * self.gains.K_P * e @ e)
