"""The KKT form of eq. (9) (wmm.dynamics.kkt) against the reduced form and Newton's law.

Tolerance 1e-9 absolute: q̈ is O(10) and λ is O(100) N at these states, both computed by two
different linear solves of matrices with condition number ~1e3.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from wmm import Robot, load_paper_robot
from wmm.cli import main
from wmm.dynamics.kkt import constrained_dynamics, multiplier
from wmm.dynamics.reduced import configuration_acceleration, reduced_acceleration

TOL = 1e-9
ROBOT = load_paper_robot()


def _states(n: int = 100) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(q, v, τ): q within the joint limits, reduced velocities and torques at random."""
    rng = np.random.default_rng(11)
    return [(ROBOT.random_configuration(rng), rng.uniform(-2.0, 2.0, 4),
             rng.uniform(-50.0, 50.0, 4)) for _ in range(n)]


STATES = _states()


def _reduced_qddot(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    terms = ROBOT.terms(q, v)
    return configuration_acceleration(ROBOT, terms, reduced_acceleration(ROBOT, terms, tau))


def test_kkt_acceleration_equals_reduced_form() -> None:
    for q, v, tau in STATES:
        motion = constrained_dynamics(ROBOT, q, ROBOT.null_space(q) @ v, tau)
        assert np.max(np.abs(motion.qddot - _reduced_qddot(q, v, tau))) <= TOL


def test_kkt_acceleration_satisfies_differentiated_constraint() -> None:
    for q, v, tau in STATES:
        qdot = ROBOT.null_space(q) @ v
        motion = constrained_dynamics(ROBOT, q, qdot, tau)
        second = (ROBOT.constraint_matrix(q) @ motion.qddot
                  + ROBOT.constraint_matrix_rate(q, qdot) @ qdot)
        assert abs(second[0]) <= TOL


def test_multiplier_is_the_residual_of_eq9_along_a_transpose() -> None:
    """B τ − (M q̈ + C q̇ + G) with the reduced q̈ (one RNEA call) is exactly Aᵀ λ."""
    for q, v, tau in STATES:
        qdot = ROBOT.null_space(q) @ v
        qddot = _reduced_qddot(q, v, tau)
        residual = ROBOT.input_matrix(q) @ tau - pin.rnea(ROBOT.model, ROBOT.data, q, qdot, qddot)
        lam = constrained_dynamics(ROBOT, q, qdot, tau).lam
        assert np.max(np.abs(residual - ROBOT.constraint_matrix(q)[0] * lam)) <= TOL


def test_multiplier_is_lateral_force_from_newtons_law() -> None:
    """−λ = m_total e_l · a_com: the wheels push along e_f only, the tyres take the rest."""
    sizes = []
    for q, v, tau in STATES:
        qdot = ROBOT.null_space(q) @ v
        qddot = _reduced_qddot(q, v, tau)
        pin.centerOfMass(ROBOT.model, ROBOT.data, q, qdot, qddot)
        mass = ROBOT.data.mass[0]
        lateral = np.array([-np.sin(q[2]), np.cos(q[2]), 0.0])
        newton = mass * lateral @ ROBOT.data.acom[0]
        lam = constrained_dynamics(ROBOT, q, qdot, tau).lam
        assert abs(lam + newton) <= TOL
        sizes.append(abs(lam))
    assert max(sizes) > 10.0  # not vacuous: the lateral forces are tens of newtons


@pytest.mark.parametrize("name", ["paper", "tiago", "skid_ur5", "tiago_wheels", "rover_panda"])
def test_multiplier_from_terms_equals_kkt_solve(name: str) -> None:
    """``multiplier`` ((A Aᵀ)⁻¹ A f from the Terms and the reduced v̇) against the KKT solve, at
    random states of m = 1 robots (differential drive, skid steer) and m = 3 ones (wheels as
    joints): |Δλ| ≤ 1e-9 · max(1, |λ|) (relative; λ is O(100) N here)."""
    robot = Robot.from_config(name)
    rng = np.random.default_rng(5)
    sizes = []
    for _ in range(40):
        q, v = robot.random_configuration(rng), rng.uniform(-2.0, 2.0, robot.n_reduced)
        tau = rng.uniform(-50.0, 50.0, robot.n_inputs)
        terms = robot.terms(q, v)
        reference = np.atleast_1d(constrained_dynamics(robot, q, terms.qdot, tau).lam)
        lam = multiplier(robot, terms, tau)
        assert isinstance(lam, float) if robot.n_constraints == 1 else lam.shape == (3,)
        scale = max(1.0, float(np.abs(reference).max()))
        assert np.abs(np.atleast_1d(lam) - reference).max() <= 1e-9 * scale
        sizes.append(scale)
    assert max(sizes) > 10.0  # not vacuous: forces of tens of newtons


def test_multiplier_without_constraint_is_empty() -> None:
    """An omnidirectional base (m = 0) has no λ: both forms give an empty array."""
    robot = Robot.from_config("omni_ur5")
    rng = np.random.default_rng(6)
    q, v = robot.random_configuration(rng), rng.uniform(-2.0, 2.0, robot.n_reduced)
    tau = rng.uniform(-50.0, 50.0, robot.n_inputs)
    terms = robot.terms(q, v)
    assert np.asarray(multiplier(robot, terms, tau)).shape == (0,)
    assert np.asarray(constrained_dynamics(robot, q, terms.qdot, tau).lam).shape == (0,)


def test_rigid_straight_motion_needs_no_lateral_force() -> None:
    """Torques that make the robot translate rigidly along its heading (v = [v1, 0, 0, 0],
    v̇ = [a, 0, 0, 0]): every point accelerates along e_f, so λ = 0. A turn needs λ ≠ 0."""
    q = np.array([0.4, -1.0, 0.7, 0.3, 0.2])

    def lam(v: np.ndarray, vdot: np.ndarray) -> float:
        terms = ROBOT.terms(q, v)
        tau = ROBOT.reduced_input_inverse @ (terms.reduced_mass @ vdot + terms.S.T @ terms.h)
        return constrained_dynamics(ROBOT, q, terms.qdot, tau).lam

    assert abs(lam(np.array([1.5, 0.0, 0.0, 0.0]), np.array([0.8, 0.0, 0.0, 0.0]))) <= TOL
    assert abs(lam(np.array([1.5, 0.5, 0.0, 0.0]), np.array([0.8, 0.0, 0.0, 0.0]))) > 1.0


def test_simulate_writes_lam(tmp_path) -> None:
    """`wmm simulate` records λ: results.npz has `lam`, the summary its max |λ|, and the plot."""
    scenario = tmp_path / "short.toml"
    scenario.write_text("[simulation]\nt_final = 2.0\n")
    out = tmp_path / "out"
    assert main(["simulate", str(scenario), "--out", str(out)]) == 0
    arrays = np.load(out / "results.npz")
    lam = arrays["lam"]
    assert lam.shape == arrays["t"].shape
    for k in (0, len(lam) // 2, len(lam) - 1):
        q, v, tau = arrays["q"][k], arrays["v"][k], arrays["tau"][k]
        expected = constrained_dynamics(ROBOT, q, ROBOT.null_space(q) @ v, tau).lam
        assert abs(lam[k] - expected) <= TOL
    summary = json.loads((out / "summary.json").read_text())
    assert summary["max_abs"]["lam"] == float(np.abs(lam).max()) > 0.0
    assert (out / "lateral_force.png").stat().st_size > 0
