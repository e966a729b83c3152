"""A readable loop's recorded row on an axle, its standard records but V and detJ in one call.

On the readable loop (wmm.simulation.simulate) every row of the records starts with X, τ, V,
detJ, residual, wheel_speed and λ. For a robot on an axle (a differential drive, or a skid steer
as one: wmm.model.base.AxleGeometry) all but V and det J follow from the Terms, τ and the
robot's A(q), B(q) (Robot.constraint_and_input), and ``axle_row`` writes them into the row in
one compiled call:

* X and τ as given;
* the residual max |A q̇| (multiplier_kernel.residual_value: simulate.constraint_residual's);
* the wheel speeds (v1 ± b v2) / r, the IEEE double operations of Robot.wheel_speeds' Python
  floats in the same order (no fused multiply-add: numba's default);
* λ = (A Aᵀ)⁻¹ A (B τ − M S v̇ − h) (multiplier_kernel.multiplier_values: kkt.multiplier's).

So the numbers are those of the records made one by one (tests/test_simulate_rows.py, bit for
bit).
"""

from __future__ import annotations

from numba import njit

from wmm.dynamics.multiplier_kernel import multiplier_values, residual_value


@njit(cache=True)
def axle_row(row, tau_end, with_lam, X, tau, A, B, qdot, v, radius, half_track, dposv, S, M, h,
             reduced_mass, reduced_bias, reduced_input):
    """Into ``row``: X, then τ up to ``tau_end``; after the two places of V and det J the
    residual, the right and left wheel speeds and (``with_lam``) λ. Returns dposv's info
    (≠ 0: Sᵀ M S or A Aᵀ not positive definite, λ not written; 0 without λ)."""
    x_end = len(X)
    row[:x_end] = X
    row[x_end:tau_end] = tau
    row[tau_end + 2] = residual_value(A, qdot)
    v1, v2 = v[0], v[1]
    row[tau_end + 3] = (v1 + half_track * v2) / radius
    row[tau_end + 4] = (v1 - half_track * v2) / radius
    if not with_lam:
        return 0
    lam, info = multiplier_values(dposv, A, B, tau, S, M, h, reduced_mass, reduced_bias,
                                  reduced_input)
    if info == 0:
        row[tau_end + 5:tau_end + 5 + len(lam)] = lam
    return info
