"""``wmm check``: Pinocchio on a URDF against the paper's closed forms and the SymPy derivation.

For the matrices of eq. (9) and the kinematics — M, C (the paper's V_m), G, S (eq. 3), J (eq. 7), B
— it prints max |Pinocchio − reference| with three references: the symbolic model
(:mod:`wmm.verification.symbolic`, needs SymPy), the corrected paper and the paper as printed
(:mod:`wmm.verification.paper`). Then, for each of the four models, the properties the paper relies
on:

* M symmetric positive definite: the smallest eigenvalue of M;
* Ṁ − 2C skew-symmetric (property 2 of §3): max |N + Nᵀ|, N = Ṁ − 2C;
* A S = 0 (eq. 3): max |A S|.

Ṁ is exact everywhere: Pinocchio's from its analytic RNEA derivatives, Ṁ e_j = ∂(RNEA(q, 0, e_j)
− G)/∂q · q̇; the paper's by complex step along q̇ (its closed forms are analytic); the
symbolic one by differentiation. The states are (q, q̇) from ``--q/--qd`` (default: the
paper's start configuration q_s, X_s = [1, 0, 3.732, 0°] with θ1 = 0, and q̇ = S(q_s) [0.5, 0.2,
0.3, 0.1]) or ``--random N`` states within the joint limits with q̇ = S(q) v, v ∈ [−1, 1]⁴.

The paper's symbols. For the bundled URDF they are ``robot.params`` (urdf/paper_wmm.toml, from
which the URDF is generated). For ``--urdf FILE`` they are read off the URDF by
:func:`paper_symbols` — masses, centre-of-mass offsets, the vertical moments, l1 and l2 from
the joint and end-effector placements, d, r and R from the wheel frames — and every assumption
of the paper's model the URDF breaks is listed (then no choice of symbols can match, and the
table shows by how much). ``--paper-params`` uses the toml's values instead, to test whether a
URDF is the paper's robot. Joint axes are not inspected: their effect shows in the table.

Exit code 0 when Pinocchio matches the symbolic and the corrected models to :data:`TOLERANCE`
and has the three properties, 1 when not, 2 on bad input (wmm.errors.InputError).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Mapping

import numpy as np
import pinocchio as pin

from wmm.errors import InputError, shown
from wmm.model.base import DiffDriveBase
from wmm.model.params import SYMBOLS, load_parameters
from wmm.model.robot import Robot, load_paper_robot
from wmm.scenario.scenario import PAPER_START, PAPER_START_FIXED
from wmm.verification import paper as paper

TOLERANCE = 1e-9
MATRICES = ("M", "C", "G", "S", "J", "B")
REFERENCES = ("symbolic", "corrected", "as printed")
START_REDUCED_VELOCITY = (0.5, 0.2, 0.3, 0.1)
_COMPLEX_STEP = 1e-30

Evaluation = dict[str, np.ndarray]
Model = Callable[[np.ndarray, np.ndarray], Evaluation]
"""(q, q̇) ↦ the matrices M C G S J B, and Ṁ ("Mdot") and A."""


def mass_matrix_rate(robot: Robot, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """Ṁ(q, q̇) from Pinocchio's analytic RNEA derivatives (column j: ∂(M e_j)/∂q · q̇)."""
    zero = np.zeros(robot.nv)
    gravity_jacobian = pin.computeRNEADerivatives(robot.model, robot.data, q, zero, zero)[0].copy()
    return np.column_stack([
        (pin.computeRNEADerivatives(robot.model, robot.data, q, zero, e)[0] - gravity_jacobian)
        @ qdot for e in np.eye(robot.nv)])


def pinocchio_model(robot: Robot) -> Model:
    def evaluate(q: np.ndarray, qdot: np.ndarray) -> Evaluation:
        return {"M": robot.mass_matrix(q), "C": robot.coriolis_matrix(q, qdot),
                "G": robot.gravity(q), "S": robot.null_space(q), "J": robot.task_jacobian(q),
                "B": robot.input_matrix(q), "Mdot": mass_matrix_rate(robot, q, qdot),
                "A": robot.constraint_matrix(q)}
    return evaluate


def paper_model(params: Mapping[str, float], printed: bool) -> Model:
    def evaluate(q: np.ndarray, qdot: np.ndarray) -> Evaluation:
        shifted = q + 1j * _COMPLEX_STEP * qdot
        return {"M": paper.mass_matrix(q, params, printed),
                "C": paper.coriolis_matrix(q, qdot, params, printed),
                "G": paper.gravity(q, params, printed),
                "S": paper.selection_matrix(q, params, printed),
                "J": paper.task_jacobian(q, params, printed),
                "B": paper.input_matrix(q, params, printed),
                "Mdot": np.imag(paper.mass_matrix(shifted, params, printed)) / _COMPLEX_STEP,
                "A": paper.constraint_matrix(q, params, printed)}
    return evaluate


def symbolic_reference(params: Mapping[str, float]) -> Model | None:
    """The SymPy model, or None when SymPy is not installed."""
    try:
        from wmm.verification.symbolic import symbolic_model
    except ImportError:
        return None
    model = symbolic_model()

    def evaluate(q: np.ndarray, qdot: np.ndarray) -> Evaluation:
        return {"M": model.mass_matrix(q, params), "C": model.coriolis_matrix(q, qdot, params),
                "G": model.gravity(q, params), "S": model.selection_matrix(q, params),
                "J": model.task_jacobian(q, params), "B": model.input_matrix(q, params),
                "Mdot": model.mass_matrix_dot(q, qdot, params),
                "A": model.constraint_matrix(q, params)}
    return evaluate


def paper_symbols(robot: Robot) -> tuple[dict[str, float], list[str]]:
    """The paper's symbols read off a URDF with the paper's joints, and the assumptions it breaks.

    Bodies of the joints phi, theta1, theta2 (Pinocchio joints 3, 4, 5, in their joint frames):
    m0, m1, m2 their masses; J0, J1 the vertical moments of the platform and link 1 about their
    centres of mass; J2 link 2's moment about the θ2 axis; r1 the height of link 1's centre of
    mass, r2 link 2's along its x axis; l1 the height of joint 2, l2 the x offset of the end
    effector. d, r, R, g: ``robot.params`` (from the wheel frames and the gravity vector).
    """
    model = robot.model
    if robot.nq != 5 or model.frames[robot.ee_id].parentJoint != 5:
        raise InputError("wmm check compares with the paper's robot: the URDF needs 5 joints "
                         "(x, y, phi, theta1, theta2) and the end effector on theta2's body")
    platform, link1, link2 = (model.inertias[i] for i in (3, 4, 5))
    joint2 = model.jointPlacements[5].translation
    ee = model.frames[robot.ee_id].placement.translation
    J2 = float(link2.inertia[1, 1])
    symbols = {"m0": platform.mass, "m1": link1.mass, "m2": link2.mass,
               "l1": joint2[2], "l2": ee[0], "r1": link1.lever[2], "r2": link2.lever[0],
               "J0": platform.inertia[2, 2], "J1": link1.inertia[2, 2], "J2": J2}
    assumptions = {
        "the platform's centre of mass is on the yaw axis": platform.lever[:2],
        "link 1's centre of mass is on its axis": link1.lever[:2],
        "link 2's centre of mass is on the line from joint 2 to the end effector": link2.lever[1:],
        "joint 2 is on link 1's axis": joint2[:2],
        "the end effector is on link 2's x axis": ee[1:],
        "the platform's and link 1's vertical axes are principal axes":
            np.concatenate((platform.inertia[:2, 2], link1.inertia[:2, 2])),
        "link 2's inertia is isotropic, J2 I3 (J2 taken about the θ2 axis)":
            link2.inertia - J2 * np.eye(3),
    }
    broken = [text for text, values in assumptions.items() if np.max(np.abs(values)) > 1e-12]
    return {**robot.params, **{k: float(v) for k, v in symbols.items()}}, broken


def _numbers(flag: str, values: list[float] | None, size: int) -> np.ndarray | None:
    if values is None:
        return None
    array = np.array(values, dtype=float)
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise InputError(f"{flag} needs {size} finite numbers, got {shown(values)}")
    return array


def _angle_scale(robot: Robot) -> np.ndarray:
    """Per coordinate: 180/π for angles (the command line speaks degrees), 1 for lengths."""
    return np.array([math.degrees(1.0) if robot.is_revolute(name) else 1.0
                     for name in robot.joint_names])


def _states(robot: Robot, args: argparse.Namespace) -> list[tuple[np.ndarray, np.ndarray]]:
    if args.random is not None:
        if args.random < 1 or args.qd is not None:
            raise InputError("--random needs N >= 1 and excludes --q/--qd")
        rng = np.random.default_rng(args.seed)
        states = []
        for _ in range(args.random):
            sample = robot.random_configuration(rng)
            states.append((sample, robot.null_space(sample)
                           @ rng.uniform(-1.0, 1.0, robot.n_reduced)))
        return states
    degrees = _angle_scale(robot)
    q = _numbers("--q", args.q, robot.nq)
    qdot = _numbers("--qd", args.qd, robot.nv)
    q = None if q is None else q / degrees
    qdot = None if qdot is None else qdot / degrees
    if q is None:
        start = np.array([*PAPER_START[:3], math.radians(PAPER_START[3])])
        q = robot.inverse_task(start, PAPER_START_FIXED)
    if qdot is None:
        qdot = robot.null_space(q) @ np.array(START_REDUCED_VELOCITY)
    return [(q, qdot)]


def _properties(evaluation: Evaluation) -> np.ndarray:
    """[min eig M, max |N + Nᵀ| with N = Ṁ − 2C, max |A S|]."""
    N = evaluation["Mdot"] - 2.0 * evaluation["C"]
    return np.array([np.linalg.eigvalsh(evaluation["M"]).min(), np.max(np.abs(N + N.T)),
                     np.max(np.abs(evaluation["A"] @ evaluation["S"]))])


def _worst_properties(rows: list[np.ndarray]) -> np.ndarray:
    """Over the states: the smallest eigenvalue, the largest asymmetry and |A S|."""
    table = np.array(rows)
    return np.array([table[:, 0].min(), table[:, 1].max(), table[:, 2].max()])


def _cell(value: float | None) -> str:
    return f"{'n/a':>12}" if value is None else f"{value:12.2e}"


def _robot_and_symbols(args: argparse.Namespace) -> tuple[Robot, dict[str, float], list[str], str]:
    """The robot, the paper's symbols to compare with, the broken assumptions, their source."""
    if args.urdf is None:
        if args.paper_params or args.wheel_radius is not None:
            raise InputError("--paper-params and --wheel-radius need --urdf")
        robot = load_paper_robot()
        return robot, dict(robot.params), [], "robot.params (urdf/paper_wmm.toml)"
    toml = load_parameters().values()
    radius = toml["r"] if args.wheel_radius is None else args.wheel_radius
    robot = Robot.from_urdf(args.urdf, DiffDriveBase(wheel_radius=radius), args.ee)
    symbols, broken = paper_symbols(robot)
    if args.paper_params:
        return robot, toml, broken, "the paper's (urdf/paper_wmm.toml), --paper-params"
    return robot, symbols, broken, "read off the URDF"


def run_check(args: argparse.Namespace) -> int:
    """``wmm check``: print the comparison table; 0 if Pinocchio passes, 1 if not."""
    robot, params, broken, source = _robot_and_symbols(args)
    states = _states(robot, args)
    models: dict[str, Model | None] = {
        "Pinocchio": pinocchio_model(robot), "symbolic": symbolic_reference(params),
        "corrected": paper_model(params, printed=False),
        "as printed": paper_model(params, printed=True)}
    available = {name: model for name, model in models.items() if model is not None}
    errors = {(m, r): 0.0 for m in MATRICES for r in REFERENCES if r in available}
    rows: dict[str, list[np.ndarray]] = {name: [] for name in available}
    for q, qdot in states:
        values = {name: model(q, qdot) for name, model in available.items()}
        for name, evaluation in values.items():
            rows[name].append(_properties(evaluation))
        for m, r in errors:
            error = float(np.max(np.abs(values["Pinocchio"][m] - values[r][m])))
            errors[m, r] = max(errors[m, r], error)
    properties = {name: _worst_properties(rows[name]) for name in available}

    print(f"wmm check: {args.urdf or robot.urdf_path}; paper symbols {source}; "
          f"{len(states)} state(s)")
    if len(states) == 1:
        degrees = _angle_scale(robot)
        print(f"  q  = {np.round(states[0][0] * degrees, 6).tolist()}  (m, deg)")
        print(f"  q̇  = {np.round(states[0][1] * degrees, 6).tolist()}  (m/s, deg/s)")
    print("  symbols: " + ", ".join(f"{k}={params[k]:.6g}" for k in SYMBOLS))
    for text in broken:
        print(f"  the URDF breaks the paper's assumption: {text}")
    if models["symbolic"] is None:
        print("  symbolic: n/a, SymPy is not installed (pip install sympy)")
    print(f"\n{'max |Pinocchio - reference|':<30}" + "".join(f"{r:>12}" for r in REFERENCES))
    for m in MATRICES:
        print(f"  {m:<28}" + "".join(_cell(errors.get((m, r))) for r in REFERENCES))
    print(f"\n{'property':<30}" + "".join(f"{name:>12}" for name in models))
    labels = ("min eig M (SPD if > 0)", "max |N + N^T|, N = Mdot - 2C", "max |A S|")
    for k, label in enumerate(labels):
        print(f"  {label:<28}" + "".join(
            _cell(properties[name][k] if name in properties else None) for name in models))
    pinocchio = properties["Pinocchio"]
    holds = pinocchio[0] > 0 and max(pinocchio[1:]) <= TOLERANCE
    agrees = all(errors[m, r] <= TOLERANCE for m, r in errors if r != "as printed")
    against = ("the symbolic and corrected paper models" if "symbolic" in available
               else "the corrected paper model")
    verdict = f"agrees with {against}" if agrees else f"DISAGREES with {against}"
    print(f"\nPinocchio {verdict} (tolerance {TOLERANCE:g}); its properties "
          f"{'hold' if holds else 'FAIL'}.")
    if "symbolic" not in available:
        print("Skipped: the comparison with the independent SymPy derivation (M, C, G, S, J, B "
              "and the properties of the symbolic model); install sympy to run it.")
    return 0 if agrees and holds else 1
