"""Paper's closed-form model (wmm.verification.paper) against the SymPy derivation.

Tolerances: 1e-10 absolute for identities between two evaluations of the same
closed form (entries are O(100) at most, round-off is ~1e-13); 1e-12 to
decide that a printed entry "differs" from the corrected one (genuine
differences are >= 1e-3 at almost every state).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from wmm import load_paper_robot
from wmm.control.apf import APFController
from wmm.dynamics.reduced import reduced_acceleration
from wmm.dynamics.task_space import task_space_model
from wmm.verification import paper
from wmm.verification.symbolic import symbolic_model

P = dict(load_paper_robot().params)  # the parameters of urdf/paper_wmm.toml
N_STATES = 128
TOL = 1e-10     # identity of two closed forms
DIFF = 1e-12    # threshold for "printed entry differs"
ERRATA_MD = Path(__file__).resolve().parents[1] / "docs" / "errata.md"


def _states() -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(20240613)
    out = []
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, 5)
        q[4] = rng.uniform(-1.4, 1.4)
        out.append((q, rng.uniform(-2.0, 2.0, 5)))
    return out


STATES = _states()


def _paper(name: str, q: np.ndarray, qd: np.ndarray, printed: bool) -> np.ndarray:
    return {
        "S": lambda: paper.selection_matrix(q, P, printed),
        "J": lambda: paper.task_jacobian(q, P, printed),
        "M": lambda: paper.mass_matrix(q, P, printed),
        "V": lambda: paper.coriolis_matrix(q, qd, P, printed),
        "G": lambda: paper.gravity(q, P, printed),
        "B": lambda: paper.input_matrix(q, P, printed),
    }[name]()


def _symbolic(name: str, q: np.ndarray, qd: np.ndarray, vertical: bool = True) -> np.ndarray:
    m = symbolic_model(vertical)
    return {
        "S": lambda: m.selection_matrix(q, P),
        "J": lambda: m.task_jacobian(q, P),
        "M": lambda: m.mass_matrix(q, P),
        "V": lambda: m.coriolis_matrix(q, qd, P),
        "G": lambda: m.gravity(q, P),
        "B": lambda: m.input_matrix(q, P),
    }[name]()


def _mdot_complex_step(q: np.ndarray, qd: np.ndarray, printed: bool) -> np.ndarray:
    """dM/dt = sum_i dM/dq_i qd_i by complex step (exact to round-off, no cancellation)."""
    h = 1e-30
    return np.imag(paper.mass_matrix(q + 1j * h * qd, P, printed)) / h


def _deviating_entries(name: str) -> set[tuple[int, ...]]:
    bad: set[tuple[int, ...]] = set()
    for q, qd in STATES:
        diff = np.abs(_paper(name, q, qd, True) - _paper(name, q, qd, False))
        bad |= {tuple(int(i) for i in ix) for ix in np.argwhere(diff > DIFF)}
    return bad


@pytest.mark.parametrize("name", ["S", "J", "M", "V", "G", "B"])
def test_corrected_paper_equals_symbolic(name: str) -> None:
    worst = max(np.max(np.abs(_paper(name, q, qd, False) - _symbolic(name, q, qd)))
                for q, qd in STATES)
    assert worst <= TOL


def test_selection_matrix_spans_constraint_null_space() -> None:
    m = symbolic_model()
    for q, _ in STATES:
        A = m.constraint_matrix(q, P)
        S = paper.selection_matrix(q, P, printed=True)
        assert np.max(np.abs(A @ S)) <= TOL
        assert np.linalg.matrix_rank(S) == 4


@pytest.mark.parametrize("vertical", [True, False])
def test_symbolic_mdot_minus_2c_is_skew(vertical: bool) -> None:
    m = symbolic_model(vertical)
    for q, qd in STATES:
        N = m.mass_matrix_dot(q, qd, P) - 2.0 * m.coriolis_matrix(q, qd, P)
        assert np.max(np.abs(N + N.T)) <= TOL


def test_complex_step_mdot_equals_symbolic_mdot() -> None:
    m = symbolic_model()
    for q, qd in STATES:
        assert np.max(np.abs(_mdot_complex_step(q, qd, False) - m.mass_matrix_dot(q, qd, P))) <= TOL


def test_corrected_paper_mdot_minus_2v_is_skew() -> None:
    for q, qd in STATES:
        N = _mdot_complex_step(q, qd, False) - 2.0 * paper.coriolis_matrix(q, qd, P, False)
        assert np.max(np.abs(N + N.T)) <= TOL


def test_printed_mdot_minus_2v_is_not_skew() -> None:
    """The paper's property 2) fails for its own M and V_m, in entries 15, 35, 45."""
    worst = 0.0
    for q, qd in STATES:
        N = _mdot_complex_step(q, qd, True) - 2.0 * paper.coriolis_matrix(q, qd, P, True)
        sym = N + N.T
        a, s2, c2 = q[2] + q[3], np.sin(q[4]), np.cos(q[4])
        K, Kr = P["m2"] * P["r2"], P["m2"] * P["r2"] ** 2
        expected = np.zeros((5, 5))
        expected[0, 4] = expected[4, 0] = 2 * K * s2 * np.sin(a) * (qd[3] - qd[4])
        expected[2, 4] = expected[4, 2] = expected[3, 4] = expected[4, 3] = (
            -4 * Kr * c2 * s2 * (qd[2] + qd[3]))
        assert np.max(np.abs(sym - expected)) <= TOL
        worst = max(worst, float(np.max(np.abs(sym))))
    assert worst > 10.0  # O(m2 r2^2 |qd|): clearly not round-off


def test_printed_deviations_are_exactly_the_errata() -> None:
    for name in ["S", "J", "M", "V", "G", "B"]:
        listed = {e.index for e in paper.ERRATA if e.matrix == name and e.numeric}
        assert _deviating_entries(name) == listed, name


def test_non_numeric_errata_are_blank_entries_read_as_corrected() -> None:
    blank = [e for e in paper.ERRATA if not e.numeric and e.matrix in paper.MATRICES]
    assert blank, "J31 is expected to be listed"
    for e in blank:
        for q, qd in STATES:
            assert _paper(e.matrix, q, qd, True)[e.index] == _paper(e.matrix, q, qd, False)[e.index]


def test_errata_entries_are_unique_and_named_consistently() -> None:
    keys = [(e.matrix, e.entry) for e in paper.ERRATA]
    assert len(set(keys)) == len(keys)
    for e in paper.ERRATA:
        assert e.entry.startswith(e.matrix) and len(e.entry) == len(e.matrix) + 2


def test_printed_mass_matrix_is_eq22_kinetic_energy_except_j1() -> None:
    """Printed M = Hessian of eq. (22) as printed, except M34 = M43 which lack J1."""
    for q, qd in STATES:
        diff = paper.mass_matrix(q, P, True) - _symbolic("M", q, qd, vertical=False)
        expected = np.zeros((5, 5))
        expected[2, 3] = expected[3, 2] = -P["J1"]
        assert np.max(np.abs(diff - expected)) <= TOL


def test_vertical_kinetic_energy_changes_only_m55() -> None:
    for q, qd in STATES:
        diff = _symbolic("M", q, qd, True) - _symbolic("M", q, qd, False)
        expected = np.zeros((5, 5))
        expected[4, 4] = P["m2"] * P["r2"] ** 2 * np.cos(q[4]) ** 2
        assert np.max(np.abs(diff - expected)) <= TOL


def test_printed_v_is_christoffel_of_eq22_except_v15_v35_v45() -> None:
    """V55 follows from the printed M55; V15, V35, V45 are wrong even for eq. (22)."""
    entries = set()
    for q, qd in STATES:
        diff = np.abs(paper.coriolis_matrix(q, qd, P, True) - _symbolic("V", q, qd, vertical=False))
        entries |= {tuple(int(i) for i in ix) for ix in np.argwhere(diff > DIFF)}
    assert entries == {(0, 4), (2, 4), (3, 4)}


def test_printed_v_gives_wrong_coriolis_vector() -> None:
    """Not merely another factorisation: V_m qd itself differs from the Coriolis vector."""
    worst = max(np.max(np.abs((paper.coriolis_matrix(q, qd, P, True)
                               - _symbolic("V", q, qd, vertical=False)) @ qd))
                for q, qd in STATES)
    assert worst > 1.0


def test_jacobian_determinant_and_singularities() -> None:
    """det J = l2^2 cos^2(th2) cos(th1): J is singular at th1 = +-90 deg (and th2 = +-90 deg)."""
    for q, _ in STATES:
        det = np.linalg.det(paper.task_jacobian(q, P, False))
        assert abs(det - P["l2"] ** 2 * np.cos(q[4]) ** 2 * np.cos(q[3])) <= TOL


def test_singular_jacobian_zero_task_velocity_with_moving_robot() -> None:
    """Appendix B: at th1 = 90 deg, Xd = 0 (so dV/dt = -Xd^T K_D Xd = 0) while v != 0."""
    q = np.array([0.3, -0.2, 0.4, np.pi / 2, 0.5])
    v = np.array([P["l2"] * np.cos(q[4]), 0.0, 1.0, 0.0])  # base forward, arm turns back
    assert np.max(np.abs(paper.task_jacobian(q, P, False) @ v)) <= TOL
    assert np.linalg.norm(paper.selection_matrix(q, P) @ v) > 1.0


def test_task_does_not_determine_theta1_or_base_position() -> None:
    """X = [xA, yA, zA, phi] fixes th2 and |C - A| = l2 cos th2, not th1: a circle of q."""
    m = symbolic_model()
    x_goal = m.task(np.array([0.0, 0.0, np.pi / 6, np.pi / 3, np.pi / 6]), P)  # paper's X_d
    phi, th2 = x_goal[3], np.arcsin((x_goal[2] - P["l1"]) / P["l2"])
    configs = []
    for th1 in np.linspace(-np.pi, np.pi, 7, endpoint=False):
        rho = P["l2"] * np.cos(th2)
        q = np.array([x_goal[0] - rho * np.cos(phi + th1), x_goal[1] - rho * np.sin(phi + th1),
                      phi, th1, th2])
        assert np.max(np.abs(m.task(q, P) - x_goal)) <= TOL
        configs.append(q)
    assert np.ptp([c[3] for c in configs]) > 1.0 and np.ptp([c[0] for c in configs]) > 1.0


def test_constraint_is_nonholonomic() -> None:
    """The Lie bracket of S's base columns leaves span(S): any th1 on that circle is reachable."""
    m = symbolic_model()
    e = m.expr
    s1, s2 = e.S[:, 0], e.S[:, 1]
    qv = sp.Matrix(e.q)
    bracket = s2.jacobian(qv) * s1 - s1.jacobian(qv) * s2
    rank = sp.Matrix.hstack(e.S, bracket).subs({e.params[10]: P["d"]}).rank(simplify=True)
    assert rank == 5


def test_errata_doc_mentions_every_entry() -> None:
    text = ERRATA_MD.read_text()
    for e in paper.ERRATA:
        assert e.entry in text, e.entry


@pytest.mark.parametrize("printed", [False, True])
def test_reduced_mdot_minus_2v_skew_eq12(printed: bool) -> None:
    """Property 2) of eq. (12): Mbar = St^T M St, Vbar = St^T (M St_dot + V_m St), St = S J^-1.

    Holds with the corrected matrices; fails with the printed ones. States with
    |cos th1| < 0.2 (near the singularity of J) are skipped.
    """
    h = 1e-30

    def s_tilde(q: np.ndarray) -> np.ndarray:
        S = paper.selection_matrix(q, P, printed)
        return S @ np.linalg.inv(paper.task_jacobian(q, P, printed))

    def m_bar(q: np.ndarray) -> np.ndarray:
        st = s_tilde(q)
        return st.T @ paper.mass_matrix(q, P, printed) @ st

    worst = 0.0
    for q, qd in STATES:
        if abs(np.cos(q[3])) < 0.2:
            continue
        qd = s_tilde(q) @ qd[1:]  # admissible velocity from a random task velocity
        st, st_dot = s_tilde(q), np.imag(s_tilde(q + 1j * h * qd)) / h
        v_bar = st.T @ (paper.mass_matrix(q, P, printed) @ st_dot
                        + paper.coriolis_matrix(q, qd, P, printed) @ st)
        N = np.imag(m_bar(q + 1j * h * qd)) / h - 2.0 * v_bar
        worst = max(worst, float(np.max(np.abs(N + N.T)) / max(1.0, np.max(np.abs(N)))))
    if printed:
        assert worst > 1e-3  # relative asymmetry far above round-off
    else:
        assert worst <= 1e-10  # relative to max(1, max abs N); St = S J^-1 amplifies round-off


def test_eq18_printed_sign_injects_energy() -> None:
    """eq18: with +K_D Xd (and Bhat, Ghat read as Bbar, Gbar) dV/dt = +Xd^T K_D Xd, with the
    -K_D Xd of eq. (19) dV/dt = -Xd^T K_D Xd. dV/dt along the closed loop of the URDF model
    by a central difference (step 1e-6, tolerance 1e-6 relative to max(1, |Xd^T K_D Xd|))."""
    robot = load_paper_robot()
    ctrl = APFController.create(np.array([3.0, 3.463, 3.0, np.pi / 6]), np.ones(4),
                                np.array([2.0, 2.0, 2.0, 1.0]))
    rng = np.random.default_rng(5)
    h = 1e-6
    checked = 0
    for _ in range(20):
        q, v = robot.random_configuration(rng), rng.uniform(-1.0, 1.0, 4)
        if abs(np.cos(q[3])) < 0.2 or abs(np.cos(q[4])) < 0.2:
            continue  # eq. (18)/(19) need J^-1
        Xdot = robot.task_jacobian(q) @ v
        model = task_space_model(robot, q, Xdot)
        base = model.G_bar + ctrl.K @ ctrl.error(robot.task(q))
        power = float(Xdot @ ctrl.KD @ Xdot)
        for sign in (+1.0, -1.0):
            tau = np.linalg.solve(model.B_bar, base + sign * ctrl.KD @ Xdot)
            terms = robot.terms(q, v)
            dq, dv = h * terms.qdot, h * reduced_acceleration(robot, terms, tau)
            rate = (ctrl.lyapunov(robot.terms(q + dq, v + dv))
                    - ctrl.lyapunov(robot.terms(q - dq, v - dv))) / (2 * h)
            assert abs(rate - sign * power) <= 1e-6 * max(1.0, power)
        checked += 1
    assert checked >= 5
