"""The compiled APF law (wmm.control.apf_kernel) against its readable formulation.

The readable formulation (numpy, APFController.reduced_force before it was compiled) is kept
here as the reference; the kernel does the same operations in the same order, so the two agree
to 1e-12 relative (measured: bit for bit) at random states of the paper's robot, with and
without the optional joint damping and posture spring applied after it.
"""

from __future__ import annotations

import numpy as np

from wmm import load_paper_robot
from wmm.control.apf import APFController
from wmm.model.robot import Terms

ROBOT = load_paper_robot()
TOL = 1e-12


def _readable_force(law: APFController, terms: Terms) -> np.ndarray:
    Xdot = terms.J @ terms.v
    u = terms.S.T @ terms.G + terms.J.T @ (law.K @ (law.goal - terms.X) - law.KD @ Xdot)
    if law.joint_damping is not None:
        u -= law.joint_damping @ terms.v
    if law.posture_gain is not None and law.posture_reference is not None:
        theta = terms.q[list(law.posture_joints)] - law.posture_reference
        u[-len(law.posture_joints):] -= law.posture_gain @ theta
    return u


def test_the_kernel_is_the_readable_law() -> None:
    rng = np.random.default_rng(17)
    plain = APFController.create(rng.normal(size=4), [20.0, 20.0, 20.0, 2.0],
                                 [80.0, 80.0, 40.0, 5.0])
    shaped = APFController.create(rng.normal(size=4), np.diag([3.0, 4.0, 5.0, 1.0]),
                                  np.eye(4) * 6.0, joint_damping=np.full(ROBOT.n_reduced, 0.3),
                                  posture_gain=[2.0, 1.5], posture_reference=[0.1, -0.2],
                                  posture_joints=ROBOT.arm_indices)
    worst = 0.0
    for _ in range(300):
        terms = ROBOT.terms(ROBOT.random_configuration(rng),
                            rng.uniform(-0.5, 0.5, ROBOT.n_reduced))
        for law in (plain, shaped):
            expected = _readable_force(law, terms)
            worst = max(worst, np.abs(law.reduced_force(terms) - expected).max()
                        / np.abs(expected).max())
            tau = law.torque(ROBOT, terms)
            assert np.abs(tau - ROBOT.reduced_input_inverse @ expected).max() <= TOL * max(
                np.abs(tau).max(), 1.0)
    assert worst <= TOL


def test_the_papers_torque_in_one_call_is_the_force_then_the_product() -> None:
    """The paper's law (no damping, no posture) in one compiled call (apf_kernel.write_apf_torque)
    equals np.dot((Sᵀ B)⁻¹, u) of the readable force, and of the kernel's, bit for bit
    (tolerance 0), at random states of the paper's robot."""
    rng = np.random.default_rng(19)
    law = APFController.create(rng.normal(size=4), [20.0, 20.0, 20.0, 2.0],
                               [80.0, 80.0, 40.0, 5.0])
    for _ in range(300):
        terms = ROBOT.terms(ROBOT.random_configuration(rng),
                            rng.uniform(-0.5, 0.5, ROBOT.n_reduced))
        tau = law.torque(ROBOT, terms)
        for force in (_readable_force(law, terms), law.reduced_force(terms)):
            assert tau.tobytes() == np.dot(ROBOT.reduced_input_inverse, force).tobytes()
