"""Ground contact: the ground wrench, the normal loads, the tyre forces and the tip-over margins.

The robot touches the floor at its support (wmm.model.support: the tyres — the two driven
wheels of a differential drive, the four wheels of a skid-steer or omnidirectional base — and
the passive supports, fixed points of the platform frame on the floor z = z_f). Everything the
ground does to the robot follows from the whole-body motion, whatever the model's joints and
base kind:

Ground wrench. Pinocchio's centroidal momentum h_G = A_G(q) q̇ (linear and angular momentum at
the centre of mass c, world axes) changes only through the external forces, the ground's and
gravity's (gravity has no moment about c)::

    F = ḣ_lin − m g,      n_c = ḣ_ang,      ḣ_G = A_G q̈ + Ȧ_G q̇,  q̈ = S v̇ + Ṡ v

(computeCentroidalMapTimeVariation gives A_G, Ȧ_G). Its moment about ō = (x, y, z_f), the floor
point below C, is n_ō = n_c + (c − ō) × F. Both are affine in v̇ at a state, hence in τ
(v̇ = P τ + v̇₀, wmm.dynamics.reduced): ``contact_map`` returns that map, which the outputs
evaluate and the limit QP's contact rows (wmm.control.friction_barrier, zmp_barrier) constrain.

ZMP. The zero-moment point (centre of pressure) is the floor point about which the ground's
moment has no horizontal part: p_zmp = ō + (−n_ō,y, n_ō,x) / F_z, in the platform frame
Rᵀ(φ)(−n_ō,y, n_ō,x) / F_z. The tip margin is its signed distance to the support polygon's
nearest edge (positive inside, wmm.model.support); a negative margin means the ground cannot
produce the wrench with pushing contacts: the robot tips over an edge.

Normal loads N_c (N, the ground pushing contact c up) from F_z and the horizontal moments: exact
for three contacts, equal one-sided springs for more (wmm.model.support.Support.loads).

Tyre forces. The passive supports are taken frictionless horizontally (free casters), so the
horizontal ground force F_xy is the tyres' alone. Tyre i (at x_i, y_i in the platform frame)
carries f_i along the heading e_f and g_i along e_l (N, the ground pushing it):

- Forward, massless wheels: the wheel's own moment balance, f_i = τ_i / r with τ_i the torque
  on that wheel, ``drive`` D τ_wheels. A skid steer's side torque drives both wheels of the side,
  τ_side / 2 each (the model's equal split, wmm.model.skid_steer: the two wheels of a side turn
  together without slipping forward, so the split between them is statically indeterminate;
  equal is what the model's B assumes, and keeps it linear in τ; the side's yaw moment
  −y_side τ_side / r does not depend on it, both wheels being at the side's y). Wheels as
  joints: −λ_w, from the wheel joint's row of eq. (9), λ_w = (σ_w (M q̈ + C q̇ + G)_ψw − τ_w) / r
  (wmm.dynamics.kkt). The wheel torques follow from v̇, (SᵀB)⁺ (SᵀMS v̇ + Sᵀh), but for an
  omnidirectional base's spin mode Π τ (wmm.dynamics.reduced.spin_projector), which moves
  nothing and is not seen in v̇: f = D ((SᵀB)⁺ (SᵀMS v̇ + Sᵀh) + Π τ) / r.
- Mecanum wheels (roller angle β_i, wmm.model.omni_base): a roller turns freely about its axis,
  so the ground can push wheel i only along the roller axis d_i = (cos β_i, sin β_i), with some
  F_i. Its generalized force on v_base, F_i (cos β_i, sin β_i, x_i sin β_i − y_i cos β_i),
  must be the wheel torque's H_iᵀ τ_i = τ_i (1, tan β_i, x_i tan β_i − y_i) / r (virtual work),
  so F_i = τ_i / (r cos β_i): f_i = τ_i / r, g_i = f_i tan β_i. Determined, no split rule.
- Lateral, the other tyres: Σ g_i = e_l · F_xy and the ground's moment about the vertical
  through C, n_ō,z = Σ (x_i g_i − y_i f_i): two equations for the tyres' lateral forces,
  statically indeterminate beyond two tyres. Reported split: g_i = N_i (a + b x_i), the share
  of its load each tyre uses sideways varying linearly along the platform ((a, b) from the two
  equations; for loads ≥ 0 the split minimizing Σ g_i² / N_i). Tyres on one axle (a
  differential drive's two wheels, on which the constraint force acts at the axle) use the sum
  alone, g_i ∝ N_i: each tyre uses the same share of its load. Where the loads cannot carry it
  (Σ N ≤ 0; the loaded tyres on one axle while the moment needs two), the split weights every
  tyre equally instead (the unloaded tyres then report no grip). A skid steer's lateral forces
  are then its ICR constraint force λ spread over the four wheels: Σ g_i = −λ and
  Σ x_i g_i = −x_ICR λ (the constraint acts on the ICR line, wmm.model.skid_steer).

Friction use of tyre i: ‖(f_i, g_i)‖ / (μ N_i) (> 1: the tyre slips; N_i ≤ 0: no grip at all,
reported as inf).

Force-angle stability (Papadopoulos & Rey, 1996). For each edge of the support polygon, the
tip-over axis â_i (counter-clockwise from above) through corner p_i, l_i = (1 − â_i â_iᵀ)(p_i − c)
the normal from c to the axis, f_r = −F and n_r = −n_c the net force and moment on the robot
other than the ground's (gravity and inertia), f_i = (1 − â_i â_iᵀ) f_r, n_i = â_i â_iᵀ n_r, the
equivalent force f*_i = f_i + l̂_i × n_i / ‖l_i‖ and θ_i = σ_i arccos(f̂*_i · l̂_i), σ_i = +1 when
f*_i passes inside the axis ((l_i × f*_i) · â_i > 0). ``force_angle`` is min_i θ_i (rad); at rest
θ_i = atan(d_i / h), d_i the horizontal distance of c to edge i, h its height above the floor.
Their measure β = θ_min ‖f_r‖ scales it by the load.

Two routes to the ground wrench. ``contact_map`` needs the wrench as an affine map of v̇ (for the
QP's rows), so it takes Pinocchio's centroidal map A_G, Ȧ_G (computeCentroidalMapTimeVariation).
``contact_history`` needs it at one v̇ per sample, so it takes ḣ_G itself, one forward pass at
q̈ (computeCentroidalMomentumTimeVariation): the same wrench at a fraction of the cost, and each
route checks the other in the tests. Each runs on a Data of its own, never ``robot.data``: in
Pinocchio 4.1, computeCentroidalMapTimeVariation returns a wrong Ȧ_G q̇ (off by 60 N in our
tests) on a Data where the centre of mass's velocity was computed before (data.vcom[0] ≠ 0:
centerOfMass with q̇ — the CoM barrier does it —, computeAllTerms, computeCentroidalMomentum*),
so contact_map keeps ``robot.centroidal_data`` for it alone.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wmm.dynamics.reduced import (
    configuration_acceleration,
    reduced_acceleration,
    solve_spd,
    spin_projector,
)
from wmm.errors import InputError
from wmm.model.robot import Robot, Terms
from wmm.model.support import AXLE_TOLERANCE, Support

DEFAULT_FRICTION = 0.6
"""μ when the scenario gives none: rubber tyres on a dry indoor floor (about 0.5–0.8)."""


def robot_support(robot: Robot) -> Support:
    """The robot's support, or an InputError saying how to give one."""
    if robot.support is None:
        raise InputError(f"robot {robot.name!r} has no support polygon: give its passive "
                         "supports in the description ([base] casters = [[x, y], ...])")
    return robot.support


def static_margin(robot: Robot, q: np.ndarray) -> float:
    """The static tip margin at q (m): the signed distance of the centre of mass's ground
    projection to the support polygon's nearest edge, positive inside — the tip margin of the
    robot at rest in that posture (the ZMP of a robot at rest is below its centre of mass)."""
    support = robot_support(robot)
    c = pin.centerOfMass(robot.model, robot.data, q)[:2] - q[:2]
    cos, sin = math.cos(q[2]), math.sin(q[2])
    return support.margin(np.array([cos * c[0] + sin * c[1], -sin * c[0] + cos * c[1]]))


MARGIN_ROUNDING = 1e-12
"""The band around the bound, relative to 1 + s (standing_test), in which ``standing_test``
defers to static_margin: 500 times the two evaluations' largest rounding difference, 2⁻⁵⁰ s."""


def standing_test(robot: Robot, bound: float) -> Callable[[np.ndarray], bool]:
    """The predicate q ↦ static_margin(robot, q) ≥ bound, the same boolean at every q, at a
    fraction of its cost (no arrays but Pinocchio's centre of mass, on a Data of its own).

    It computes the platform-frame point p = Rᵀ(φ)(c_xy − q_xy) with the same floating-point
    operations as static_margin, then m̃ = min_e (u_e,x p_x + u_e,y p_y − c_e) in Python floats,
    where static_margin takes ``normals @ p`` (BLAS: its products may be fused or summed in
    another order). Each evaluation of an edge's term is within 3·2⁻⁵³(|u_x p_x| + |u_y p_y| +
    |c_e|) ≤ 2⁻⁵¹ s of the exact value, s = |p_x| + |p_y| + max_e |c_e| (|u_e| = 1), so the
    two margins differ by less than 2⁻⁵⁰ s, and the min of terms by no more than the worst term.
    Where |m̃ − bound| > MARGIN_ROUNDING (1 + s) both margins are on the same side of the bound;
    within that band (no state of the classic worlds' plans came there) static_margin decides."""
    normals, offsets = robot_support(robot).edges
    edges = tuple(zip(normals[:, 0].tolist(), normals[:, 1].tolist(), offsets.tolist(),
                      strict=True))
    scale = 1.0 + float(np.abs(offsets).max())
    model, data, center_of_mass = robot.model, robot.model.createData(), pin.centerOfMass

    def stands(q: np.ndarray) -> bool:
        cx, cy, _ = center_of_mass(model, data, q).tolist()
        x, y, phi = q.tolist()[:3]
        dx, dy = cx - x, cy - y
        cos, sin = math.cos(phi), math.sin(phi)
        px, py = cos * dx + sin * dy, -sin * dx + cos * dy
        margin = math.inf
        for ux, uy, c in edges:
            term = ux * px + uy * py - c
            if term < margin:
                margin = term
        if abs(margin - bound) > MARGIN_ROUNDING * (scale + abs(px) + abs(py)):
            return margin >= bound
        return static_margin(robot, q) >= bound

    return stands


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@dataclass(frozen=True)
class ContactMap:
    """At one state, affine maps of v̇: the ground wrench [F; n_ō] = wrench @ [v̇, 1] (6 rows)
    and the tyres' forward forces f = traction @ [v̇, 1] + spin @ τ (one row per tyre; ``spin``
    is zero but on an omnidirectional base, whose wheel spin mode v̇ does not see); N =
    loads @ [v̇, 1] (one row per contact, the two-sided rule Support.load_map: linear, for the
    QP's rows); the platform frame's heading R(φ) and the points c, ō."""

    wrench: np.ndarray
    traction: np.ndarray
    spin: np.ndarray
    loads: np.ndarray
    rotation: np.ndarray
    com: np.ndarray
    origin: np.ndarray


def contact_map(robot: Robot, terms: Terms) -> ContactMap:
    """The affine maps of v̇ at ``terms`` (module docstring), from Pinocchio's centroidal map."""
    support = robot_support(robot)
    model, data = robot.model, robot.centroidal_data  # its own Data: the module docstring
    q, v, S = terms.q, terms.v, terms.S
    n = robot.n_reduced
    pin.computeCentroidalMapTimeVariation(model, data, q, terms.qdot)
    drift = robot.null_space_rate(q, v)
    momentum = np.empty((6, n + 1))  # ḣ_G = Ag S v̇ + (Ag Ṡ v + dAg q̇)
    momentum[:, :n] = data.Ag @ S
    momentum[:, n] = data.Ag @ drift + data.dAg @ terms.qdot
    mass, com = pin.computeTotalMass(model), data.com[0].copy()
    origin = np.array([q[0], q[1], support.floor])
    wrench = momentum.copy()
    wrench[:3, n] -= mass * model.gravity.linear
    wrench[3:] += _skew(com - origin) @ wrench[:3]
    c, s = math.cos(q[2]), math.sin(q[2])
    rotation = np.array([[c, -s], [s, c]])
    # w = [F_z, Rᵀ(−n_ō,y, n_ō,x)] → N = L w
    moments = rotation.T @ np.vstack((-wrench[4], wrench[3]))
    loads = support.load_map @ np.vstack((wrench[2], moments))
    traction, spin = _traction(robot, terms)
    return ContactMap(wrench, traction, spin, loads, rotation, com, origin)


def drive(robot: Robot) -> np.ndarray:
    """D (tyres × wheel torques): the share of wheel torque j on tyre i — 1 on its own wheel,
    1/2 on each wheel of a skid-steer side (module docstring); tyres in the support's order."""
    sides = robot.base.input_wheel_links
    out = np.zeros((sum(map(len, sides)), len(sides)))
    row = 0
    for column, links in enumerate(sides):
        out[row:row + len(links), column] = 1.0 / len(links)
        row += len(links)
    return out


_TYRE_MAPS: weakref.WeakKeyDictionary[Robot, tuple[np.ndarray, np.ndarray]] = (
    weakref.WeakKeyDictionary())


def _tyre_maps(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """D and the forward forces per unit of τ's spin part, D Π / r (zero without a spin mode):
    constant, computed once per robot."""
    maps = _TYRE_MAPS.get(robot)
    if maps is None:
        shares = drive(robot)
        projector = spin_projector(robot)
        spin = (np.zeros((len(shares), robot.n_inputs)) if projector is None
                else shares @ projector[:shares.shape[1]] / robot.axle.wheel_radius)
        for array in (shares, spin):
            array.flags.writeable = False
        maps = _TYRE_MAPS[robot] = (shares, spin)
    return maps


def _traction(robot: Robot, terms: Terms) -> tuple[np.ndarray, np.ndarray]:
    """The tyres' forward forces (N) as an affine map of v̇ and the map of τ's spin part:
    D τ / r, or −λ_w for wheels as joints (module docstring)."""
    forward, spin = _tractions(robot, terms.M[None], terms.S[None], terms.h[None],
                               terms.reduced_mass[None])
    return forward[0], spin


def _tractions(robot: Robot, M: np.ndarray, S: np.ndarray, h: np.ndarray,
               reduced_mass: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``_traction`` at N states at once (arrays with a leading state axis: the maps N ×
    tyres × (n + 1); each state's products are its own matmul, as for one state)."""
    n, r = robot.n_reduced, robot.axle.wheel_radius
    shares, spin = _tyre_maps(robot)
    wheels = shares.shape[1]
    # τ = (SᵀB)⁺ (SᵀMS v̇ + Sᵀh), the spin-free torques
    torque = robot.reduced_input_inverse[:wheels] @ np.concatenate(
        (reduced_mass, np.transpose(S, (0, 2, 1)) @ h[..., None]), axis=2)
    if not robot.wheel_indices:
        return shares @ torque / r, spin
    out = np.empty((len(M), 2, n + 1))
    for w, (index, sign) in enumerate(zip(robot.wheel_indices, robot.wheel_signs, strict=True)):
        joint_row = np.concatenate((M[:, index, None] @ S, h[:, index, None, None]), axis=2)
        out[:, w] = (torque[:, w] - sign * joint_row[:, 0]) / r
    return out, spin


@dataclass(frozen=True)
class ContactState:
    """The ground contact at one state under one input (SI units, world axes)."""

    force: np.ndarray
    """F (3): the ground's total force."""
    moment: np.ndarray
    """n_ō (3): its moment about ō, the floor point below C."""
    zmp: np.ndarray
    """The zero-moment point (x, y, world); nan when F_z ≤ 0."""
    normal_load: np.ndarray
    """N per contact (the tyres — right, left wheel of a differential drive — then the passive
    supports)."""
    wheel_force: np.ndarray
    """tyres × 2: forward f_i and lateral g_i (N, platform frame)."""
    friction_use: np.ndarray
    """‖f_t‖ / (μ N) per tyre (inf when N_i ≤ 0)."""
    tip_margin: float
    """Signed distance (m) of the ZMP to the support polygon's edge; −inf when F_z ≤ 0."""
    force_angle: float
    """min_i θ_i (rad), Papadopoulos & Rey's force angle; negative: tipping."""


def contact_state(robot: Robot, terms: Terms, vdot: np.ndarray, mu: float,
                  tau: np.ndarray | None = None) -> ContactState:
    """The contact quantities at ``terms`` with the reduced acceleration ``vdot``; ``tau``, the
    torque behind it, matters only where v̇ does not fix it (an omnidirectional base's wheel
    spin mode; None: no spin)."""
    wrench, traction, com = _ground_wrench(robot, terms, vdot, tau)
    states = _evaluate(robot_support(robot), terms.q[None], wrench[None], traction[None],
                       com[None], mu)
    return ContactState(**{name: value[0] for name, value in states.items()})


def _ground_wrench(robot: Robot, terms: Terms, vdot: np.ndarray, tau: np.ndarray | None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """[F; n_ō], the tyres' forward forces and the centre of mass at ``vdot`` (and ``tau``'s
    spin part)."""
    cmap = contact_map(robot, terms)
    x = np.append(vdot, 1.0)
    traction = cmap.traction @ x if tau is None else cmap.traction @ x + cmap.spin @ tau
    return cmap.wrench @ x, traction, cmap.com


def _evaluate(support: Support, q: np.ndarray, wrench: np.ndarray, traction: np.ndarray,
              com: np.ndarray, mu: float) -> dict[str, np.ndarray]:
    """The ContactState fields for N samples at once (arrays with a leading sample axis)."""
    force, moment = wrench[:, :3], wrench[:, 3:]
    c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
    # Rᵀ(−n_y, n_x): the load equations' moments in the platform frame
    mx, my = -moment[:, 1], moment[:, 0]
    local_moment = np.column_stack((c * mx + s * my, -s * mx + c * my))
    loads = support.loads(np.column_stack((force[:, 2], local_moment)))
    wheel_loads = loads[:, :support.tyres]
    if support.roller_angles is not None:  # mecanum: along the roller axis
        lateral = traction * np.tan(np.asarray(support.roller_angles))
    else:
        x, y = support.points[:support.tyres].T
        lateral = lateral_split(x, wheel_loads, -s * force[:, 0] + c * force[:, 1],
                                moment[:, 2] + traction @ y)
    wheel_force = np.stack((traction, lateral), axis=2)
    grip = np.sqrt((wheel_force ** 2).sum(axis=2))
    loaded = wheel_loads > 0
    friction = np.full(wheel_loads.shape, np.inf)
    friction[loaded] = grip[loaded] / (mu * wheel_loads[loaded])
    pushing = force[:, 2] > 0
    local = np.full((len(q), 2), np.nan)
    local[pushing] = local_moment[pushing] / force[pushing, 2:3]
    zmp = q[:, :2] + np.column_stack((c * local[:, 0] - s * local[:, 1],
                                      s * local[:, 0] + c * local[:, 1]))
    normals, offsets = support.edges
    margin = np.where(pushing, (local @ normals.T - offsets).min(axis=1), -math.inf)
    origin = np.column_stack((q[:, :2], np.full(len(q), support.floor)))
    moment_com = moment - np.cross(com - origin, force)
    angle = force_angle(support.world_polygon(q), com, force, moment_com)
    return {"force": force, "moment": moment, "zmp": zmp, "normal_load": loads,
            "wheel_force": wheel_force, "friction_use": friction, "tip_margin": margin,
            "force_angle": angle}


def _ground_wrenches(robot: Robot, q: np.ndarray, momentum_rate: np.ndarray, com: np.ndarray
                     ) -> np.ndarray:
    """[F; n_ō] per sample from ḣ_G and c: F = ḣ_lin − m g, n_ō = ḣ_ang + (c − ō) × F."""
    model = robot.model
    force = momentum_rate[:, :3] - pin.computeTotalMass(model) * model.gravity.linear
    wrench = np.empty((len(q), 6))
    wrench[:, :3] = force
    x, y = com[:, 0] - q[:, 0], com[:, 1] - q[:, 1]  # c − ō, np.cross's products
    z = com[:, 2] - robot_support(robot).floor
    fx, fy, fz = force.T
    wrench[:, 3] = y * fz - z * fy
    wrench[:, 4] = z * fx - x * fz
    wrench[:, 5] = x * fy - y * fx
    wrench[:, 3:] += momentum_rate[:, 3:]
    return wrench


def tipping_test(robot: Robot) -> Callable[[Terms, np.ndarray], float]:
    """The tip margin (m) at one state under τ, (terms, τ) ↦ margin: contact_history's, from the
    state's own Terms (v̇ by reduced_acceleration, ḣ_G by one Pinocchio call on a Data of its
    own), the arithmetic after it compiled (wmm.dynamics.tip_margin_kernel) — the same formulas
    (F = ḣ_lin − m g, the horizontal n_ō, the ZMP in the platform frame, the least edge
    distance), equal to it to rounding: a run's stop at a tip-over
    (SimulationOptions.stop_on_tip), at every sample."""
    from wmm.dynamics.tip_margin_kernel import tip_margin

    support, model, data = robot_support(robot), robot.model, robot.model.createData()
    normals, offsets = support.edges
    edges = np.ascontiguousarray(np.column_stack((normals[:, :2], offsets)), dtype=float)
    weight = np.ascontiguousarray(pin.computeTotalMass(model) * model.gravity.linear, dtype=float)
    variation, floor = pin.computeCentroidalMomentumTimeVariation, float(support.floor)

    def margin(terms: Terms, tau: np.ndarray) -> float:
        qddot = configuration_acceleration(robot, terms, reduced_acceleration(robot, terms, tau))
        rate = variation(model, data, terms.q, terms.qdot, qddot).vector
        return float(tip_margin(rate, data.com[0], terms.q, weight, floor, edges))

    return margin


def lateral_split(x: np.ndarray, loads: np.ndarray, total: np.ndarray, moment: np.ndarray
                  ) -> np.ndarray:
    """The tyres' lateral forces g (N × tyres) with Σ g_i = ``total`` and Σ x_i g_i = ``moment``
    (N samples), g_i = N_i (a + b x_i); tyres on one axle: the sum alone, g_i ∝ N_i; equal
    weights where the loads cannot carry it (module docstring)."""
    tyres = len(x)
    if np.ptp(x) <= AXLE_TOLERANCE:
        load = loads.sum(axis=1)
        share = np.where((load > 0)[:, None], loads / np.where(load > 0, load, 1.0)[:, None],
                         1.0 / tyres)
        return total[:, None] * share
    offset = x - x.mean()
    moment = moment - x.mean() * total  # about the line x = mean x
    out = np.empty_like(loads)
    weights = [loads, np.ones_like(loads)]  # the loads; equal where they cannot carry it
    todo = np.ones(len(loads), dtype=bool)
    for weight in weights:
        w = weight[todo]
        s0, s1, s2 = w.sum(axis=1), w @ offset, w @ offset ** 2
        det = s0 * s2 - s1 ** 2  # Σ_{i<j} w_i w_j (x_i − x_j)²
        good = det > 1e-12 * np.abs(w).sum(axis=1) ** 2 * np.ptp(offset) ** 2
        rows = np.flatnonzero(todo)[good]
        f, m, s0, s1, s2, det = (a[good] for a in (total[todo], moment[todo], s0, s1, s2, det))
        a, b = (s2 * f - s1 * m) / det, (s0 * m - s1 * f) / det
        out[rows] = w[good] * (a[:, None] + b[:, None] * offset)
        todo[rows] = False
    return out


def force_angle(corners: np.ndarray, com: np.ndarray, force: np.ndarray,
                moment_com: np.ndarray) -> np.ndarray:
    """min_i θ_i over the polygon's edges (module docstring) for each of N samples:
    ``corners`` N × E × 3 counter-clockwise (world, on the floor), ``com``, the ground's
    ``force`` and its moment about c ``moment_com`` N × 3. One sample: shapes E × 3 and 3."""
    single = corners.ndim == 2
    if single:
        corners, com, force, moment_com = corners[None], com[None], force[None], moment_com[None]
    f_r, n_r = -force[:, None, :], -moment_com[:, None, :]
    axis = np.roll(corners, -1, axis=1) - corners
    axis /= np.sqrt((axis ** 2).sum(axis=2))[..., None]
    offset = corners - com[:, None, :]
    arm = offset - (axis * offset).sum(axis=2)[..., None] * axis
    length = np.sqrt((arm ** 2).sum(axis=2))[..., None]
    unit = arm / length
    equivalent = (f_r - axis * (axis * f_r).sum(axis=2)[..., None]) + np.cross(
        unit, axis * (axis * n_r).sum(axis=2)[..., None]) / length
    cosine = (equivalent * unit).sum(axis=2) / np.sqrt((equivalent ** 2).sum(axis=2))
    sign = np.where((np.cross(arm, equivalent) * axis).sum(axis=2) > 0, 1.0, -1.0)
    angles = (sign * np.arccos(np.clip(cosine, -1.0, 1.0))).min(axis=1)
    return angles[0] if single else angles


CONTACT_ARRAYS = ("normal_load", "wheel_force", "friction_use", "tip_margin", "zmp",
                  "force_angle")
"""The per-sample arrays of contact_history (results.npz, CSV; wheel_force is N × 2 × 2: right,
left × forward, lateral)."""


def contact_history(robot: Robot, arrays: Mapping[str, np.ndarray], mu: float
                    ) -> dict[str, np.ndarray]:
    """The contact arrays at every sample of a run (its q, v, τ): v̇ from the reduced dynamics
    under the recorded τ, as the simulator integrated it, and ḣ_G at q̈ = S v̇ + Ṡ v (nan at a
    sample that is not finite, e.g. the last of a diverged run)."""
    support = robot_support(robot)
    q, v, tau = arrays["q"], arrays["v"], arrays["tau"]
    finite = np.isfinite(q).all(axis=1) & np.isfinite(v).all(axis=1) & np.isfinite(tau).all(
        axis=1)
    samples = np.flatnonzero(finite)
    count, model = len(samples), robot.model
    q, v, tau = q[samples], v[samples], tau[samples]
    momentum_rate, com, vdot = np.empty((count, 6)), np.empty((count, 3)), \
        np.empty((count, robot.n_reduced))
    S = np.empty((count, robot.nv, robot.n_reduced))
    drift, qdot, M, h = np.empty((count, robot.nv)), np.empty((count, robot.nv)), \
        np.empty((count, robot.nv, robot.nv)), np.empty((count, robot.nv))
    data = model.createData()  # not robot.data nor robot.centroidal_data: the module docstring
    for row in range(count):  # Robot.terms's S, q̇, M, Ṡ v and h (Pinocchio's calls)
        S[row] = robot.null_space(q[row])
        qdot[row] = S[row] @ v[row]
        M[row] = pin.crba(model, data, q[row])
        drift[row] = robot.null_space_rate(q[row], v[row])
        h[row] = pin.rnea(model, data, q[row], qdot[row], drift[row])
    # the reduced dynamics (Terms, reduced_acceleration), each sample's products its own
    transposed = np.transpose(S, (0, 2, 1))
    reduced_mass = transposed @ M @ S
    rhs = (robot.reduced_input @ tau[..., None] - transposed @ h[..., None])[..., 0]
    for row in range(count):
        vdot[row] = solve_spd(reduced_mass[row], rhs[row])
    qddot = (S @ vdot[..., None])[..., 0] + drift  # configuration_acceleration
    for row in range(count):
        momentum_rate[row] = pin.computeCentroidalMomentumTimeVariation(
            model, data, q[row], qdot[row], qddot[row]).vector
        com[row] = data.com[0]
    forward, spin = _tractions(robot, M, S, h, reduced_mass)
    traction = (forward @ np.concatenate((vdot, np.ones((count, 1))), axis=1)[..., None]
                + spin @ tau[..., None])[..., 0]
    states = _evaluate(support, q, _ground_wrenches(robot, q, momentum_rate, com), traction,
                       com, mu)
    out = {}
    for name in CONTACT_ARRAYS:
        full = np.full((len(finite), *states[name].shape[1:]), np.nan)
        full[samples] = states[name]
        out[name] = full
    return out
