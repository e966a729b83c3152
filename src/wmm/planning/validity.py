"""The planners' validity check compiled: standing and clear of the obstacles in one call.

The check of wmm.planning.roadmap (``_Search.stands``) asks, at a configuration q, whether
static_margin(robot, q) ≥ ``upright`` (wmm.dynamics.contact.standing_test) and whether every
(control body, obstacle) pair is at least ``margin`` apart (ObstacleDistances.clear, coal's
collision test with that security margin). Here one compiled call computes, from q:

- the joints' placements ᵒM_i = ᵒM_λ(i) · ᴸM_i · M_J(q_i) (λ: the parent; ᴸM_i Pinocchio's
  jointPlacements; M_J a rotation by q_i about the joint's axis u, R = I cos q_i +
  sin q_i [u]× + (1 − cos q_i) u uᵀ, or a translation u q_i), as Pinocchio's kinematics;
- the centre of mass c = Σ m_i (R_i l_i + p_i) / Σ m_i (l_i: body i's lever) and the tip
  margin m = min_e (u_e · Rᵀ(φ)(c_xy − q_xy) − c_e) over the support's edges;
- the bodies' placements ᵒM_b = ᵒM_j(b) · ʲM_b and, by the compiled GJK of
  wmm.world.convex_distance (``pairs_clear``), whether every pair has ρ ≥ margin.

The same boolean as the reference tests at every q: each answer is taken where it is decided
by far more than the two computations can differ, else the reference decides. The tip margin
decides where |m − upright| > MARGIN_ROUNDING (s + Σ m_i (‖p_i‖₁ + ‖l_i‖₁)/Σ m_i), s as in
standing_test (1 + max_e |c_e| + |p_x| + |p_y|): the placements and the sums are Pinocchio's up
to the order of a few roundings each (2⁻⁵³ relative to the terms), 10⁻¹² is thousands of times
that; else static_margin decides. A pair decides where |ρ − margin| > CLEARANCE_BAND: the
compiled ρ is within its GJK tolerance (1e-10 m) of the distance, coal's collision test within
its own (1e-6 relative, errors measured ~1e-7 m on cylinders: wmm.world.proximity); else, and
where the compiled GJK leaves a pair to coal (touching, penetrating), coal's test
(ObstacleDistances.clear) decides. Coal's test is itself no function of q within ~1e-6 m of
the margin (its GJK starts from the previous call's guess: tests/test_validity.py); there it is
asked as before, and its answer may depend on which states it was asked before. Supported:
joints revolute or prismatic about any axis (one coordinate each) and primitive bodies
(ObstacleDistances.compiled); ``validity_test`` is None otherwise.

The planners' states come many at a time: ``first_invalid`` checks a batch (legs' and turns'
configurations, wmm.planning.shortcut) in a given order up to the first invalid state in one
compiled call, ``planned_test`` an OMPL state from its doubles (P, φ, θ), its configuration
made in the same call (wmm.planning.configurations); both hand the caller's reference the
states they leave to it, in order, and stop where it says invalid.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit

from wmm.dynamics.contact import MARGIN_ROUNDING, robot_support, static_margin
from wmm.model.robot import Robot
from wmm.planning.base_motion import base_motion
from wmm.planning.configurations import Configurations, place
from wmm.world.convex_distance import CLEAR, COLLIDING, pairs_clear
from wmm.world.proximity import GJK_TOLERANCE, ObstacleDistances

CLEARANCE_BAND = 1e-5
"""m about the margin within which coal's collision test decides a pair (see the docstring)."""
REVOLUTE, PRISMATIC = 0, 1
"""Joint kinds of the compiled kinematics."""
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
STANDS, FALLS, UNSURE = 0, 1, 2
"""Outcomes of the compiled tip-margin test."""
VALID, INVALID, ASK_STANDING, ASK_CLEARANCE = 0, 1, 2, 3
"""Outcomes of the compiled check: decided, or the reference asked for the tip margin (and
then the clearance) or for the clearance."""


def _joint_table(robot: Robot) -> tuple[np.ndarray, np.ndarray] | None:
    """Per joint (the universe first): (parent, kind, index in q) and the unit axis; None when
    a joint is neither revolute nor prismatic about an axis with one coordinate."""
    model = robot.model
    table, axes = [(0, REVOLUTE, -1)], [(0.0, 0.0, 1.0)]
    for index in range(1, model.njoints):
        joint = model.joints[index]
        name = joint.shortname().removeprefix("JointModel")
        if name in ("RevoluteUnaligned", "PrismaticUnaligned"):
            axis = tuple(np.asarray(joint.extract().axis, dtype=float).tolist())
            kind = REVOLUTE if name.startswith("Revolute") else PRISMATIC
        elif len(name) == 2 and name[0] in "RP" and name[1] in _AXES:
            axis, kind = _AXES[name[1]], REVOLUTE if name[0] == "R" else PRISMATIC
        else:
            return None
        table.append((model.parents[index], kind, joint.idx_q))
        axes.append(axis)
    return np.array(table, dtype=np.int64), np.array(axes)


@njit(cache=True)
def _product(left, right, out):
    """out = left · right of homogeneous 4 × 4 placements (out distinct from both): its first
    three rows (the last is (0, 0, 0, 1) in all of them)."""
    for row in range(3):
        for column in range(4):
            value = 0.0
            for inner in range(3):
                value += left[row, inner] * right[inner, column]
            if column == 3:
                value += left[row, 3]
            out[row, column] = value


@njit(cache=True)
def _kinematics(q, joints, joint_placements, joint_parameters, frames, work):
    """frames[i] = ᵒM_i at q (module docstring); ``work`` (2 × 4 × 4): M_J and ᴸM_i · M_J
    (their first three rows are written: the placements' products read no more)."""
    motion, local = work[0], work[1]
    for row in range(3):
        for column in range(4):
            frames[0, row, column] = 1.0 if row == column else 0.0
    for i in range(1, len(joints)):
        parent, kind, index = joints[i, 0], joints[i, 1], joints[i, 2]
        ux, uy, uz = joint_parameters[i, 0], joint_parameters[i, 1], joint_parameters[i, 2]
        if kind == REVOLUTE:
            cos, sin = math.cos(q[index]), math.sin(q[index])
            rest = 1.0 - cos
            motion[0, 0], motion[0, 1], motion[0, 2] = (cos + rest * ux * ux,
                                                        rest * ux * uy - sin * uz,
                                                        rest * ux * uz + sin * uy)
            motion[1, 0], motion[1, 1], motion[1, 2] = (rest * ux * uy + sin * uz,
                                                        cos + rest * uy * uy,
                                                        rest * uy * uz - sin * ux)
            motion[2, 0], motion[2, 1], motion[2, 2] = (rest * ux * uz - sin * uy,
                                                        rest * uy * uz + sin * ux,
                                                        cos + rest * uz * uz)
            motion[0, 3] = motion[1, 3] = motion[2, 3] = 0.0
        else:
            for row in range(3):
                for column in range(3):
                    motion[row, column] = 1.0 if row == column else 0.0
            motion[0, 3], motion[1, 3], motion[2, 3] = ux * q[index], uy * q[index], uz * q[index]
        _product(joint_placements[i], motion, local)
        _product(frames[parent], local, frames[i])


@njit(cache=True)
def _tip_margin(q, frames, joint_parameters, edges, bound, rounding):
    """STANDS / FALLS: the tip margin of the centre of mass of ``frames`` is above / below
    ``bound`` by more than the rounding band; else UNSURE (module docstring).
    joint_parameters[i, 3:] = (m_i, l_i); edges[e] = (u_x, u_y, c)."""
    cx = cy = mass = spread = 0.0
    for i in range(len(joint_parameters)):
        m = joint_parameters[i, 3]
        px = py = 0.0
        for axis in range(3):
            lever = joint_parameters[i, 4 + axis]
            px += frames[i, 0, axis] * lever
            py += frames[i, 1, axis] * lever
            spread += m * (abs(frames[i, axis, 3]) + abs(lever))
        cx += m * (px + frames[i, 0, 3])
        cy += m * (py + frames[i, 1, 3])
        mass += m
    dx, dy = cx / mass - q[0], cy / mass - q[1]
    cos, sin = math.cos(q[2]), math.sin(q[2])
    px, py = cos * dx + sin * dy, -sin * dx + cos * dy
    margin, scale = np.inf, 0.0
    for e in range(len(edges)):
        margin = min(margin, edges[e, 0] * px + edges[e, 1] * py - edges[e, 2])
        scale = max(scale, abs(edges[e, 2]))
    if abs(margin - bound) <= rounding * (1.0 + scale + abs(px) + abs(py) + spread / mass):
        return UNSURE
    return STANDS if margin >= bound else FALLS


@njit(cache=True)
def _check(q, matrices, rows, indices, simplex):
    """VALID, INVALID, ASK_STANDING or ASK_CLEARANCE at q (module docstring) from the tables of
    ``_Validity`` (one array each: a call's cost grows with its arguments); the clearance is
    measured once the robot is shown to stand."""
    joint_count, body_count, driven = indices[0, 0], indices[0, 1], indices[0, 2]
    bound, margin = rows[0, 0], rows[0, 1]
    shape_count = len(matrices) - 2 * joint_count - 2 - body_count
    first = 1 + driven
    joints = indices[first:first + joint_count]
    carriers = indices[first + joint_count:first + joint_count + body_count, 0]
    kinds = indices[first + joint_count + body_count:
                    first + joint_count + body_count + shape_count, 0]
    pairs = indices[first + joint_count + body_count + shape_count:]
    joint_parameters = rows[1:1 + joint_count]
    shapes = rows[1 + joint_count:1 + joint_count + shape_count]
    edges = rows[1 + joint_count + shape_count:]
    frames = matrices[joint_count:2 * joint_count]
    work = matrices[2 * joint_count:2 * joint_count + 2]
    fixed = matrices[2 * joint_count + 2:2 * joint_count + 2 + body_count]
    placements = matrices[2 * joint_count + 2 + body_count:]
    _kinematics(q, joints, matrices[:joint_count], joint_parameters, frames, work)
    standing = _tip_margin(q, frames, joint_parameters, edges, bound, MARGIN_ROUNDING)
    if standing != STANDS:
        return INVALID if standing == FALLS else ASK_STANDING
    for b in range(body_count):
        _product(frames[carriers[b]], fixed[b], placements[b])
    clearance = pairs_clear(kinds, shapes[:, :3], shapes[:, 3], placements, pairs[:, 0],
                            pairs[:, 1], margin, CLEARANCE_BAND, GJK_TOLERANCE, simplex)
    if clearance == CLEAR:
        return VALID
    return INVALID if clearance == COLLIDING else ASK_CLEARANCE


@njit(cache=True)
def _check_planned(values, q, matrices, rows, indices, simplex):
    """``_check`` at q, the configuration of the planned state ``values`` = (P_x, P_y, φ, θ...)
    (wmm.planning.configurations: its point, heading and driven joints written to q, the other
    coordinates left as they are)."""
    place(q, values[0], values[1], values[2], values[3:], indices[1:1 + indices[0, 2], 0],
          rows[0, 2:4], rows[0, 4] != 0.0)
    return _check(q, matrices, rows, indices, simplex)


@njit(cache=True)
def _check_stored(store, indices):
    """``_check_planned`` of arguments laid out in one array ``store``: the numbers of the
    planned state's doubles, of q's coordinates, of the matrices and of the rows, then the
    planned state, q, the matrices, the rows and GJK's scratch (3 × 4 × 3), each flattened."""
    width, size, count, height = int(store[0]), int(store[1]), int(store[2]), int(store[3])
    at = 4
    values = store[at:at + width]
    at += width
    q = store[at:at + size]
    at += size
    matrices = store[at:at + 16 * count].reshape((count, 4, 4))
    at += 16 * count
    rows = store[at:at + 7 * height].reshape((height, 7))
    at += 7 * height
    simplex = store[at:at + 36].reshape((3, 4, 3))
    return _check_planned(values, q, matrices, rows, indices, simplex)


@njit(cache=True)
def _first_not_valid(states, order, start, matrices, rows, indices, simplex):
    """(position, outcome): the first position ≥ ``start`` of ``order`` whose state (a row of
    ``states``) ``_check`` does not find VALID, and that outcome; (len(order), VALID) if none."""
    for position in range(start, len(order)):
        outcome = _check(states[order[position]], matrices, rows, indices, simplex)
        if outcome != VALID:
            return position, outcome
    return len(order), VALID


class _Validity:
    """The compiled check of one robot among one world's obstacles at one time and margin.

    Its tables (``_check``'s arguments): ``matrices`` (4 × 4) the joints' placements ᴸM_i,
    their ᵒM_i (written at each check), two for the kinematics' work, the bodies' ʲM_b, every
    shape's placement (the obstacles' at ``time``; the bodies' are written at each check);
    ``rows`` (7 wide) a head (tip bound, margin, the planned point's offset o, 1 for an axle
    else 0, 0, 0), per joint its axis u, mass and lever, per shape its size and bounding
    radius, per support edge (u_x, u_y, c); ``indices`` (3 wide) a head (joints, bodies,
    driven joints), per driven joint its index in q, per joint (parent, kind, index in q), per
    body its joint, per shape its kind, per pair (body shape, obstacle shape); ``simplex``:
    GJK's scratch. The planned point and the driven joints are the planners'
    (wmm.planning.configurations of the robot's base motion and arm)."""

    def __init__(self, robot: Robot, distances: ObstacleDistances, joints: np.ndarray,
                 axes: np.ndarray, upright: float | None, margin: float, time: float):
        self.robot, self.distances, self.margin, self.time = robot, distances, margin, time
        model = robot.model
        if upright is None:  # no tip test: a bound every margin clears
            edges, self.bound = np.array([[1.0, 0.0, 0.0]]), -np.inf
        else:
            normals, offsets = robot_support(robot).edges
            edges, self.bound = np.column_stack((normals, offsets)), float(upright)
        geometry, shapes = distances.geometry, distances._shapes
        assert shapes is not None
        bodies = geometry.geometryObjects[:len(shapes.carriers)]
        placements = shapes.placements.copy()
        for index, obstacle in zip(distances.obstacle_ids, distances.world.obstacles,
                                   strict=True):
            placements[index] = obstacle.placement(time).homogeneous
        self.matrices = np.concatenate(
            ([p.homogeneous for p in model.jointPlacements], np.zeros((len(joints) + 2, 4, 4)),
             shapes.fixed, placements))
        self.matrices[:, 3] = (0.0, 0.0, 0.0, 1.0)
        self.simplex = np.zeros((3, 4, 3))
        layout = Configurations(base_motion(robot), np.zeros(model.nq), list(robot.arm_indices))
        self.rows = np.zeros((1 + len(joints) + len(placements) + len(edges), 7))
        self.rows[0, :5] = (self.bound, margin, *layout.offset, float(layout.axle))
        self.rows[1:1 + len(joints)] = np.column_stack(
            (axes, [(i.mass, *i.lever) for i in model.inertias]))
        self.rows[1 + len(joints):1 + len(joints) + len(placements), :4] = np.column_stack(
            (shapes.sizes, shapes.bounds))
        self.rows[1 + len(joints) + len(placements):, :3] = edges
        head = [(len(joints), len(bodies), len(layout.arm))]
        self.indices = np.concatenate(
            (head, [(index, 0, 0) for index in layout.arm.tolist()], joints,
             [(body.parentJoint, 0, 0) for body in bodies],
             [(kind, 0, 0) for kind in shapes.kinds.tolist()],
             np.column_stack((shapes.first, shapes.second, np.zeros_like(shapes.first))))
        ).astype(np.int64)

    def __call__(self, q: np.ndarray) -> bool:
        outcome = _check(q, self.matrices, self.rows, self.indices, self.simplex)
        if outcome == VALID or outcome == INVALID:
            return outcome == VALID
        if outcome == ASK_STANDING and not static_margin(self.robot, q) >= self.bound:
            return False
        return self.distances.clear(q, self.time, self.margin)

    def planned_test(self, width: int, template: np.ndarray,
                     undecided: Callable[[np.ndarray], bool]
                     ) -> tuple[np.ndarray, Callable[[], bool]]:
        """A buffer of ``width`` doubles for a planned state (P_x, P_y, φ, θ...) and () ↦
        whether the configuration of the state in it now is valid (its other coordinates the
        template's: wmm.planning.configurations): one compiled call, and ``undecided`` (the
        reference, as ``__call__`` asks it) at a copy of the configuration where it does not
        decide. The call passes two arrays, bound once (a call's cost grows with its
        arguments): the buffer, the configuration (written in place: only the planned
        coordinates change), the tables and GJK's scratch laid out in one (``_check_stored``),
        and the indices; and it is made without numba's type dispatch
        (wmm.compiled_call.entry_point: its overload for these very arrays' types; found by a
        call at copies of them, harmless: a check keeps nothing from one call to the next)."""
        from wmm.compiled_call import entry_point

        size, indices = len(template), self.indices
        store = np.concatenate(([width, size, len(self.matrices), len(self.rows)],
                                np.zeros(width), np.asarray(template, dtype=float),
                                self.matrices.ravel(), self.rows.ravel(), self.simplex.ravel()))
        values, q = store[4:4 + width], store[4 + width:4 + width + size]
        check = entry_point(_check_stored, store.copy(), indices)

        def test() -> bool:
            outcome = check(store, indices)
            if outcome == VALID or outcome == INVALID:
                return outcome == VALID
            return undecided(q.copy())

        return values, test

    def first_invalid(self, states: np.ndarray, order: np.ndarray,
                      undecided: Callable[[np.ndarray], bool]) -> int:
        """The first position p of ``order`` whose state states[order[p]] (rows q) is not
        valid, len(order) if every one is, checked in that order up to it: one compiled call
        for the states it decides, and ``undecided`` (the reference, as ``__call__`` asks it)
        at each state it leaves to it."""
        position = 0
        while True:
            position, outcome = _first_not_valid(states, order, position, self.matrices,
                                                 self.rows, self.indices, self.simplex)
            if outcome == VALID or outcome == INVALID or not undecided(states[order[position]]):
                return position
            position += 1


def validity_test(robot: Robot, distances: ObstacleDistances, upright: float | None,
                  margin: float, time: float) -> _Validity | None:
    """q ↦ (upright is None or static_margin(robot, q) ≥ upright) and distances.clear(q, time,
    margin), the same boolean at every q, compiled (module docstring); None where the robot's
    joints or bodies are not supported."""
    table = _joint_table(robot)
    if table is None or not distances.compiled:
        return None
    return _Validity(robot, distances, *table, upright, margin, time)
