"""The limit QP (wmm.control.limits): rows, optimum, slack, and closed-loop runs with limits.

Tolerances: 1e-10 for the affine rows against wmm.dynamics.reduced (same arithmetic, two routes);
1e-7 between proxsuite (eps_abs 1e-10) and the exact active-set optimum (rows normalized, W
of order 1, so primal errors are ~1e-9); 1e-8 on the closed-loop limits (rtol 1e-9 integration
of a continuous-time barrier; the torque box is enforced exactly).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math

import numpy as np
import pytest

from wmm import InputError, load_paper_robot
from wmm.cli import main
from wmm.control.distance_barrier import DistanceMeasure, distance_barrier
from wmm.control.limits import (
    SLACK_TOLERANCE,
    LimitedController,
    Limits,
    QPStatistics,
    Solution,
    limit_qp,
    violations,
)
from wmm.dynamics.reduced import reduced_acceleration, state_derivative
from wmm.output.results import time_to_goal
from wmm.scenario.limits import PAPER_LIMITS, parse_limits
from wmm.scenario.scenario import parse_scenario
from wmm.simulation.simulate import ClosedLoop, simulate
from wmm.world.proximity import EE_RADIUS, ObstacleDistances

ROBOT = load_paper_robot()
ROW_TOL = 1e-10
OPT_TOL = 1e-7
LOOP_TOL = 1e-8


@pytest.fixture(scope="module")
def paper():
    return parse_scenario({"limits": {}}, ROBOT)


def _states(count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = ROBOT.random_configuration(rng)
        q[4] = rng.uniform(0.3, 1.3)
        yield ROBOT.terms(q, rng.uniform(-0.3, 0.3, ROBOT.n_reduced))


def _optimum(W, A, b, tau_nominal, box):
    """Exact minimizer of ½‖τ − τ_nom‖²_W s.t. Aτ ≥ b, |τ| ≤ box, by enumerating active sets."""
    n = len(tau_nominal)
    G = np.vstack((A, np.eye(n), -np.eye(n)))
    h = np.concatenate((b, -box, -box))
    best = None
    for k in range(n + 1):
        for active in itertools.combinations(range(len(h)), k):
            Ga = G[list(active)]
            kkt = np.block([[W, -Ga.T], [Ga, np.zeros((k, k))]])
            try:
                sol = np.linalg.solve(kkt, np.concatenate((W @ tau_nominal, h[list(active)])))
            except np.linalg.LinAlgError:
                continue
            tau, mult = sol[:n], sol[n:]
            if np.all(G @ tau >= h - 1e-12) and np.all(mult >= -1e-12):
                cost = 0.5 * (tau - tau_nominal) @ W @ (tau - tau_nominal)
                if best is None or cost < best[0] - 1e-14:
                    best = (cost, tau)
    assert best is not None, "no KKT point: the hard problem is infeasible"
    return best[1]


def test_rows_are_the_barriers_through_the_reduced_dynamics(paper):
    limits = paper.limits
    controller = LimitedController(paper.apf(), ROBOT, limits)
    rng = np.random.default_rng(3)
    a1, a2 = limits.alpha_position
    for terms in _states(5, 1):
        problem = limit_qp(ROBOT, terms, controller.barriers)
        tau = rng.uniform(-5, 5, ROBOT.n_reduced)
        vdot = reduced_acceleration(ROBOT, terms, tau)
        finite = np.flatnonzero(np.isfinite(limits.speed))
        c, v = limits.speed[finite], terms.v[finite]
        speed = np.concatenate((-vdot[finite] + limits.alpha_speed * (c - v),
                                vdot[finite] + limits.alpha_speed * (c + v)))
        lo, hi = limits.position[4]
        theta, rate = terms.q[4], terms.v[3]
        position = np.array([vdot[3] + (a1 + a2) * rate + a1 * a2 * (theta - lo),
                             -vdot[3] - (a1 + a2) * rate + a1 * a2 * (hi - theta)])
        expected = np.concatenate((speed, position))
        # A τ − b is the barrier expression divided by its (positive) row norm
        scale = expected / (problem.A @ tau - problem.b)
        assert np.all(scale > 0)
        assert np.allclose(scale * (problem.A @ tau - problem.b), expected, atol=ROW_TOL)
        SB = ROBOT.reduced_input_matrix()
        W = SB.T @ np.linalg.inv(terms.reduced_mass) @ SB
        assert np.allclose(problem.W, W, atol=ROW_TOL) and np.linalg.eigvalsh(W).min() > 0


def test_feasible_nominal_torque_is_returned_exactly(paper):
    loose = Limits(np.full(4, 1e3), np.full(4, 10.0), {4: (-3.0, 3.0)}, 2.0, (1.0, 1.0), 1e3)
    controller = LimitedController(paper.apf(), ROBOT, loose)
    for terms in _states(5, 2):
        nominal = paper.apf().torque(ROBOT, terms)
        assert np.array_equal(controller.torque(ROBOT, terms), nominal)
    assert controller.statistics.solves == 0 and controller.statistics.evaluations == 5


def test_the_statistics_count_every_solution_as_read(paper):
    """_record over nominal answers and QP answers (solved or not, slack over and under
    SLACK_TOLERANCE, a NaN slack) equals each field counted straight from the solutions."""
    controller = LimitedController(paper.apf(), ROBOT, Limits(np.full(4, 1e3), np.full(4, 10.0),
                                                              {}, 2.0, (1.0, 1.0), 1e3))
    tau, none = np.zeros(4), np.zeros(0)
    solutions = [Solution(tau, none, True, False, 0.0), Solution(tau, none, True, True, 0.0),
                 Solution(tau, none, False, True, 0.5), Solution(tau, none, True, False, 0.0),
                 Solution(tau, none, True, True, SLACK_TOLERANCE / 2),
                 Solution(tau, none, True, True, float("nan")),
                 Solution(tau, none, True, True, 2.0)]
    for solution in solutions:
        controller._record(solution)
    expected = QPStatistics(len(solutions), sum(s.active for s in solutions),
                            sum(s.largest_slack > SLACK_TOLERANCE for s in solutions),
                            max(0.0, *(s.largest_slack for s in solutions)),
                            sum(not s.solved for s in solutions))
    assert controller.statistics == expected


def test_qp_matches_the_exact_active_set_optimum(paper):
    limits = Limits(np.array([2.0, 2.0, 3.0, 105.0]), np.array([0.2, 0.2, 0.25, 0.25]),
                    {4: (0.25, 1.4)}, 2.0, (1.0, 1.0), 1e4)
    controller = LimitedController(paper.apf(), ROBOT, limits)
    active_seen = 0
    for terms in _states(6, 5):
        terms.v[:] = np.clip(terms.v, -0.15, 0.15)  # inside the speed bounds: hard QP feasible
        problem = limit_qp(ROBOT, terms, controller.barriers)
        tau_nominal = paper.apf().torque(ROBOT, terms)
        solution = controller.solve(ROBOT, terms)
        exact = _optimum(problem.W, problem.A, problem.b, tau_nominal, limits.torque)
        assert solution.solved and solution.slack.max() <= SLACK_TOLERANCE
        assert np.allclose(solution.tau, exact, atol=OPT_TOL)
        active_seen += solution.active
    assert active_seen >= 3  # the check covers states where the QP changes the torque


@dataclasses.dataclass
class _ShiftedAPF:
    """The APF law plus a torque offset that ``after_step`` changes (a discrete state)."""

    law: object
    offset: np.ndarray

    def torque(self, robot, terms):
        return self.law.torque(robot, terms) + self.offset

    def after_step(self, robot, t, q, v):
        self.offset = self.offset + 1.0


def test_the_step_ends_qp_is_reused_by_the_next_stage_unless_the_nominal_changed(paper):
    """The step end's QP (the record's) serves the next stage at the same (t, q, v) and τ_nom
    — the same solution, counted as an evaluation — and the terms object is the loop's same
    one; after ``after_step`` changed τ_nom the QP is solved anew, as a fresh filter would."""
    limits = Limits(np.array([2.0, 2.0, 3.0, 105.0]), np.array([0.2, 0.2, 0.25, 0.25]),
                    {4: (0.25, 1.4)}, 2.0, (1.0, 1.0), 1e4)
    nominal = _ShiftedAPF(paper.apf(), np.zeros(4))
    controller = LimitedController(nominal, ROBOT, limits)
    loop = ClosedLoop(ROBOT, controller)
    reused = changed = 0
    for terms in _states(6, 5):
        y = np.concatenate((terms.q, np.clip(terms.v, -0.15, 0.15)))
        record = loop.state_terms(1.5, y)
        first = controller.solve(ROBOT, record)
        assert loop.state_terms(1.5, y) is record
        assert loop.state_terms(1.5 + 1e-12, y) is not record
        evaluations = controller.statistics.evaluations
        again = controller.solve(ROBOT, dataclasses.replace(record))  # another terms object
        assert again is first and controller.statistics.evaluations == evaluations + 1
        controller.after_step(ROBOT, 1.5, y[:ROBOT.nq], y[ROBOT.nq:])
        shifted = controller.solve(ROBOT, loop.state_terms(1.5, y))
        fresh = LimitedController(_ShiftedAPF(paper.apf(), nominal.offset), ROBOT, limits)
        assert np.allclose(shifted.tau, fresh.solve(ROBOT, record).tau, atol=OPT_TOL, rtol=0)
        reused += first.active
        changed += not np.allclose(shifted.tau, first.tau)
    assert reused >= 3 and changed >= 3  # active QPs, and torques the offset changed


def test_a_solution_keeps_its_torque_and_slack_over_later_solves(paper):
    """limit_step's output buffers are reused only while τ_nom is returned: a Solution of an
    active QP holds arrays no later solve writes to."""
    limits = Limits(np.array([2.0, 2.0, 3.0, 105.0]), np.array([0.2, 0.2, 0.25, 0.25]),
                    {4: (0.25, 1.4)}, 2.0, (1.0, 1.0), 1e4)
    controller = LimitedController(paper.apf(), ROBOT, limits)
    kept = []
    for terms in _states(12, 8):
        solution = controller.solve(ROBOT, terms)
        kept.append((solution, solution.tau.copy(), solution.slack.copy()))
    assert sum(solution.active for solution, _, _ in kept) >= 3
    for solution, tau, slack in kept:
        assert np.array_equal(solution.tau, tau) and np.array_equal(solution.slack, slack)


@pytest.mark.parametrize("tight", [True, False], ids=["active", "nominal"])
def test_the_fused_state_derivative_is_the_solve_then_the_reduced_dynamics(paper, tight):
    """LimitedController.state_derivative (the QP's step and ẏ in one compiled call) against
    two calls on a twin controller: its solve, then wmm.dynamics.reduced.state_derivative
    under that τ, bit for bit (tolerance 0), with the same statistics and the same ``last``;
    over active QPs (tight limits) and nominal ones (loose), the same terms asked again and
    the same state in another terms object (the cached answers)."""
    limits = (Limits(np.array([2.0, 2.0, 3.0, 105.0]), np.array([0.2, 0.2, 0.25, 0.25]),
                     {4: (0.25, 1.4)}, 2.0, (1.0, 1.0), 1e4) if tight else
              Limits(np.full(4, 1e3), np.full(4, 10.0), {4: (-3.0, 3.0)}, 2.0, (1.0, 1.0), 1e3))
    fused = LimitedController(paper.apf(), ROBOT, limits)
    twin = LimitedController(paper.apf(), ROBOT, limits)
    for terms in _states(20, 11):
        for asked in (terms, terms, dataclasses.replace(terms)):
            rate = fused.state_derivative(ROBOT, asked)
            expected = state_derivative(ROBOT, asked, twin.solve(ROBOT, asked).tau)
            assert rate.tobytes() == expected.tobytes()
            assert fused.last is not None and twin.last is not None
            assert fused.last.tau.tobytes() == twin.last.tau.tobytes()
            assert fused.last.slack.tobytes() == twin.last.slack.tobytes()
            assert fused.statistics == twin.statistics
    assert fused.statistics.evaluations == 40
    assert fused.statistics.solves == (40 if tight else 0)


def test_the_fused_state_derivative_refuses_a_mass_matrix_not_positive_definite(paper):
    controller = LimitedController(paper.apf(), ROBOT, paper.limits)
    terms = next(_states(1, 3))
    terms.reduced_mass = -terms.reduced_mass
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        controller.state_derivative(ROBOT, terms)


def test_infeasible_barrier_uses_slack_and_keeps_the_torque_box(paper):
    limits = Limits(np.array([0.5, 0.5, 3.0, 105.0]), np.array([0.2, 0.3, 0.5, 0.5]), {}, 5.0,
                    (1.0, 1.0), 1e3)
    controller = LimitedController(paper.apf(), ROBOT, limits)
    q = ROBOT.inverse_task(paper.start_X, paper.start_fixed)
    terms = ROBOT.terms(q, np.array([0.6, 0.0, 0.0, 0.0]))  # v1 far above V_max
    solution = controller.solve(ROBOT, terms)
    assert np.all(np.abs(solution.tau) <= limits.torque)
    assert controller.statistics.slack_evaluations == 1 and solution.slack.max() > 0.01
    # the best it can do is brake with both wheels at the limit
    assert np.allclose(solution.tau[:2], -limits.torque[:2], atol=OPT_TOL)


def test_paper_scenario_with_default_limits(paper):
    limited = LimitedController(paper.apf(), ROBOT, paper.limits)
    q0 = paper.start_configuration(ROBOT)
    plain = simulate(ROBOT, paper.apf(), q0, options=paper.options).arrays
    run = simulate(ROBOT, limited, q0, options=paper.options, recorders=limited.recorders())
    worst = violations(ROBOT, paper.limits, run.arrays)
    assert max(worst.values()) <= LOOP_TOL, worst
    unconstrained = violations(ROBOT, paper.limits, plain)
    for name in ("tau_r", "tau_l", "tau_theta1", "v1", "theta2_range"):
        assert unconstrained[name] > 1e-3, name  # the bound matters
    assert np.abs(run.arrays["v"][:, 0]).max() >= paper.limits.speed[0] - 1e-6  # V_max reached
    assert time_to_goal(run.arrays["t"], run.arrays["X"], paper.goal_X, 0.01) is not None
    assert limited.statistics.slack_evaluations == 0 and limited.statistics.failures == 0
    assert limited.statistics.solves > 0


def test_cli_writes_limit_statistics(tmp_path):
    scenario = tmp_path / "limits.toml"
    scenario.write_text("[simulation]\nt_final = 30.0\n[limits]\nV_max = 0.2\n")
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    report = summary["limits"]
    assert report["speed"][0] == 0.2
    assert report["qp"]["solves"] > 0 and report["slack_samples"] == 0
    assert max(report["max_violation"].values()) <= LOOP_TOL
    assert summary["max_abs_tau"]["tau_r"] <= PAPER_LIMITS["torque"][0]


@pytest.mark.parametrize(("raw", "message"), [
    ({"speed": 1.0}, "unknown key limits.speed"),
    ({"torque": [1.0, 1.0, 1.0]}, "limits.torque must be a list of 4"),
    ({"torque": [1.0, -1.0, 1.0, 1.0]}, "limits.torque[1] must be a positive"),
    ({"V_max": math.nan}, "limits.V_max must be a positive"),
    ({"joint_rate": {"x": 1.0}}, "unknown joint 'x'"),
    ({"position": {"theta2": [80.0, 10.0]}}, "lower < upper"),
    ({"alpha_position": [1.0]}, "alpha_position must be"),
])
def test_bad_limits_raise_one_line_input_errors(raw, message):
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_limits(raw, ROBOT)


def test_start_outside_a_joint_range_is_rejected():
    with pytest.raises(InputError, match="outside limits.position"):
        parse_scenario({"limits": {"position": {"theta2": [70.0, 90.0]}}}, ROBOT)


OBSTACLE = [{"shape": "sphere", "size": [0.25], "position": [1.75, 2.2, 2.4]}]
"""A ball on the paper's end-effector path (the plain APF drives link 2 and A into it)."""


def test_distance_rows_of_the_end_effector_sphere_are_exact():
    """For A's sphere (centre c = X[:3]) and a ball: ρ = ‖c − o‖ − R − r_A, ∂ρ/∂q·S = nᵀ J,
    drift = nᵀ J̇v (Pinocchio's classical acceleration of the ee frame: a second route)."""
    scenario = parse_scenario({"limits": {}, "obstacles": OBSTACLE}, ROBOT)
    distances = ObstacleDistances(ROBOT, scenario.world)
    measure = DistanceMeasure(distances, 0.05, buffer=1e3)  # every pair within reach
    ee = next(k for k, (body, _) in enumerate(distances.pairs)
          if distances.body_names[body] == "ee")
    centre = np.array(OBSTACLE[0]["position"])
    for terms in _states(4, 11):
        h, dh, drift, rate = measure(ROBOT, terms)
        offset = terms.X[:3] - centre
        n = offset / np.linalg.norm(offset)
        rho = np.linalg.norm(offset) - OBSTACLE[0]["size"][0] - EE_RADIUS
        assert abs(h[ee] - (rho - 0.05)) <= ROW_TOL
        assert np.allclose(dh[ee], n @ terms.J[:3], atol=ROW_TOL)
        assert abs(drift[ee] - n @ ROBOT.task_drift(terms.q, terms.v)[:3]) <= ROW_TOL
        assert rate[ee] == 0.0


ROOM = [{"shape": "box", "size": [0.2, 3.0, 3.0], "position": [2.5, -2.0, 1.5]},
        {"shape": "cylinder", "size": [0.3, 1.0], "position": [0.5, 1.6, 0.5]},
        {"shape": "sphere", "size": [0.25], "position": [1.75, 2.2, 2.4],
         "velocity": [-0.5, 0.0, 0.0]}]
"""A wall, a column and a moving ball: near and far pairs at random states."""


def test_distance_rows_left_out_are_far_from_the_safe_sets_boundary():
    """Broad phase (wmm.control.distance_barrier): the rows computed equal those of the
    measure that computes every pair (≤ 1e-10); every pair left out has, by its true distance
    and rate, ψ₁ = ρ̇ + α₁ (ρ − margin) ≥ α₁ δ."""
    scenario = parse_scenario({"obstacles": ROOM}, ROBOT)
    distances = ObstacleDistances(ROBOT, scenario.world)
    broad = DistanceMeasure(distances, 0.05, alpha=1.0, buffer=0.1)
    every = DistanceMeasure(ObstacleDistances(ROBOT, scenario.world), 0.05, buffer=1e3)
    left_out = 0
    for terms in _states(30, 5):
        terms = dataclasses.replace(terms, t=float(terms.v[0] + 0.3) * 5)  # 0 to 3 s
        h, dh, drift, rate = broad(ROBOT, terms)
        h_all, dh_all, drift_all, rate_all = every(ROBOT, terms)
        near = np.any(dh != 0.0, axis=1)
        assert np.allclose(h[near], h_all[near], atol=ROW_TOL, rtol=0)
        assert np.allclose(dh[near], dh_all[near], atol=ROW_TOL, rtol=0)
        assert np.allclose(drift[near], drift_all[near], atol=ROW_TOL, rtol=0)
        assert np.allclose(rate[near], rate_all[near], atol=ROW_TOL, rtol=0)
        far = ~near
        psi1 = dh_all[far] @ terms.v + rate_all[far] + 1.0 * h_all[far]
        assert np.all(psi1 >= 1.0 * 0.1 - ROW_TOL)
        assert np.all(h[far] <= h_all[far] + ROW_TOL)  # the zero rows' h is a lower bound
        left_out += int(far.sum())
    assert 0 < left_out < 30 * broad.size  # both kinds occurred
    assert every.rows_computed == 30 * every.size


def test_distance_barrier_keeps_the_margin_where_the_plain_apf_collides():
    scenario = parse_scenario({"limits": {}, "obstacles": OBSTACLE,
                               "simulation": {"t_final": 40.0}}, ROBOT)
    q0 = scenario.start_configuration(ROBOT)
    distances = ObstacleDistances(ROBOT, scenario.world)
    plain = simulate(ROBOT, scenario.apf(), q0, options=scenario.options).arrays
    assert min(distances.clearance(q, 0.0) for q in plain["q"]) < 0  # it collides
    limited = LimitedController(scenario.apf(), ROBOT, scenario.limits,
                                [distance_barrier(ObstacleDistances(ROBOT, scenario.world),
                                                  scenario.limits)])
    run = simulate(ROBOT, limited, q0, options=scenario.options,
                   recorders={"clearance": lambda r, terms, tau, t: distances.clearance(
                       terms.q, t)}).arrays
    worst = violations(ROBOT, scenario.limits, run)
    assert max(worst.values()) <= LOOP_TOL, worst
    assert "distance_margin" in worst and limited.statistics.slack_evaluations == 0
    assert run["clearance"].min() < scenario.limits.distance_margin + 0.05  # the barrier acted
