"""A wheeled mobile manipulator: a URDF on a differential-drive base, dynamics from Pinocchio.

Generalized coordinates q = [x, y, φ, arm joints] (n of them), one rolling constraint (m = 1)
and reduced velocities v = [v1, v2, arm rates] (n − 1), q̇ = S(q) v (eq. 2–4; see
:mod:`wmm.model.base`). With wheels as joints, q also holds the two wheel angles and A(q) has two
more rows, one rolling constraint per wheel (m = 3); v is the same, of size n − m. The
equations of motion (eq. 9)::

    M(q) q̈ + C(q, q̇) q̇ + G(q) = B(q) τ − Aᵀ(q) λ

with M from CRBA, C from Pinocchio's Coriolis matrix (Ṁ − 2C skew), G from RNEA. The task is
X = [x_A, y_A, z_A, φ] (eq. 5), the end-effector position and the heading, with Ẋ = J(q) v
(eq. 7), J = J_full(q) S(q) built from Pinocchio's frame Jacobian.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any, cast

import numpy as np
import pinocchio as pin

from wmm.errors import InputError, shown
from wmm.files.data import data_dir
from wmm.files.paths import given_path
from wmm.model.base import AxleGeometry, DiffDriveBase
from wmm.model.base_layout import (
    axle_geometry,
    check_base_joints,
    floor_height,
    is_revolute,
    wheel_joint_axes,
)
from wmm.model.inverse_task import inverse_task
from wmm.model.omni_base import OmniBase
from wmm.model.params import load_parameters
from wmm.model.support import Support, find_support, wheel_support
from wmm.model.terms import Terms

_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_YAW = 2
"""Index of φ in q (and of φ̇ in q̇)."""
_Motion = tuple[np.ndarray, np.ndarray, np.ndarray]
"""S(q), q̇ = S v and Ṡ v (Robot._base_motion)."""
_FLOAT = np.dtype(np.float64)
"""The dtype of the arrays Robot.terms takes unchecked: numpy's own instance, that of its new
float arrays (another instance, e.g. an unpickled array's, takes the ``_vector`` path)."""


class Robot:
    """A wheeled mobile manipulator loaded from a URDF plus a description of its base.

    Every method takes q (n values), v (n − m) and q̇ (n) as numpy arrays or lists; a wrong
    size is an :class:`~wmm.errors.InputError`. Angles are in radians (README, "Units").
    """

    def __init__(self, model: pin.Model, base: DiffDriveBase | OmniBase, ee_frame: str,
                 visual_model: pin.GeometryModel | None = None,
                 collision_model: pin.GeometryModel | None = None,
                 params: Mapping[str, float] | None = None, urdf_path: Path | None = None):
        self.model = model
        self.data = model.createData()
        self.centroidal_data = model.createData()
        """computeCentroidalMapTimeVariation's own Data: in Pinocchio 4.1 it returns a wrong
        Ȧ_G on a Data where the centre of mass's velocity was computed before (data.vcom[0]
        not zero: centerOfMass with q̇, computeAllTerms, computeCentroidalMomentum*)."""
        self.visual_model = visual_model
        self.collision_model = collision_model
        self.urdf_path = urdf_path
        self.notes: tuple[str, ...] = ()
        """What loading found (wheel radius, locked joints, missing meshes, ...)."""
        self.name = urdf_path.stem if urdf_path else str(model.name)
        """The description's (else the URDF's) file name without extension."""
        self.default_scenario: str | None = None
        """The description's default scenario (a bundled name or a path); None: the paper's."""
        self.support: Support | None = None
        """The ground contacts (wmm.model.support); set by from_urdf / from_config."""
        self.base = base
        check_base_joints(model, base)
        if not model.existFrame(ee_frame):
            raise InputError(f"unknown end-effector frame {shown(ee_frame)}")
        self.ee_frame = ee_frame
        self.ee_id = model.getFrameId(ee_frame)
        self.wheel_ids = tuple(self._frame_id(name, "wheel") for name in base.wheel_frames)
        self.axle: Any = self._base_geometry()
        """The base's constraint geometry: S's base block, Ṡ, Sᵀ B's wheel block
        (wmm.model.base.AxleGeometry; wmm.model.omni_base.OmniGeometry)."""
        self.wheel_indices, self.wheel_signs = wheel_joint_axes(model, self.data, base,
                                                                self.wheel_ids)
        """Positions of ψ_r, ψ_l in q and the signs σ_w of their axes along e_l (wmm.model.base);
        empty for massless wheels."""
        self.floor_height = floor_height(model, self.wheel_ids, self.axle.wheel_radius)
        """The floor's z in world coordinates (the wheel contacts): 0 for a description's robot
        whose planar base wmm added; z_A = X[2] is measured from z = 0 (wmm.model.description)."""
        self.arm_indices = tuple(i for i in range(3, self.nv) if i not in self.wheel_indices)
        """Positions in q of the joints driven directly: θ = q[arm_indices], θ̇ = v[2:]."""
        self._null_space_template = self._constant_null_space_rows()
        self._ee_position = self.data.oMf[self.ee_id].translation
        """A live view of the end-effector frame's position in ``data`` (Pinocchio writes it in
        place)."""
        self._constraint_cache: tuple[bytes, tuple[np.ndarray, np.ndarray]] | None = None
        self._reduced_input = self._reduced_input_matrix()
        self._reduced_input_inverse = (
            np.linalg.inv(self._reduced_input) if self.n_inputs == self.n_reduced
            else np.linalg.pinv(self._reduced_input))  # more wheels than base velocities
        self._reduced_input_inverse.flags.writeable = False
        self._reduced_input.flags.writeable = False
        derived = {**self._base_params(), "g": float(np.linalg.norm(model.gravity.linear))}
        self.params: Mapping[str, float] = MappingProxyType({**derived, **(params or {})})

    @property
    def base_kind(self) -> str:
        """The base's kind (a description's ``[base] kind``)."""
        return str(getattr(self.base, "kind", "differential"))

    base_columns = 2
    """The base's reduced velocities at the head of v: v1, v2 (φ̇ = v[base_columns − 1])."""
    base_velocity_names: tuple[str, ...] = ("v1", "v2")
    """Their names (result columns)."""

    def _base_geometry(self) -> Any:
        return axle_geometry(self.model, self.data, cast(DiffDriveBase, self.base),
                             self.wheel_ids)

    def _base_params(self) -> dict[str, float]:
        return {"d": -self.axle.offset[0], "r": self.axle.wheel_radius,
                "R": 2 * self.axle.half_track}

    @property
    def wheel_names(self) -> tuple[str, ...]:
        """The driven wheels, in the order of τ's first entries (τ_r, τ_l)."""
        return ("r", "l")

    def __repr__(self) -> str:
        wheels = "wheel joints" if self.wheel_indices else "massless wheels"
        kind = "skid steer" if self.base_kind == "skid_steer" else "differential drive"
        return (f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, n_reduced={self.n_reduced}, "
                f"base={kind} (r={self.axle.wheel_radius:g} m, "
                f"track={2 * self.axle.half_track:g} m, {wheels}), ee_frame={self.ee_frame!r})")

    # ---- construction ---------------------------------------------------------------------

    @classmethod
    def from_urdf(cls, path: str | Path, base: DiffDriveBase, ee_frame: str,
                  params: Mapping[str, float] | None = None) -> Robot:
        """Load a URDF, check its inertias, and build the model and its geometries (continuous
        wheel joints of ``base`` as revolute ones, see wmm.model.description.load_urdf)."""
        from wmm.model.description import load_urdf

        urdf = load_urdf(given_path(path, "URDF file"), revolute=base.wheel_joints or ())
        robot = cls(urdf.model, base, ee_frame, urdf.visual, urdf.collision, params, urdf.path)
        robot.notes = (*urdf.notes, robot._find_support(None, urdf.xml))
        return robot

    @classmethod
    def from_config(cls, path: str | Path) -> Robot:
        """A robot from its description TOML (wmm.model.description); ``notes``: what it found."""
        from wmm.model.description import build_model, description_path, log_notes, read_description

        description = read_description(description_path(path))
        built = build_model(description)
        if description.base_kind == "omnidirectional":
            from wmm.model.omni_robot import OmniRobot

            cls = OmniRobot
        robot = cls(built.model, built.base, built.ee_frame, built.visual, built.collision,
                    urdf_path=built.urdf_path)
        from wmm.model.description import parse_xml

        if description.base_kind == "differential":
            support = robot._find_support(description.casters, parse_xml(built.urdf_path))
        elif description.casters is not None:
            raise InputError(f"{path}: base.casters: a {description.base_kind} base stands on "
                             "its wheels alone (casters are for differential drives)")
        else:
            links = tuple(link for side in robot.base.input_wheel_links for link in side)
            robot.support, support = wheel_support(robot.model, robot.base.yaw_joint, links,
                                                   robot.floor_height,
                                                   getattr(robot.axle, "roller_angles", None))
        robot.notes = (*built.notes, robot._geometry_note(), support)
        robot.name, robot.default_scenario = description.source.stem, description.scenario
        log_notes(Path(path), list(robot.notes))
        return robot

    def _geometry_note(self) -> str:
        """What the wheel frames gave (for ``notes``)."""
        return (f"track {self.params['R']:g} m, axle offset {self.axle.offset} m from C "
                "(wheel frames)")

    def _find_support(self, casters: tuple[tuple[float, float], ...] | None,
                      xml: Any) -> str:
        """Set ``support`` from the description's casters, else the URDF's caster links;
        return the note saying which (a differential drive's: its two wheels and the casters)."""
        base = cast(DiffDriveBase, self.base)
        self.support, note = find_support(
            self.model, base.yaw_joint, (base.right_wheel_frame, base.left_wheel_frame),
            self.floor_height, casters, xml)
        return note

    def _frame_id(self, name: str, what: str) -> int:
        if not self.model.existFrame(name):
            raise InputError(f"unknown {what} frame {shown(name)}")
        return self.model.getFrameId(name)

    def _constant_null_space_rows(self) -> np.ndarray:
        """S without its base block: the wheel rows σ_w (v1 ± b v2) / r and the arm identity."""
        S = np.zeros((self.nv, self.n_reduced))
        wheel = self.axle.reduced_wheel_matrix()
        for column, (index, sign) in enumerate(zip(self.wheel_indices, self.wheel_signs,
                                                   strict=True)):
            S[index, :2] = sign * wheel[:, column]
        S[list(self.arm_indices), range(self.base_columns, self.n_reduced)] = 1.0
        return S

    @cached_property
    def _input_template(self) -> np.ndarray:
        """B without its massless wheels' columns: the wheel joints' σ_w and the arm identity."""
        B = np.zeros((self.nv, self.n_reduced))
        if self.wheel_indices:
            B[list(self.wheel_indices), [0, 1]] = self.wheel_signs
        B[list(self.arm_indices), range(2, self.n_reduced)] = 1.0
        return B

    def _reduced_input_matrix(self) -> np.ndarray:
        """Sᵀ B: the base block (the wheel torques on the base velocities) ⊕ I for the arm."""
        wheel = self.axle.reduced_wheel_matrix()
        out = np.zeros((self.n_reduced, wheel.shape[1] + len(self.arm_indices)))
        out[:self.base_columns, :wheel.shape[1]] = wheel
        out[self.base_columns:, wheel.shape[1]:] = np.eye(len(self.arm_indices))
        return out

    @staticmethod
    def _vector(value: Any, size: int, name: str) -> np.ndarray:
        """``value`` as a float vector of ``size`` entries (lists accepted), else InputError."""
        if type(value) is np.ndarray and value.shape == (size,) and value.dtype == np.float64:
            return value  # the simulator's fast path
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{name} must be {size} numbers, got {type(value).__name__}") from None
        if array.shape != (size,):
            raise InputError(f"{name} must have {size} entries, got shape {array.shape}")
        return array

    # ---- sizes and sampling ---------------------------------------------------------------

    @property
    def nq(self) -> int:
        """Number of generalized coordinates n."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of generalized velocities (= n: every joint has one coordinate)."""
        return int(self.model.nv)

    @property
    def n_constraints(self) -> int:
        """m: 1 (the lateral row) for massless wheels, 3 with wheel joints (two rolling rows)."""
        return 1 + len(self.wheel_indices)

    @property
    def n_reduced(self) -> int:
        """n − m: the size of v and of the input τ."""
        return self.nv - self.n_constraints

    @property
    def n_inputs(self) -> int:
        """The size of τ: the driven wheels' torques, then the arm's (n − m for a differential
        drive; n + 1 for four mecanum wheels)."""
        return int(self._reduced_input.shape[1])

    @property
    def joint_names(self) -> list[str]:
        """The names of the joints, in the order of q (mimic joints, which have no coordinate of
        their own, left out)."""
        return [name for name, joint in zip(self.model.names[1:], self.model.joints[1:],
                                            strict=True) if joint.nq > 0]

    @property
    def arm_joint_names(self) -> list[str]:
        """The joints of v[2:] and τ[2:] (the joints after the base, wheel joints left out)."""
        names = self.joint_names
        return [names[i] for i in self.arm_indices]

    def is_revolute(self, joint: str) -> bool:
        """Whether a joint's coordinate is an angle (its values in scenarios are in degrees)."""
        return is_revolute(self.model, joint)

    def random_configuration(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """A configuration drawn uniformly within the joint limits (wheel angles: [−π, π]);
        ``rng`` defaults to a fresh ``np.random.default_rng()``."""
        rng = np.random.default_rng() if rng is None else rng
        lower, upper = self.model.lowerPositionLimit.copy(), self.model.upperPositionLimit.copy()
        lower[list(self.wheel_indices)], upper[list(self.wheel_indices)] = -math.pi, math.pi
        return rng.uniform(lower, upper)

    # ---- constraint ------------------------------------------------------------------------

    def null_space(self, q: np.ndarray) -> np.ndarray:
        """S(q), n × (n − m), spanning the null space of A(q) (eq. 3; wheel rows: wmm.model.base).
        """
        q = self._vector(q, self.nq, "q")
        return self.axle.null_space(q, self._null_space_template.copy())

    def null_space_rate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Ṡ(q, q̇) v, the drift of q̈ = S v̇ + Ṡ v."""
        q = self._vector(q, self.nq, "q")
        v = self._vector(v, self.n_reduced, "v")
        return self.axle.drift(q, v, np.zeros(self.nv))

    def _wheel_jacobians(self, q: np.ndarray) -> list[np.ndarray]:
        """Jacobians (world axes, linear then angular) of the right and left wheel frames at q.
        getFrameJacobian places the frame from its joint's oMi itself (computeJointJacobians
        computes every oMi), so no updateFramePlacements is needed: the same numbers."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        return [pin.getFrameJacobian(model, data, i, _WORLD) for i in self.wheel_ids]

    @cached_property
    def _wheel_rows(self) -> Any:
        """wmm.model.wheel_rows (numba), imported where A or B is first asked for (an import
        statement per call would cost more than the rows)."""
        from wmm.model import wheel_rows

        return wheel_rows

    def constraint_matrix(self, q: np.ndarray) -> np.ndarray:
        """A(q), m × n, from Pinocchio: the lateral velocity of the axle midpoint P (eq. 1–2);
        with wheel joints also each wheel's rolling row e_f · v_w − r e_l · ω_w (wmm.model.base;
        the rows from the wheel Jacobians: wmm.model.wheel_rows)."""
        return self.constraint_and_input(q)[0].copy()

    def constraint_and_input(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A(q) and B(q) (constraint_matrix, input_matrix) read-only, the robot's own and
        shared with the next caller at the same q (no copies: for callers that only read them,
        as a step's residual and its λ records): both from one pass over the wheel Jacobians,
        the last q's kept."""
        q = self._vector(q, self._terms_shapes[0][0], "q")
        key = q.tobytes()
        cached = self._constraint_cache
        if cached is not None and cached[0] == key:
            return cached[1]
        shape, radius, jointed = self._wheel_row_layout
        right, left = self._wheel_jacobians(q)
        A, B = np.empty(shape), self._input_template.copy()
        self._wheel_rows.constraint_and_input(right, left, math.cos(q[_YAW]), math.sin(q[_YAW]),
                                              radius, jointed, A, B)
        A.setflags(write=False)  # read-only (setflags: cheaper than the flags object)
        B.setflags(write=False)
        self._constraint_cache = (key, (A, B))
        return A, B

    @cached_property
    def _wheel_row_layout(self) -> tuple[tuple[int, int], float, bool]:
        """A's shape (m, n), the wheel radius and whether the wheels are joints (their rolling
        rows in A, B's wheel columns constant): constraint_and_input's constants."""
        return (self.n_constraints, self.nv), self.axle.wheel_radius, bool(self.wheel_indices)

    def constraint_matrix_rate(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Ȧ(q, q̇), m × n. A varies only through φ: the lateral row is
        [−sin φ, cos φ, p_x, 0, ...], a rolling row [cos φ, sin φ, −p_wy, 0, ..., −σ_w r, ...]."""
        q = self._vector(q, self.nq, "q")
        qdot = self._vector(qdot, self.nv, "q̇")
        phi, phidot = q[_YAW], qdot[_YAW]
        c, s = math.cos(phi) * phidot, math.sin(phi) * phidot
        rate = np.zeros((self.n_constraints, self.nv))
        rate[0, :2] = -c, -s
        rate[1:, :2] = -s, c
        return rate

    def input_matrix(self, q: np.ndarray) -> np.ndarray:
        """B(q), n × (n − m), for τ = [τ_r, τ_l, arm torques] (eq. 9; see wmm.model.base).

        Massless wheels: a wheel column is the wheel force's J_wᵀ e_f / r (wmm.model.wheel_rows).
        Wheel joints: the constant column σ_w e_ψw (the torque on the wheel joint)."""
        return self.constraint_and_input(q)[1].copy()

    def reduced_input_matrix(self) -> np.ndarray:
        """Sᵀ B: constant for a differential drive (proof in wmm.model.base)."""
        return self._reduced_input.copy()

    @property
    def reduced_input(self) -> np.ndarray:
        """Sᵀ B, computed once (read-only)."""
        return self._reduced_input

    @property
    def reduced_input_inverse(self) -> np.ndarray:
        """(Sᵀ B)⁻¹, computed once (read-only)."""
        return self._reduced_input_inverse

    def wheel_speeds(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """ψ̇_r, ψ̇_l (rad/s), counted positive rolling forward — what a real base is commanded
        with: (v1 ± b v2) / r (with wheel joints: σ_w times the joint velocities)."""
        q_shape, v_shape = self._terms_shapes
        self._vector(q, q_shape[0], "q")
        v = self._vector(v, v_shape[0], "v")
        axle = self.axle
        r, b = axle.wheel_radius, axle.half_track
        v1, v2 = v[:2].tolist()  # Python floats: the same IEEE arithmetic, without numpy's scalars
        return np.array([(v1 + b * v2) / r, (v1 - b * v2) / r])

    # ---- dynamics (Pinocchio) ---------------------------------------------------------------

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), symmetric positive definite (CRBA)."""
        q = self._vector(q, self.nq, "q")
        return pin.crba(self.model, self.data, q).copy()

    def coriolis_matrix(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """C(q, q̇) with Ṁ − 2C skew-symmetric (Pinocchio's computeCoriolisMatrix)."""
        q = self._vector(q, self.nq, "q")
        qdot = self._vector(qdot, self.nv, "q̇")
        return pin.computeCoriolisMatrix(self.model, self.data, q, qdot).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q), the generalized gravity (RNEA at zero velocity and acceleration)."""
        q = self._vector(q, self.nq, "q")
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    # ---- task ------------------------------------------------------------------------------

    def task(self, q: np.ndarray) -> np.ndarray:
        """X = [x_A, y_A, z_A, φ] (eq. 5)."""
        q = self._vector(q, self.nq, "q")
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.append(self.data.oMf[self.ee_id].translation, q[_YAW])

    def task_jacobian_full(self, q: np.ndarray) -> np.ndarray:
        """∂X/∂q, 4 × n: the end effector's linear Jacobian (world axes) and the φ row."""
        q = self._vector(q, self.nq, "q")
        J = np.zeros((4, self.nv))
        J[:3] = pin.computeFrameJacobian(self.model, self.data, q, self.ee_id, _WORLD)[:3]
        J[3, _YAW] = 1.0
        return J

    def task_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J(q) = ∂X/∂q · S(q), with Ẋ = J v (eq. 7)."""
        q = self._vector(q, self.nq, "q")
        return self.task_jacobian_full(q) @ self.null_space(q)

    def task_jacobian_rate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """J̇(q, v) = J̇_full S + J_full Ṡ, J̇_full from Pinocchio's Jacobian time variation."""
        q = self._vector(q, self.nq, "q")
        v = self._vector(v, self.n_reduced, "v")
        S = self.null_space(q)
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, S @ v)
        pin.updateFramePlacements(self.model, self.data)
        Jdot_full = np.zeros((4, self.nv))
        Jdot_full[:3] = pin.getFrameJacobianTimeVariation(self.model, self.data, self.ee_id,
                                                          _WORLD)[:3]
        return Jdot_full @ S + self.task_jacobian_full(q) @ self.null_space_derivative(q, v)

    def null_space_derivative(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Ṡ(q, q̇) = ∂S/∂φ · φ̇ (φ̇ = v2): only the base block of S varies."""
        q = self._vector(q, self.nq, "q")
        v = self._vector(v, self.n_reduced, "v")
        Sdot = np.zeros((self.nv, self.n_reduced))
        Sdot[:2, :2] = self.axle.null_space_derivative(q, v[self.base_columns - 1])
        return Sdot

    def task_drift(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """J̇ v, so that Ẍ = J v̇ + J̇ v: the end effector's classical acceleration at v̇ = 0."""
        q = self._vector(q, self.nq, "q")
        v = self._vector(v, self.n_reduced, "v")
        qdot = self.null_space(q) @ v
        pin.forwardKinematics(self.model, self.data, q, qdot, self.null_space_rate(q, v))
        accel = pin.getFrameClassicalAcceleration(self.model, self.data, self.ee_id, _WORLD)
        return np.append(accel.linear, 0.0)

    def inverse_task(self, X: np.ndarray, fixed: Mapping[str, float],
                     guess: np.ndarray | None = None, tol: float = 1e-12) -> np.ndarray:
        """A configuration q with task(q) = X, given the joints in ``fixed`` (see
        wmm.model.inverse_task: the base position or θ1 is the extra choice)."""
        return inverse_task(self, X, fixed, guess, tol)

    # ---- one pass for the simulator --------------------------------------------------------

    def terms(self, q: np.ndarray, v: np.ndarray) -> Terms:
        """M, h = M Ṡ v + C q̇ + G, X, J, Sᵀ M S and Sᵀ h at (q, v): three Pinocchio calls, no
        differencing, with one compiled call before them for S, q̇ = S v and Ṡ v (on an axle;
        _base_motion) and one after them for the products (wmm.model.terms_kernel). G is a
        fourth call made at its first read (Terms.G, by _gravity_at: only the APF law reads it).

        This is the simulator's hot path: q and v are checked by ``_vector`` only when they are
        not already float vectors of their sizes, S is filled in place from a template, J is
        J_lin S with the constant φ row S[2] (see task_jacobian), and every field is an array
        new at this call, M, h, G those Pinocchio's bindings return (Terms are kept by caches:
        tests/test_terms_kernel.py).
        """
        q_shape, v_shape = self._terms_shapes
        if type(q) is not np.ndarray or q.shape != q_shape or q.dtype is not _FLOAT:
            q = self._vector(q, q_shape[0], "q")
        if type(v) is not np.ndarray or v.shape != v_shape or v.dtype is not _FLOAT:
            v = self._vector(v, v_shape[0], "v")
        S, qdot, drift = self._base_motion(q, v)
        model, data, n = self.model, self.data, v_shape[0]
        M = pin.crba(model, data, q)
        h = pin.rnea(model, data, q, qdot, drift)
        X, J = np.empty(4), np.empty((4, n))
        reduced_mass, reduced_bias = np.empty((n, n)), np.empty(n)
        self._task_and_reduced(S, M, h,
                               pin.computeFrameJacobian(model, data, q, self.ee_id, _WORLD),
                               self._ee_position, q[_YAW], X, J, reduced_mass, reduced_bias)
        return Terms(q, v, S, qdot, M, h, self._gravity_at, X, J, drift, reduced_mass,
                     reduced_bias)

    @cached_property
    def _gravity_at(self) -> Callable[[np.ndarray], np.ndarray]:
        """q ↦ G(q), a new array: computeGeneralizedGravity on a Data of its own (Terms.G's
        lazy read: the robot's Data may hold a later state's kinematics by then; G reads only q,
        so the bits are those of the same call on the robot's Data)."""
        model, data = self.model, self.model.createData()

        def gravity_at(q: np.ndarray) -> np.ndarray:
            return pin.computeGeneralizedGravity(model, data, q)

        return gravity_at

    @cached_property
    def _terms_shapes(self) -> tuple[tuple[int], tuple[int]]:
        """The shapes of q and v (terms' check, without the size properties' calls)."""
        return (self.nq,), (self.n_reduced,)

    @cached_property
    def _base_motion(self) -> Callable[[np.ndarray, np.ndarray], _Motion]:
        """(q, v) ↦ S(q), q̇ = S v and Ṡ v, new arrays: null_space(q), its product and
        null_space_rate(q, v). On an axle (wmm.model.base.AxleGeometry) one compiled call,
        wmm.model.terms_kernel.axle_motion (imported, with numba, at the first terms); on another
        base (wmm.model.omni_base.OmniGeometry) the geometry's own methods."""
        template, nv, axle = self._null_space_template, self.nv, self.axle
        if type(axle) is not AxleGeometry:
            def geometry_motion(q: np.ndarray, v: np.ndarray) -> _Motion:
                S = axle.null_space(q, template.copy())
                return S, S @ v, axle.drift(q, v, np.zeros(nv))

            return geometry_motion
        from wmm.model.terms_kernel import axle_motion

        offset_x, offset_y = axle.offset

        def compiled_motion(q: np.ndarray, v: np.ndarray) -> _Motion:
            S, qdot, drift = template.copy(), np.empty(nv), np.empty(nv)
            axle_motion(q, v, offset_x, offset_y, S, qdot, drift)
            return S, qdot, drift

        return compiled_motion

    @cached_property
    def _task_and_reduced(self) -> Callable[..., None]:
        """wmm.model.terms_kernel.task_and_reduced, imported (with numba) at the first terms."""
        from wmm.model.terms_kernel import task_and_reduced

        return cast(Callable[..., None], task_and_reduced)


def paper_base(params: Mapping[str, float]) -> DiffDriveBase:
    """The base description of the paper's robot (joint and frame names of urdf/paper_wmm.urdf)."""
    return DiffDriveBase(wheel_radius=params["r"])


def load_paper_robot() -> Robot:
    """The paper's robot, from ``urdf/paper_wmm.urdf`` and its parameters ``paper_wmm.toml``."""
    params = load_parameters().values()
    return Robot.from_urdf(data_dir() / "paper_wmm.urdf", paper_base(params), "ee", params)
