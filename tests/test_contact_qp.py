"""The contact rows of the limit QP (wmm.control.zmp_barrier, friction_barrier) on runs that
would tip over or slip.

The paper robot, arm upright (centre of mass 0.875 m above the floor, over C), pushed forward
by both wheels with τ_w = 20 N m: a = 2 τ_w / (r m) = 3.3 m/s² moves the ZMP h a / g = 0.30 m
back, behind the axle 0.2 m behind C: the caster lifts, the robot tips backward. The ZMP rows
must keep the margin at every sample (to 1e-9 m, the QP's rows being exact at the sampled
states) with zero slack; the friction rows must keep each wheel's friction use ≤ 1 (the run is
straight, so there is no lateral force and the pyramid is the cone).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmm.control.com_barrier import CentreOfMassMeasure
from wmm.control.friction_barrier import FrictionBarrier
from wmm.control.limits import LimitedController, Limits
from wmm.dynamics.contact import contact_history, contact_state
from wmm.dynamics.reduced import reduced_acceleration
from wmm.errors import InputError
from wmm.model.robot import Robot, Terms
from wmm.scenario.limits import parse_limits
from wmm.simulation.simulate import SimulationOptions, simulate

ROBOT = Robot.from_config("paper")
UPRIGHT = np.array([0.0, 0.0, 0.0, 0.0, math.pi / 2])
PUSH = 20.0


class Push:
    """Both wheels at τ_w, the arm held upright by gravity compensation and a PD law."""

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        hold = robot.reduced_input_inverse @ (terms.S.T @ terms.G)
        hold[2:] += -100.0 * (terms.q[3:] - UPRIGHT[3:]) - 40.0 * terms.v[2:]
        hold[:2] += PUSH
        return hold

    def lyapunov(self, terms: Terms) -> float:
        return 0.0

    def error(self, X: np.ndarray) -> np.ndarray:
        return np.zeros(4)


def _limits(**contact: float | bool) -> Limits:
    return Limits(np.full(4, 1e3), np.full(4, np.inf), {}, 2.0, (1.0, 1.0), 1e3, **contact)


def _run(controller: object, mu: float) -> dict[str, np.ndarray]:
    arrays = simulate(ROBOT, controller, UPRIGHT, options=SimulationOptions(  # type: ignore[arg-type]
        t_final=2.0, sample_dt=0.01)).arrays
    return {**arrays, **contact_history(ROBOT, arrays, mu)}


def test_zmp_rows_keep_a_tipping_push_inside_its_margin() -> None:
    plain = _run(Push(), 0.6)
    assert plain["tip_margin"].min() < -0.05  # it would tip over backward
    limited = LimitedController(Push(), ROBOT, _limits(hold_zmp=True, zmp_margin=0.05))
    held = _run(limited, 0.6)
    assert held["tip_margin"].min() >= 0.05 - 1e-9
    assert limited.statistics.slack_evaluations == 0 and limited.statistics.solves > 0
    assert held["v"][-1, 0] > 1.0  # still driving forward, as hard as the margin allows


def test_friction_rows_keep_the_wheels_gripping() -> None:
    mu = 0.25
    plain = _run(Push(), mu)
    assert plain["friction_use"].max() > 1.2
    limited = LimitedController(Push(), ROBOT, _limits(friction=mu, hold_friction=True))
    held = _run(limited, mu)
    assert held["friction_use"].max() <= 1.0 + 1e-9
    assert limited.statistics.slack_evaluations == 0 and held["v"][-1, 0] > 0.5


SKID = Robot.from_config("skid_ur5")
PRO = Robot.from_config("tiago_pro")


def _two_sided_loads(robot: Robot, q: np.ndarray, state) -> np.ndarray:
    """Gᵀ(GGᵀ)⁻¹w from the state's wrench: the loads the QP's rows use."""
    support = robot.support
    c, s = math.cos(q[2]), math.sin(q[2])
    force, moment = state.force, state.moment
    mx, my = -moment[1], moment[0]
    w = np.array([force[2], c * mx + s * my, -s * mx + c * my])
    G = np.vstack((np.ones(len(support.points)), support.points.T))
    return np.linalg.pinv(G) @ w


def _rows_at(robot: Robot, barrier: FrictionBarrier, terms: Terms, vdot: np.ndarray,
             tau: np.ndarray) -> np.ndarray:
    a, b, c = barrier.rows(robot, terms)
    return a @ vdot + b + c @ tau


def test_skid_steer_friction_rows_hold_iff_a_split_exists() -> None:
    """skid_ur5 at random states, side torques and μ: the 24 rows are all ≥ 0 exactly when a
    linear program finds lateral forces g with Σ g = e_l·F, Σ (x g − y f) = n_ō,z and
    |f_i| + |g_i| ≤ μ N_i for every wheel (the two-sided loads); both outcomes occur."""
    from scipy.optimize import linprog

    rng = np.random.default_rng(41)
    points = SKID.support.points
    outcomes = {True: 0, False: 0}
    for _ in range(80):
        q, v = SKID.random_configuration(rng), rng.uniform(-1, 1, SKID.n_reduced)
        tau, mu = rng.uniform(-20, 20, SKID.n_inputs), rng.uniform(0.05, 1.0)
        terms = SKID.terms(q, v)
        vdot = reduced_acceleration(SKID, terms, tau)
        state = contact_state(SKID, terms, vdot, mu, tau)
        barrier = FrictionBarrier.of(SKID, mu)
        assert barrier.size == 24
        values = _rows_at(SKID, barrier, terms, vdot, tau)
        if np.abs(values).min() < 1e-7 * np.abs(values).max():
            continue  # on the boundary: the LP's tolerance decides
        forward = state.wheel_force[:, 0]
        room = mu * _two_sided_loads(SKID, q, state) - np.abs(forward)
        c, s = math.cos(q[2]), math.sin(q[2])
        lateral = -s * state.force[0] + c * state.force[1]
        found = (room >= 0).all() and linprog(
            np.zeros(4), A_eq=np.vstack((np.ones(4), points[:, 0])),
            b_eq=[lateral, state.moment[2] + points[:, 1] @ forward],
            bounds=list(zip(-room, room, strict=True)), method="highs").status == 0
        assert found == bool((values >= 0).all())
        outcomes[found] += 1
    assert min(outcomes.values()) >= 10, outcomes


def test_mecanum_friction_rows_are_the_roller_forces() -> None:
    """TIAGo Pro at random states and wheel torques with a spin part: the 8 rows are
    μ N_i ∓ τ_i / (r cos 45°) (1e-9 N), and the limit QP's normalized rows are these divided by
    the norm of their gradient in τ (P = ∂v̇/∂τ from the reduced dynamics column by column)."""
    from wmm.control.limits import limit_qp

    rng = np.random.default_rng(43)
    r, mu = PRO.axle.wheel_radius, 0.4
    barrier = FrictionBarrier.of(PRO, mu)
    for _ in range(10):
        q, v = PRO.random_configuration(rng), rng.uniform(-1, 1, PRO.n_reduced)
        tau = rng.uniform(-20, 20, PRO.n_inputs)
        terms = PRO.terms(q, v)
        vdot = reduced_acceleration(PRO, terms, tau)
        state = contact_state(PRO, terms, vdot, mu, tau)
        along = tau[:4] / (r * math.cos(math.pi / 4))
        loads = mu * _two_sided_loads(PRO, q, state)
        hand = np.concatenate((loads - along, loads + along))
        values = _rows_at(PRO, barrier, terms, vdot, tau)
        assert np.max(np.abs(values - hand)) <= 1e-9
        problem = limit_qp(PRO, terms, [barrier])
        free = reduced_acceleration(PRO, terms, np.zeros(PRO.n_inputs))
        P = np.column_stack([reduced_acceleration(PRO, terms, unit) - free
                             for unit in np.eye(PRO.n_inputs)])
        a, _b, c = barrier.rows(PRO, terms)
        norm = np.linalg.norm(a @ P + c, axis=1)
        assert np.allclose((problem.A @ tau - problem.b) * norm, hand, rtol=1e-9, atol=1e-9)


class Drive:
    """Constant extra wheel torques on top of holding the arm at its start posture: the arm's
    acceleration −25 e − 10 ė through the reduced dynamics (τ = (SᵀB)⁺ (SᵀMS a + Sᵀh)), the
    base's zero, then ``wheels`` added to the wheel torques."""

    def __init__(self, robot: Robot, q0: np.ndarray, wheels: list[float]):
        self.q0, self.wheels = q0, np.array(wheels)

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        arm, k = list(robot.arm_indices), robot.base_columns
        a = np.zeros(robot.n_reduced)
        a[k:] = -25.0 * (terms.q[arm] - self.q0[arm]) - 10.0 * terms.v[k:]
        tau = robot.reduced_input_inverse @ (terms.reduced_mass @ a + terms.S.T @ terms.h)
        tau[:len(self.wheels)] += self.wheels
        return tau

    def lyapunov(self, terms: Terms) -> float:
        return 0.0

    def error(self, X: np.ndarray) -> np.ndarray:
        return np.zeros(4)


def _grip(mu: float) -> dict[str, object]:
    """Recorders at every integrator step: the tyres' friction use (the reported split) and the
    pyramid use of the best split, max(|f_i| / μN_i, (|G_a| + Σ_a |f_i|) / μN_a) over the tyres
    and axles (≤ 1 iff some split of each axle's lateral force G_a lies in its tyres' pyramids;
    inf where a tyre carries no load)."""

    def state(robot: Robot, terms: Terms, tau: np.ndarray):
        return contact_state(robot, terms, reduced_acceleration(robot, terms, tau), mu, tau)

    def pyramid(robot: Robot, terms: Terms, tau: np.ndarray, t: float) -> float:
        contact = state(robot, terms, tau)
        loads = contact.normal_load[:robot.support.tyres]
        if (loads <= 0).any():
            return math.inf
        forward, lateral = np.abs(contact.wheel_force[:, 0]), contact.wheel_force[:, 1]
        axles = [(abs(lateral[list(a)].sum()) + forward[list(a)].sum())
                 / (mu * loads[list(a)].sum()) for a in robot.support.axles]
        return float(max(*(forward / (mu * loads)), *axles))

    return {"friction_use": lambda robot, terms, tau, t: float(
        state(robot, terms, tau).friction_use.max()), "pyramid_use": pyramid}


def _start(robot: Robot) -> np.ndarray:
    from wmm.files.data import robots_dir
    from wmm.scenario.scenario import load_scenario

    scenario = load_scenario(robots_dir() / "scenarios" / f"{robot.name}_reach.toml", robot)
    return scenario.start_configuration(robot)


def _drive_limits(robot: Robot, mu: float) -> Limits:
    return Limits(np.full(robot.n_inputs, 1e3), np.full(robot.n_reduced, np.inf), {}, 2.0,
                  (1.0, 1.0), 1e3, friction=mu, hold_friction=True)


def test_friction_rows_keep_a_turning_skid_steer_gripping() -> None:
    """skid_ur5 driven with τ_r = 8, τ_l = 4 N m on μ = 0.2 for 2 s: the plain run's tyres slip
    (friction use up to 59, the inner wheels nearly unloaded); with hold_friction some split of
    each axle's lateral force lies within the wheels' pyramids at every integrator step (zero
    slack), and it still drives and turns. The reported split (by the loads) may still exceed 1
    slightly (docs/contact.md)."""
    mu, q0 = 0.2, _start(SKID)
    options = SimulationOptions(t_final=2.0, sample_dt=0.01)
    plain = simulate(SKID, Drive(SKID, q0, [8.0, 4.0]), q0, options=options,
                     recorders=_grip(mu))
    assert plain.extremes["friction_use"][1] > 10 and plain.extremes["pyramid_use"][1] > 2
    limited = LimitedController(Drive(SKID, q0, [8.0, 4.0]), SKID, _drive_limits(SKID, mu))
    held = simulate(SKID, limited, q0, options=options,
                    recorders={**limited.recorders(), **_grip(mu)})
    assert held.extremes["pyramid_use"][1] <= 1.0 + 1e-9
    assert held.extremes["friction_use"][1] < 1.1
    assert limited.statistics.slack_evaluations == 0 and limited.statistics.solves > 0
    assert held.arrays["v"][-1, 0] > 1.0 and held.arrays["v"][-1, 1] > 0.5


def test_friction_rows_take_the_spin_out_of_mecanum_wheels() -> None:
    """TIAGo Pro pushed forward with 0.5 N m per wheel plus 3 N m of the spin mode (1, 1, −1, −1)
    on μ = 0.3 for 2 s: the spin moves nothing but loads the rollers (friction use 1.70); with
    hold_friction the rows, which see τ's spin part, hold every wheel's use ≤ 1 at every
    integrator step (exact: one force direction per wheel; 0.59 here) with zero slack, the QP
    taking the spin out (its least-spin rule, wmm.control.limits) and nothing else: the motion
    equals the plain run's (1e-9)."""
    mu, q0 = 0.3, _start(PRO)
    wheels = [3.5, 3.5, -2.5, -2.5]
    options = SimulationOptions(t_final=2.0, sample_dt=0.01)
    plain = simulate(PRO, Drive(PRO, q0, wheels), q0, options=options, recorders=_grip(mu))
    assert plain.extremes["friction_use"][1] > 1.5
    limited = LimitedController(Drive(PRO, q0, wheels), PRO, _drive_limits(PRO, mu))
    held = simulate(PRO, limited, q0, options=options,
                    recorders={**limited.recorders(), **_grip(mu)})
    assert held.extremes["friction_use"][1] <= 1.0 + 1e-9
    assert limited.statistics.slack_evaluations == 0 and limited.statistics.solves > 0
    assert np.abs(held.arrays["v"] - plain.arrays["v"]).max() <= 1e-9
    assert held.arrays["v"][-1, 0] > 0.5


def test_friction_rows_refuse_tyres_on_three_axles() -> None:
    """A skid steer whose front left wheel sits 0.1 mm ahead of the front right one stands on
    three axles: its axles' lateral totals are open, so hold_friction is an InputError (its
    contact outputs still work)."""
    import copy

    from wmm.model.support import Support

    skewed = copy.copy(SKID)
    support = SKID.support
    points = support.points.copy()
    points[2, 0] += 1e-4  # front left (the order of skid_ur5's wheel links)
    assert support.names[2] == "front_left_wheel_link"
    skewed.support = Support(support.names, points, support.floor, 4)
    assert len(skewed.support.axles) == 3 and len(SKID.support.axles) == 2
    with pytest.raises(InputError, match=r"scenario: limits.hold_friction: the tyres of "
                                         r"'skid_ur5' stand on 3 axles \(x = \[0.256, -0.256, "
                                         r"0.2561, -0.256\] m"):
        parse_limits({"hold_friction": True}, skewed)
    rng = np.random.default_rng(47)
    terms = skewed.terms(SKID.random_configuration(rng), rng.uniform(-1, 1, SKID.n_reduced))
    state = contact_state(skewed, terms, np.zeros(skewed.n_reduced), 0.6)
    assert np.isfinite(state.friction_use).all()


def test_contact_keys_of_the_limits_section() -> None:
    limits = parse_limits({"friction": 0.8, "hold_zmp": True, "zmp_margin": 0.03}, ROBOT)
    assert (limits.friction, limits.hold_friction, limits.hold_zmp, limits.zmp_margin) == (
        0.8, False, True, 0.03)
    for raw, message in (({"hold_zmp": 1}, "limits.hold_zmp must be true or false"),
                         ({"hold_com": "yes"}, "limits.hold_com must be true or false"),
                         ({"com_margin": math.inf}, "limits.com_margin must be a number ≥ 0"),
                         ({"zmp_margin": -0.1}, "limits.zmp_margin must be a number ≥ 0"),
                         ({"friction": 0.0}, "limits.friction must be a positive number")):
        with pytest.raises(InputError, match=message):
            parse_limits(raw, ROBOT)


class Swing:
    """The arm driven from upright to the tipping posture θ1 = 90°, θ2 = 0 (test_contact) by a
    PD law with gravity compensation, the wheels idle."""

    target = np.array([math.pi / 2, 0.0])

    def torque(self, robot: Robot, terms: Terms) -> np.ndarray:
        tau = robot.reduced_input_inverse @ (terms.S.T @ terms.G)
        tau[2:] += -20.0 * (terms.q[3:] - self.target) - 15.0 * terms.v[2:]
        return tau

    def lyapunov(self, terms: Terms) -> float:
        return 0.0

    def error(self, X: np.ndarray) -> np.ndarray:
        return np.zeros(4)


def _static_margins(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """The centre of mass's margin at each sample: the tip margin at rest (v = v̇ = 0)."""
    zero = np.zeros(4)
    return np.array([contact_state(ROBOT, ROBOT.terms(q, zero), zero, 0.6).tip_margin
                     for q in arrays["q"]])


def test_centre_of_mass_measure_is_h_and_its_derivatives() -> None:
    """h = the static margin − com_margin (1e-12 m); ḣ = (∂h/∂q·S) v and ḧ = (∂h/∂q·S) v̇ +
    drift against central differences of h along the motion q̇ = S(q)(v + t v̇), ε = 1e-3 s,
    integrated by DOP853 at rtol 1e-13 (tolerance 1e-6: the O(ε²) truncation, h ~ 0.1 m)."""
    from scipy.integrate import solve_ivp

    measure = CentreOfMassMeasure(ROBOT, 0.01)
    rng = np.random.default_rng(2)
    for _ in range(5):
        q0, v0, a = (ROBOT.random_configuration(rng), rng.uniform(-1, 1, 4),
                     rng.uniform(-1, 1, 4))
        h, dh, drift, rate = measure(ROBOT, ROBOT.terms(q0, v0))
        margin = contact_state(ROBOT, ROBOT.terms(q0, np.zeros(4)), np.zeros(4), 0.6).tip_margin
        assert abs(h.min() - (margin - 0.01)) <= 1e-12 and not rate.any()

        def h_at(t: float, q0=q0, v0=v0, a=a) -> np.ndarray:
            q = solve_ivp(lambda s, y: ROBOT.null_space(y) @ (v0 + s * a), (0.0, t), q0,
                          method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
            return measure(ROBOT, ROBOT.terms(q, v0 + t * a))[0]

        eps = 1e-3
        before, after = h_at(-eps), h_at(eps)
        assert np.abs((after - before) / (2 * eps) - dh @ v0).max() <= 1e-6
        assert np.abs((after - 2 * h + before) / eps ** 2 - (dh @ a + drift)).max() <= 1e-6


def test_centre_of_mass_barrier_stops_the_arm_before_it_tips() -> None:
    options = SimulationOptions(t_final=6.0, sample_dt=0.02)
    plain = simulate(ROBOT, Swing(), UPRIGHT, options=options).arrays  # type: ignore[arg-type]
    assert _static_margins(plain)[-1] < -0.04  # it ends tipped over
    limited = LimitedController(Swing(), ROBOT, _limits(hold_com=True, com_margin=0.02))
    held = simulate(ROBOT, limited, UPRIGHT, options=options).arrays
    margins = _static_margins(held)
    # the barrier lets h = margin − 0.02 decay towards 0, never below (CBF), from 7.5 cm
    assert margins.min() >= 0.02 - 1e-9 and margins[-1] < 0.025
    assert limited.statistics.slack_evaluations == 0 and limited.statistics.solves > 0
