"""The planned stack's limit QP in one compiled call: a fast path of wmm.control.limits.limit_qp.

A planned run's limit QP (wmm.scenario.controller.planned_controller) holds four kinds of
barrier: the speed limits (wmm.control.barriers.SpeedBarrier), the joint ranges
(JointRangeMeasure), the centre of mass's edges (wmm.control.com_barrier) and the obstacle
distances (wmm.control.distance_barrier). ``limit_qp`` builds each barrier's rows in Python (a
measure and an HOCBF offset call per barrier, Ṡ v once per measure), concatenates them and
assembles W, Â, b̂ in a second compiled call. For a stack of these kinds only, each at most
once and in that order (Limits.barriers' order, the distances after it), :class:`StackQP`
makes the same QP with Ṡ v and Sᵀ h read from the Terms (computed once per state), Pinocchio's
two centre-of-mass calls on the distance measure's Data (centerOfMass's forward kinematics at
(q, q̇, Ṡ v) are the distance rows' own, bit for bit, so one pass serves both, and
jacobianCenterOfMass's data.J the pairs' joint Jacobians: no computeJointJacobians), the distance
measure's compiled screen (its broad phase) and one compiled call for every row and the
assembly (wmm.control.qp_assembly.packed_stack: assemble_stack, its fixed arrays in three flat
buffers, wmm.flat_buffers): one call for both where the screen rules every pair out
(wmm.control.stack_kernel.screened_stack), else the pairs within reach (coal where a pair
may be: DistanceMeasure.near_pairs), then their rows and the assembly in one call
(stack_kernel.near_stack). The arithmetic is the barriers' own in
the same order, so the QP is bit-identical to ``limit_qp``'s (tests/test_stack_qp.py). Any
other barrier (friction, ZMP, a user's) or order makes :func:`stack_qp` return None, and
``limit_qp`` runs.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, cast

import numpy as np

from wmm.control.barriers import Barrier, JointRangeMeasure, PositionBarrier, SpeedBarrier
from wmm.control.com_barrier import CentreOfMassMeasure, CentreOfMassMotion
from wmm.control.limits import LimitQP
from wmm.control.qp_assembly import packed_stack
from wmm.flat_buffers import pack_blocks
from wmm.model.robot import Robot, Terms

if TYPE_CHECKING:
    from wmm.control.distance_barrier import DistanceMeasure

NOT_DEFINITE_MESSAGE = "matrix not positive definite (the reduced mass matrix)"

SPEED, RANGES, COM, DISTANCES = range(4)
"""The kinds of barrier StackQP knows, in the order its rows take."""


def _kind(barrier: Barrier) -> int | None:
    """The barrier's kind, None for one StackQP does not know."""
    if type(barrier) is SpeedBarrier:
        return SPEED
    if type(barrier) is not PositionBarrier:
        return None
    measure = barrier.measure
    if type(measure) is JointRangeMeasure:
        return RANGES
    if type(measure) is CentreOfMassMeasure:
        return COM
    # a distance measure's module is loaded already if the stack has one (it pulls in coal)
    distance = sys.modules.get("wmm.control.distance_barrier")
    if distance is not None and type(measure) is distance.DistanceMeasure:
        return DISTANCES
    return None


def stack_qp(robot: Robot, barriers: Sequence[Barrier]) -> StackQP | None:
    """The compiled QP of these barriers, or None if some barrier (or their order) is not one
    StackQP knows (module docstring)."""
    kinds = [_kind(barrier) for barrier in barriers]
    if None in kinds or kinds != sorted(set(kinds)):  # type: ignore[type-var]
        return None
    return StackQP(robot, dict(zip(kinds, barriers, strict=True)))  # type: ignore[arg-type]


class StackQP:
    """``limit_qp(robot, terms, barriers)`` for a stack of known barriers; the returned
    LimitQP is this object's, its arrays the buffers overwritten by its next call."""

    def __init__(self, robot: Robot, barriers: dict[int, Barrier]):
        n, inputs = robot.n_reduced, robot.n_inputs
        size = sum(barrier.size for barrier in barriers.values())
        self._alphas = np.zeros(7)
        """α_s, then α₁ + α₂ and α₁ α₂ for the joint ranges, the centre of mass, the distances."""
        self._speed_rows(barriers.get(SPEED))
        self._range_rows(barriers.get(RANGES))
        self._com_rows(barriers.get(COM), robot.nv)
        distances = barriers.get(DISTANCES)
        self._distances: DistanceMeasure | None = None
        self._no_rows = (np.zeros(0), np.zeros((0, n)), np.zeros(0), np.zeros(0))
        if isinstance(distances, PositionBarrier):
            self._distances = distances.measure  # type: ignore[assignment]
            self._alphas[5:7] = _hocbf_gains(distances)
        self._motion = (None if self._com is None else CentreOfMassMotion(
            robot, None if self._distances is None else self._distances.data))
        """The centre of mass's Pinocchio calls, on the distance measure's Data if there is one
        (its forward kinematics then serve the distance rows too)."""
        self._ints, self._floats, self._work, views = pack_blocks(
            [self._speed_bounds, self._sign, self._offset, self._normals, self._edges,
             np.array([self._margin]), self._alphas, robot.reduced_input],
            [self._speed_index, self._take],
            [np.empty((size, n)), np.empty(size), np.zeros((size, inputs)),
             np.empty((inputs, inputs)), np.empty((size, inputs)), np.empty(size)])
        """packed_stack's buffers (wmm.control.qp_assembly: its blocks, in this order): the
        rows' fixed arrays, the scratch a, b, direct = 0 and the outputs W, Â, b̂."""
        self._problem = LimitQP(*views[-3:])
        self._assemble = cast(Callable[..., bool], packed_stack)
        if self._distances is not None:  # the distances' kernels (with wmm.world.proximity)
            from wmm.control import stack_kernel

            self._kernel = stack_kernel

    def _speed_rows(self, speed: Barrier | None) -> None:
        """The bounded coordinates and their bounds (none without a speed barrier)."""
        self._speed_index, self._speed_bounds = np.zeros(0, dtype=np.int64), np.zeros(0)
        if isinstance(speed, SpeedBarrier):
            self._speed_index = np.flatnonzero(np.isfinite(speed.bounds)).astype(np.int64)
            self._speed_bounds = np.array(speed.bounds[self._speed_index], dtype=float)
            self._alphas[0] = speed.alpha

    def _range_rows(self, ranges: Barrier | None) -> None:
        """The joint-range measure's coordinates, signs and offsets (none without one)."""
        self._take, self._sign, self._offset = np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0)
        if isinstance(ranges, PositionBarrier):
            measure = ranges.measure
            assert isinstance(measure, JointRangeMeasure)
            self._take, self._sign, self._offset = measure.take, measure.sign, measure.offset
            self._alphas[1:3] = _hocbf_gains(ranges)

    def _com_rows(self, com: Barrier | None, nv: int) -> None:
        """The support polygon's edges and the margin (no edges without the barrier)."""
        self._com: CentreOfMassMeasure | None = None
        self._normals, self._edges, self._margin = np.zeros((0, 2)), np.zeros(0), 0.0
        self._no_com = (np.zeros(3), np.zeros(3), np.zeros(3), np.zeros((3, nv)))
        if isinstance(com, PositionBarrier):
            measure = com.measure
            assert isinstance(measure, CentreOfMassMeasure)
            self._com = measure
            self._normals = np.ascontiguousarray(measure.normals, dtype=float)
            self._edges = np.ascontiguousarray(measure.offsets, dtype=float)
            self._margin = float(measure.margin)
            self._alphas[3:5] = _hocbf_gains(com)

    def __call__(self, robot: Robot, terms: Terms) -> LimitQP:
        """The QP at this state (``limit_qp``'s, bit for bit): with distances, their screen
        and, where it rules every pair out, the assembly in one compiled call
        (wmm.control.stack_kernel.screened_stack), else the pairs within reach, then their rows
        and the assembly in one call (near_stack)."""
        q, v = terms.q, terms.v
        drift_q = terms.drift  # Ṡ v, once for every measure
        measure, motion = self._distances, self._motion
        com = self._no_com if motion is None else motion(terms, drift_q)
        if measure is None:
            given = self._no_rows
        else:  # one forward kinematics for both: the centre of mass's, on the distances' Data
            moved = motion is not None  # centerOfMass, then jacobianCenterOfMass
            measure.place(robot, terms, drift_q, moved=moved, jacobians=moved)
            kernel = self._kernel
            answer = kernel.screened_stack(*measure.screen_arguments, terms.t, v, q, terms.S,
                                           terms.qdot, drift_q, *com, terms.reduced_mass,
                                           terms.reduced_bias, self._ints, self._floats,
                                           self._work)
            if answer == kernel.ASSEMBLED:
                return self._problem
            if answer == kernel.NOT_DEFINITE:
                raise np.linalg.LinAlgError(NOT_DEFINITE_MESSAGE)
            near = measure.near_pairs(terms, False)
            if len(near):
                distances = measure.distances
                if not kernel.near_stack(*distances.row_arguments(q, near, terms.S),
                                         distances.body_positions(), *measure.near_arguments, v,
                                         q, terms.qdot, drift_q, *com, terms.reduced_mass,
                                         terms.reduced_bias, self._ints, self._floats,
                                         self._work):
                    raise np.linalg.LinAlgError(NOT_DEFINITE_MESSAGE)
                return self._problem
            given = measure.screened_rows(terms, True)  # every row left out
        if not self._assemble(v, q, terms.S, terms.qdot, drift_q, *com, *given,
                              terms.reduced_mass, terms.reduced_bias, self._ints, self._floats,
                              self._work):
            raise np.linalg.LinAlgError(NOT_DEFINITE_MESSAGE)
        return self._problem


def _hocbf_gains(barrier: PositionBarrier) -> tuple[float, float]:
    """α₁ + α₂ and α₁ α₂, as PositionBarrier.rows computes them."""
    a1, a2 = barrier.alpha
    return a1 + a2, a1 * a2
