"""The compiled closed loop: Pinocchio's calls feeding the numba kernel (wmm.simulation.kernel).

``compiled_loop(robot, controller)`` returns a :class:`CompiledLoop` for the controllers the
kernel knows — the APF law (wmm.control.apf) with any of its options, and the obstacle
controller (wmm.control.obstacle_apf: its repulsion and vortex forces enter the kernel as
u_ext) — and None for any other controller (the limit QP, user controllers), which
``simulate`` then runs on the readable path (wmm.simulation.simulate.ClosedLoop).

One right-hand side is two Pinocchio calls, ``crba`` (Convention.WORLD: M, the joint Jacobians
and placements) and ``rnea`` on a gravity-free copy of the model (h₀ = M Ṡ v + C q̇), and two
kernel calls (``prepare``, ``rate``); one sample is one ``computeAllTerms`` (M, C q̇ + G, G,
Jacobians, placements) and one kernel call (``record``, which also prepares the next sample).
Pinocchio's buffers (``data.M``, ``data.J``, the placements) are read as live views, set up
once. With the obstacle controller one more call, after ``crba`` or ``computeAllTerms``, forms
u_ext (and at a sample its potential) from those same buffers
(wmm.simulation.obstacle_kernel) when the robot's bodies are primitive shapes; a state where a
pair touches or penetrates, or a robot with a mesh body, takes the controller's readable
``obstacle_force`` (coal) instead.

The kernels are called through their compiled entry points, skipping numba's per-call type
dispatch (every argument is a buffer of fixed type made here, y is made C-contiguous float64
of the right size first). Compiled code is cached on disk (numba ``cache=True``): the first
run on a machine compiles it (8–14 s on the project's shared 2-core machine), later runs load
it (~0.2 s).
"""

from __future__ import annotations

import sys
from dataclasses import fields
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import pinocchio as pin

from wmm.compiled_call import entry_point
from wmm.control.apf import APFController
from wmm.control.controller import Controller
from wmm.model.robot import Robot, Terms
from wmm.model.terms import LazyTerms
from wmm.simulation import kernel

if TYPE_CHECKING:
    from wmm.control.obstacle_apf import ObstacleAPFController
    from wmm.simulation.obstacle_kernel import ObstacleTerms

_crba, _rnea, _all_terms = pin.crba, pin.rnea, pin.computeAllTerms
_FLOAT = np.dtype(np.float64)
_STRIDE = (8,)


KERNEL_OPTIONS = frozenset({"goal", "K", "KD", "joint_damping", "posture_gain",
                            "posture_reference", "posture_joints"})
"""The APFController fields the kernel implements; a law using any other option (one set away
from its default) runs on the readable path."""


def _kernel_knows(law: APFController) -> bool:
    """Every option the law uses is one the kernel implements."""
    for field in fields(law):
        value = getattr(law, field.name)
        unset = value is field.default or (np.isscalar(value) and value == field.default)
        if field.name not in KERNEL_OPTIONS and not unset:
            return False
    return True


def compiled_loop(robot: Robot, controller: Controller) -> CompiledLoop | None:
    """The compiled closed loop for this controller, or None if the kernel does not know it
    (or the robot's base: it knows the differential drive)."""
    if robot.base_kind != "differential":
        return None
    if type(controller) is APFController:
        return CompiledLoop(robot, controller) if _kernel_knows(controller) else None
    # an obstacle controller's module is loaded already (it pulls in coal: not imported here)
    obstacle_apf = sys.modules.get("wmm.control.obstacle_apf")
    if obstacle_apf is not None and type(controller) is obstacle_apf.ObstacleAPFController:
        avoiding = cast("ObstacleAPFController", controller)
        if type(avoiding.apf) is APFController and _kernel_knows(avoiding.apf):
            return CompiledLoop(robot, avoiding.apf, avoiding)
    return None


class _Packing:
    """The flat ``consts`` and ``index`` arrays of wmm.simulation.kernel."""

    def __init__(self, sizes: list[int]):
        self.floats: list[np.ndarray] = []
        self.index = np.zeros(kernel.SLOTS, dtype=np.int64)
        self.index[:len(sizes)] = sizes
        self.lists: list[tuple[int, np.ndarray]] = []
        self._used = 0

    def put(self, slot: int, values: Any) -> None:
        values = np.asarray(values, dtype=float).ravel()
        self.index[slot] = self._used
        self.floats.append(values)
        self._used += len(values)

    def put_indices(self, slot: int, values: Any) -> None:
        self.lists.append((slot, np.asarray(values, dtype=np.int64)))

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        index = [self.index]
        used = kernel.SLOTS
        for slot, values in self.lists:
            self.index[slot] = used
            index.append(values)
            used += len(values)
        return np.concatenate(self.floats), np.concatenate(index)


def _support_mask(model: pin.Model, joint: int) -> np.ndarray:
    """1 for the velocity coordinates of the joints supporting ``joint``, else 0."""
    mask = np.zeros(model.nv)
    for j in model.supports[joint]:
        if j > 0:
            start = model.joints[j].idx_v
            mask[start:start + model.joints[j].nv] = 1.0
    return mask


class CompiledLoop:
    """The closed-loop right-hand side y ↦ ẏ on the kernel, counting its evaluations; also
    each sample's records (``record``)."""

    path = "compiled"

    def __init__(self, robot: Robot, apf: APFController,
                 obstacles: ObstacleAPFController | None = None):
        self.robot, self.apf, self.obstacles = robot, apf, obstacles
        self.evaluations = 0
        model = robot.model
        nq, nv, nr = robot.nq, robot.nv, robot.n_reduced
        self._nq, self._nr, self._size = nq, nr, nq + nr
        self._data = model.createData()
        self._free = model.copy()
        self._free.gravity = pin.Motion.Zero()
        self._free_data = self._free.createData()
        self.consts, self.index = self._pack(robot, apf)
        start = self.index[kernel.UEXT]
        self._extra_force = self.consts[start:start + nr]
        self._extra_potential = self.consts[self.index[kernel.PHIEXT]:][:1]
        self._state = np.zeros(kernel.state_size(nq, nv, nr, robot.n_constraints))
        self._q = self._state[:nq]  # the parts of kernel._offsets: y, q̇, Ṡ v, ...
        self._qdot = self._state[nq + nr:nq + nr + nv]
        self._drift = self._state[nq + nr + nv:nq + nr + 2 * nv]
        self._S = self._state[nq + nr + 2 * nv:nq + nr + 2 * nv + nv * nr].reshape(nv, nr)
        data, ee_joint = self._data, model.frames[robot.ee_id].parentJoint
        wheel_joints = [model.frames[i].parentJoint for i in robot.wheel_ids]
        # Pinocchio's buffers filled once at y = 0: the entry points below compile (or load)
        # on valid input
        pin.computeAllTerms(model, data, self._q, self._qdot)
        pin.rnea(self._free, self._free_data, self._q, self._qdot, self._drift)
        self._M, self._J = data.M, data.J
        placement = data.oMi[ee_joint]
        self._R, self._p = placement.rotation, placement.translation
        self._wheels = [array for j in wheel_joints
                        for array in (data.oMi[j].rotation, data.oMi[j].translation)]
        self._h0, self._G, self._bias = self._free_data.tau, data.g, data.nle
        self._shape = (self._size,)
        self._prepare_state = entry_point(kernel.prepare, np.zeros(self._size), self.consts,
                                           self.index, self._state)
        self._crba_args = (model, data, self._q, pin.Convention.WORLD)
        self._rnea_args = (self._free, self._free_data, self._q, self._qdot, self._drift)
        self._rate_args = (self._M, self._J, self._R, self._p, self._h0, self.consts,
                           self.index, self._state)
        self._rate = entry_point(kernel.rate, *self._rate_args, np.empty(self._size))
        self._record = entry_point(kernel.record, self._M, self._J, self._G, self._bias,
                                    self._R, self._p, *self._wheels, self.consts, self.index,
                                    self._state, np.zeros((1, self._size)),
                                    np.zeros((1, self.record_width)), 0, 1)
        self._obstacle_terms: ObstacleTerms | None = None
        if obstacles is not None and obstacles.distances.compiled:
            from wmm.simulation.obstacle_kernel import ObstacleTerms, obstacle_terms

            self._obstacle_terms = ObstacleTerms(
                obstacles.distances, obstacles.firas.eta, obstacles.firas.rho0,
                obstacles.vortex_gain, data, self._S, self.consts,
                int(self.index[kernel.UEXT]), int(self.index[kernel.PHIEXT]))
            self._obstacle_call = entry_point(obstacle_terms,
                                              *self._obstacle_terms.arguments(0.0, True))

    @staticmethod
    def _pack(robot: Robot, apf: APFController) -> tuple[np.ndarray, np.ndarray]:
        model, nv, nr = robot.model, robot.nv, robot.n_reduced
        n_posture = nr - 2
        packing = _Packing([robot.nq, nv, nr, robot.n_constraints, n_posture])
        packing.put(kernel.S0, robot.null_space(np.zeros(robot.nq)))  # base block: per call
        packing.put(kernel.OFFSET, robot.axle.offset)
        ee = model.frames[robot.ee_id]
        packing.put(kernel.EE, ee.placement.translation)
        packing.put(kernel.EE_MASK, _support_mask(model, ee.parentJoint))
        packing.put(kernel.GOAL, apf.goal)
        packing.put(kernel.K, apf.K)
        packing.put(kernel.KD, apf.KD)
        packing.put(kernel.DAMP, np.zeros((nr, nr)) if apf.joint_damping is None
                    else apf.joint_damping)
        if apf.posture_gain is None:
            packing.put(kernel.KP, np.zeros((n_posture, n_posture)))
            packing.put(kernel.REF, np.zeros(n_posture))
            packing.put_indices(kernel.POSTURE, robot.arm_indices)
        else:
            packing.put(kernel.KP, apf.posture_gain)
            packing.put(kernel.REF, apf.posture_reference)
            packing.put_indices(kernel.POSTURE, apf.posture_joints)
        packing.put(kernel.UEXT, np.zeros(nr))
        packing.put(kernel.PHIEXT, [0.0])
        packing.put(kernel.BINV, robot.reduced_input_inverse)
        signs = robot.wheel_signs or (0.0, 0.0)
        wheel_frames = [model.frames[i].placement.translation for i in robot.wheel_ids]
        packing.put(kernel.WHEEL, [robot.axle.wheel_radius, robot.axle.half_track, *signs,
                                   *np.concatenate(wheel_frames)])
        packing.put(kernel.WHEEL_MASK, [_support_mask(model, model.frames[i].parentJoint)
                                        for i in robot.wheel_ids])
        packing.put_indices(kernel.WHEEL_INDEX, robot.wheel_indices)
        packing.put_indices(kernel.ARM_INDEX, robot.arm_indices)
        return packing.arrays()

    def _prepare(self, y: Any) -> np.ndarray:
        """Copy y into the state buffer with q̇ = S v and Ṡ v (y first made a C-contiguous
        float64 vector of the right size: the entry point does not check)."""
        if not (type(y) is np.ndarray and y.dtype is _FLOAT and y.strides == _STRIDE):
            y = np.ascontiguousarray(y, dtype=_FLOAT)
        if y.shape != self._shape:
            raise ValueError(f"the state must have {self._size} values, got shape {y.shape}")
        self._prepare_state(y, self.consts, self.index, self._state)
        return y

    def _set_obstacle_terms(self, t: float, y: np.ndarray, potential: bool) -> None:
        """u_ext (and with ``potential`` its potential) at (y, t), after the kinematics at y
        (``crba`` or ``computeAllTerms``): compiled (wmm.simulation.obstacle_kernel), or
        the readable path when a pair touches or penetrates (coal's numbers)."""
        assert self.obstacles is not None
        terms = self._obstacle_terms
        if terms is None or self._obstacle_call(*terms.arguments(t, potential)):
            q = y[:self._nq]
            self._extra_force[:] = self.obstacles.obstacle_force(q, t, self._nr)
            if potential:
                self._extra_potential[0] = self.obstacles.obstacle_potential(q, t)

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        self.evaluations += 1
        y = self._prepare(y)
        _crba(*self._crba_args)
        if self.obstacles is not None:
            self._set_obstacle_terms(t, y, False)
        _rnea(*self._rnea_args)
        out = np.empty(self._size)
        self._rate(*self._rate_args, out)
        return out

    @property
    def record_width(self) -> int:
        """The length of one row of records (``record``, ``split``)."""
        return 9 + self._nr + self.robot.n_constraints

    def record(self, times: np.ndarray, states: np.ndarray, table: np.ndarray,
               start: int) -> None:
        """The records of ``split`` at states[start + j] (time times[j]) into
        table[start + j], j < len(times) (``states``: C-contiguous float64 rows y; ``table``:
        C-contiguous, record_width columns, as many rows)."""
        n, rows = len(times), len(states)
        for name, array, shape in (("states", states, (rows, self._size)),
                                   ("table", table, (rows, self.record_width))):
            if not (type(array) is np.ndarray and array.dtype is _FLOAT
                    and array.flags.c_contiguous and array.shape == shape):
                raise ValueError(f"the {name} must be a C-contiguous float64 array of shape "
                                 f"{shape}")
        if not 0 <= start <= rows - n:
            raise IndexError(f"samples {start} to {start + n - 1} out of the {rows} rows")
        if n == 0:
            return
        model, data, q, qdot, obstacles = (self.robot.model, self._data, self._q, self._qdot,
                                           self.obstacles)
        consts, index, state, record = self.consts, self.index, self._state, self._record
        fixed = (self._M, self._J, self._G, self._bias, self._R, self._p, *self._wheels, consts,
                 index, state, states, table)
        stop = start + n
        self._prepare_state(states[start], consts, index, state)
        for j in range(start, stop):
            _all_terms(model, data, q, qdot)
            if obstacles is not None:
                self._set_obstacle_terms(float(times[j - start]), states[j], True)
            record(*fixed, j, stop)

    def state_terms(self, t: float, y: np.ndarray) -> Terms:
        """The readable terms at y (Robot.terms, computed at the first read of a field other
        than q, v, t: LazyTerms), for recorders other than the kernel's."""
        return LazyTerms(self.robot, y[:self._nq], y[self._nq:], t)

    def split(self, table: np.ndarray) -> dict[str, np.ndarray]:
        """The named records from rows made by ``record`` (λ a vector per sample for m = 1)."""
        nr, m = self._nr, self.robot.n_constraints
        lam = table[:, 9 + nr:9 + nr + m]
        return {"X": table[:, :4], "tau": table[:, 4:4 + nr], "V": table[:, 4 + nr],
                "detJ": table[:, 5 + nr], "residual": table[:, 6 + nr],
                "wheel_speed": table[:, 7 + nr:9 + nr], "lam": lam[:, 0] if m == 1 else lam}
