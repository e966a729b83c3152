"""Distance barriers for the limit QP: h = ρ − margin for every (control body, obstacle) pair.

ρ is the signed distance of wmm.world.proximity (coal), with unit normal n from the obstacle to the
body and ρ̇ = (nᵀ J_p S) v − nᵀ ṗ_o for the body point p at the witness. The QP (wmm.control.limits)
needs h to relative degree 2, ḧ = (∂h/∂q·S) v̇ + drift, with::

    drift = nᵀ (p̈ at v̇ = 0) − nᵀ p̈_o   (+ ṅᵀ (ṗ − ṗ_o), dropped)

p̈ at v̇ = 0 is the classical acceleration of the body-fixed point at q̈ = Ṡ v: with the joint's
origin o, ω, α and the spatial linear velocity/acceleration v_o, a_o (world axes, Pinocchio's
forward kinematics) and r = p − o, p̈ = a_o + ω × v_o + α × r + ω × (ω × r). Obstacles move with
piecewise-constant velocity (wmm.world.obstacles), so p̈_o = 0 between waypoints.

The dropped term. For a sphere body (the end-effector sphere), p is taken at its centre c and
ρ = dist(c, O) − radius: the distance to a convex set is a convex function of c − p_o, whose
Hessian term ṅᵀ(ċ − ṗ_o) ≥ 0, so dropping it under-estimates ḧ and the barrier stays
conservative (exact for the sign of safety). For the platform box and link cylinders, the
witness slides over the surfaces and the term has no sign: there the barrier is an
approximation (it also inherits ρ's gradient jumps on box–box pairs, wmm.world.proximity).

Broad phase: rows only for the pairs that can matter. A pair whose closing speed is at most c
(|ρ̇| ≤ c) and whose distance is ρ ≥ margin + c/α₁ + δ has ψ₁ = ḣ + α₁ h ≥ −c + α₁ (c/α₁ + δ)
= α₁ δ > 0: it is inside the HOCBF's safe set {h ≥ 0, ψ₁ ≥ 0} and away from its boundary,
and while that holds h(t) ≥ h(t₀) e^(−α₁ (t − t₀)) > 0. Such a pair's row is left out (a zero
row, never active); when the pair comes closer it enters with ψ₁ ≥ α₁ δ and its row keeps
ψ₁ ≥ 0 from then on, so the safe set stays forward invariant as with every row. The bound c at
the current state: a point of body b (on joint j, within the radius R_b of the joint's origin)
moves at most ‖v_j‖ + ‖ω_j‖ R_b, the obstacle at ‖ṗ_o‖. The pairs within their reach
margin + c/α₁ + δ are found by coal's collision test with that security margin per pair
(wmm.world.proximity ``closer_than``), and only their distances are computed. δ (``buffer``)
covers the change of c between two evaluations of the rows.

Coal only where a pair may be within reach. Every point of body b moves, from a state 0 to a
state 1, by at most d_b = ‖o₁ − o₀‖ + ‖R₁ − R₀‖₂ R_b (its joint's origin o and rotation R,
‖R₁ − R₀‖₂ = ‖R₀ᵀR₁ − I‖₂ = 2 sin(θ/2) = √(3 − tr R₀ᵀR₁) for the angle θ of R₀ᵀR₁), an obstacle
(which only translates) by ‖p_o(t₁) − p_o(t₀)‖; so ρ₁ ≥ ρ₀ − d_b − ‖Δp_o‖ (the distance between
two sets is 1-Lipschitz in the largest displacement of their points). With every pair's ρ₀ from
coal at a reference state, a state where each pair's bound is at least its reach plus ``SURE``
has no pair within reach — coal's test would find none (``SURE`` ≫ its tolerance) — and needs no
coal call. Else the distances are measured (the new reference; cheaper than the collision test)
and where one is within reach (+ SURE) coal's test decides as before; while pairs stay within
reach the reference is refreshed only every ``REFRESH_CALLS`` calls. The pairs found, hence the
rows, are those of the collision test at every state.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable
from typing import cast

import coal
import numpy as np
import pinocchio as pin

from wmm.control.barriers import PositionBarrier
from wmm.control.limits import Limits
from wmm.flat_buffers import pack_blocks
from wmm.model.robot import Robot, Terms
from wmm.world.proximity import ObstacleDistances

SURE = 1e-3
"""m: a pair whose distance bound exceeds its reach by this is out of reach without coal's test
(whose tolerance is ~1e-6 m)."""
REFRESH_CALLS = 20
"""Calls between two measurements of the reference distances while some pair is within reach."""


def _body_radius(geometry: pin.GeometryObject) -> float:
    """R_b: the radius about its parent joint's origin within which the body lies."""
    shape = geometry.geometry
    shape.computeLocalAABB()
    centre = geometry.placement.act(np.asarray(shape.aabb_center, dtype=float))
    return float(np.linalg.norm(centre) + shape.aabb_radius)


def _address(array: np.ndarray) -> int:
    return int(array.__array_interface__["data"][0])


def _joint_buffers(data: pin.Data) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read-only live views of every joint's spatial velocity and acceleration, ``data.v`` and
    ``data.a`` as rows (linear, angular), and placement, ``data.oMi`` as rows (R column by
    column, then o): one array each instead of a Python object per joint and call. A
    std::vector's elements lie back to back (a Motion is 6 doubles, an SE3 a column-major
    3 × 3 and 3 doubles); every row is checked against Pinocchio's own views of the element.
    They stay valid while ``data`` lives (its vectors are sized once, by createData)."""
    joints = len(data.oMi)
    velocities, accelerations, placements = (
        np.ctypeslib.as_array((ctypes.c_double * (joints * width)).from_address(_address(first)))
        .reshape(joints, width)
        for first, width in ((data.v[0].linear, 6), (data.a[0].linear, 6),
                             (data.oMi[0].rotation, 12)))
    for j in range(joints):
        placement = data.oMi[j]
        motions = ((data.v[j], velocities[j]), (data.a[j], accelerations[j]))
        if (any(_address(motion.linear) != _address(row)
                or _address(motion.angular) != _address(row[3:]) for motion, row in motions)
                or _address(placement.rotation) != _address(placements[j])
                or placement.rotation.strides != (8, 24)
                or _address(placement.translation) != _address(placements[j, 9:])):
            raise RuntimeError("Pinocchio's data.v, data.a or data.oMi is not an array of "
                               "Motion or SE3 structs")
    for view in (velocities, accelerations, placements):
        view.flags.writeable = False
    return velocities, accelerations, placements


class DistanceMeasure:
    """(h, ∂h/∂q·S, drift, rate) for every pair of ``distances``, obstacles seen at
    ``terms.t``; the pairs beyond their reach (module docstring) get zero rows with h their
    reach − margin, a lower bound of their h."""

    def __init__(self, distances: ObstacleDistances, margin: float, alpha: float = 1.0,
                 buffer: float = 0.1):
        self.distances, self.margin, self.alpha, self.buffer = distances, margin, alpha, buffer
        self.size = len(distances.pairs)
        self._data = distances.data  # one forward kinematics per state for both
        objects = distances.geometry.geometryObjects
        joints = [objects[body].parentJoint for body, _ in distances.pairs]
        self._sphere = np.array([body if isinstance(objects[body].geometry, coal.Sphere) else -1
                                 for body, _ in distances.pairs], dtype=np.int64)
        """Per pair, its body if that is a sphere (the row's point: its centre), else −1."""
        self._radius = np.array([_body_radius(objects[body]) for body, _ in distances.pairs])
        self._moving_joints = np.array(sorted(set(joints)), dtype=np.int64)
        self._velocities, self._accelerations, self._placements = _joint_buffers(self._data)
        self._joint_of_pair = np.array(joints, dtype=np.int64)
        self._obstacle_of_pair = np.array([k for _, k in distances.pairs])
        obstacles = distances.world.obstacles
        self._waypoint_obstacles = [k for k, o in enumerate(obstacles) if len(o.times) > 1]
        self._moving_obstacles = [k for k, o in enumerate(obstacles) if o.moving]
        self._moving = np.array(self._moving_obstacles, dtype=np.int64)
        self._drift_starts = np.array([obstacles[k].points[0] for k in self._moving_obstacles],
                                      dtype=float).reshape(-1, 3)
        self._drift_velocities = np.array([obstacles[k].drift for k in self._moving_obstacles],
                                          dtype=float).reshape(-1, 3)
        """p_0 and w of the moving obstacles: p(t) = p_0 + w t for those without waypoints."""
        self._waypoint_rows = [(i, k) for i, k in enumerate(self._moving_obstacles)
                               if len(obstacles[k].times) > 1]
        self._drifting = np.array([i for i, k in enumerate(self._moving_obstacles)
                                   if len(obstacles[k].times) <= 1], dtype=np.int64)
        self._positions = self._drift_starts.copy()
        """The moving obstacles' centres (rows) at the last call's t (the screen sets those
        without waypoints)."""
        self._no_pairs = np.zeros(0, dtype=np.int64)
        self._obstacle_speed = np.array([math.hypot(*o.drift) for o in obstacles])
        """‖ṗ_o‖, constant but for obstacles with waypoints (updated at each state)."""
        self._since_reference, self._reference_near = 0, False
        """Calls since the reference state was measured; whether some pair was within its
        reach (+ SURE) there."""
        from wmm.control.distance_kernel import distance_rows, screen  # numba

        size, joints_placed = self.size, len(self._placements)
        self._screen_ints, self._screen_floats, self._screen_work, views = pack_blocks(
            [self._radius, self._drift_starts, self._drift_velocities,
             np.array([margin, alpha, buffer, SURE], dtype=float)],
            [self._moving_joints, self._joint_of_pair, self._obstacle_of_pair, self._moving,
             self._drifting, np.zeros(1, dtype=np.int64), self._sphere],
            [self._obstacle_speed, self._positions, np.empty(size), np.empty(size),
             np.zeros((joints_placed, 12)), np.zeros_like(self._positions), np.zeros(size),
             *[np.zeros((size, distances.robot.n_reduced)), np.zeros(size)] * 2,
             np.zeros(size)])
        """``screen``'s buffers, in the order of its blocks (wmm.control.distance_kernel); the
        arrays Python reads or writes are views of them."""
        self._referenced = views[-14]
        (self._obstacle_speed, self._positions, self._reach, self._lower,
         self._reference_placements, self._reference_positions, self._reference_distances,
         self._no_gradient, self._no_drift) = views[-12:-3]
        self._no_gradient.flags.writeable = self._no_drift.flags.writeable = False
        self.screen_arguments = (self._velocities, self._placements, self._screen_ints,
                                 self._screen_floats, self._screen_work)
        """``screen``'s arguments but t (wmm.control.stack_qp calls it inside its own)."""
        self.near_arguments = (*self.screen_arguments, self._accelerations)
        """The measure's arguments of wmm.control.stack_kernel.near_stack."""
        self._screen = screen
        self._rows = cast(Callable[..., None], distance_rows)  # called with row_arguments' *
        self.rows_computed = 0
        """How many pairs' rows were computed (the rest were left out), over every call."""

    def near(self, terms: Terms) -> tuple[np.ndarray, list[int]]:
        """Every pair's reach (margin + c/α₁ + δ) and the pairs closer than it by coal's
        collision test (``closer_than``), coal asked only where the bound of the module
        docstring does not rule every pair out (after the forward kinematics)."""
        self._obstacles_at(terms.t)
        ask = not self._screen(*self.screen_arguments, terms.t) and self._still_near(terms)
        reach = self._reach.copy()
        return reach, self.distances.closer_than(terms.q, terms.t, reach) if ask else []

    def _obstacles_at(self, t: float) -> None:
        """The speeds and centres of the obstacles with waypoints at t (``screen`` sets the
        others')."""
        obstacles, positions = self.distances.world.obstacles, self._positions
        for k in self._waypoint_obstacles:
            self._obstacle_speed[k] = math.hypot(*obstacles[k].velocity(t))
        for i, k in self._waypoint_rows:
            positions[i] = obstacles[k].position(t)

    def _still_near(self, terms: Terms) -> bool:
        """After a screen that did not rule every pair out: whether coal's test must find the
        pairs within reach (False: the reference state, measured anew here unless some pair
        was near there and it is less than REFRESH_CALLS calls old, rules every pair out)."""
        self._since_reference += 1
        if (not self._referenced[0] or not self._reference_near
                or self._since_reference >= REFRESH_CALLS):
            distances = self.distances.distances(terms.q, terms.t)
            self._reference_placements[:] = self._placements
            self._reference_positions[:] = self._positions
            self._reference_distances[:] = distances
            self._referenced[0] = 1
            self._reference_near = bool(np.any(distances < self._reach + SURE))
            self._since_reference = 0
        return self._reference_near

    def __call__(self, robot: Robot, terms: Terms
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.at(robot, terms, terms.drift)

    @property
    def data(self) -> pin.Data:
        """The Data whose forward kinematics (placements, velocities, accelerations of the
        joints) the rows read: the distances' own (ObstacleDistances.kinematics_at), so one
        pass at (q, q̇, Ṡ v) serves the rows and the pairs' placements. A caller's pass there
        is followed by ``at(…, moved=True)`` or ``place(…, moved=True)`` at its state (which
        tell the distances)."""
        return self._data

    def place(self, robot: Robot, terms: Terms, drift_q: np.ndarray, moved: bool = False,
              jacobians: bool = False) -> None:
        """What ``screen`` reads at this state: the forward kinematics at (q, q̇, Ṡ v) on
        ``data`` (Ṡ v = ``drift_q``, robot.null_space_rate), told to the distances, unless
        ``moved`` (``data`` holds them already: Pinocchio's centerOfMass at them,
        wmm.control.stack_qp; ``jacobians``: and jacobianCenterOfMass after it, whose data.J
        the rows read: ObstacleDistances.kinematics_at), and the obstacles with waypoints at
        t."""
        if not moved:
            pin.forwardKinematics(robot.model, self._data, terms.q, terms.qdot, drift_q)
        self.distances.kinematics_at(terms.q, moved and jacobians)
        self._obstacles_at(terms.t)

    def at(self, robot: Robot, terms: Terms, drift_q: np.ndarray, moved: bool = False
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The measure (``place``'s arguments), new arrays but the shared zero rows: ``place``,
        the compiled screen, ``screened_rows``."""
        self.place(robot, terms, drift_q, moved)
        h, dh, drift, rate = self.screened_rows(
            terms, self._screen(*self.screen_arguments, terms.t))
        return h.copy(), dh, drift, rate

    def screened_rows(self, terms: Terms, ruled_out: bool
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The measure after ``place`` and the screen at this state (``ruled_out``: the
        screen's answer), h the buffer the next call overwrites: the pairs within reach
        (``near_pairs``), their rows in one compiled call from their measurements
        (``distance_rows``; a sphere's point its centre: module docstring); the others' rows
        zero (read-only, shared by the calls)."""
        near, h = self.near_pairs(terms, ruled_out), self._lower
        if len(near) == 0:
            return h, self._no_gradient, self._no_drift, self._no_drift
        size, columns = self.size, len(terms.v)
        rows_out = np.zeros(size * (columns + 2))  # dh, drift, rate: one allocation
        dh = rows_out[:size * columns].reshape(size, columns)
        drift, rate = rows_out[size * columns:size * (columns + 1)], rows_out[-size:]
        distances = self.distances
        self._rows(*distances.row_arguments(terms.q, near, terms.S), self._sphere,
                   distances.body_positions(), self._joint_of_pair, self._placements,
                   self._velocities, self._accelerations, self.margin, h, dh, drift, rate)
        return h, dh, drift, rate

    def near_pairs(self, terms: Terms, ruled_out: bool) -> np.ndarray:
        """After ``place`` and the screen at this state (``ruled_out``: its answer): the pairs
        within reach, measured (ObstacleDistances.within_reach; none where the screen or the
        reference state rules every pair out), counted in ``rows_computed``."""
        if ruled_out or not self._still_near(terms):
            return self._no_pairs
        near = self.distances.within_reach(terms.q, terms.t, self._reach)
        self.rows_computed += len(near)
        return near


def distance_barrier(distances: ObstacleDistances, limits: Limits) -> PositionBarrier:
    """The HOCBF rows ḧ + (α₁ + α₂) ḣ + α₁ α₂ h ≥ 0 for h = ρ − limits.distance_margin."""
    measure = DistanceMeasure(distances, limits.distance_margin, limits.alpha_position[0])
    return PositionBarrier(measure, measure.size, limits.alpha_position)
