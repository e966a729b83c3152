"""The planned stack's compiled QP (wmm.control.stack_qp) against the readable limit_qp.

The same arithmetic in the same order: bit-identical rows, metric and runs (np.array_equal, no
tolerance), at random states with obstacle pairs within reach and along a closed-loop run where
the barriers act; any barrier it does not know leaves the readable path in charge.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from wmm import load_paper_robot
from wmm.control.barriers import PositionBarrier, SpeedBarrier, joint_range_measure
from wmm.control.distance_barrier import distance_barrier
from wmm.control.limits import LimitedController, Limits, limit_qp
from wmm.scenario.scenario import parse_scenario
from wmm.simulation.simulate import SimulationOptions, simulate
from wmm.world.proximity import ObstacleDistances

ROBOT = load_paper_robot()
WORLD = [{"shape": "sphere", "size": [0.25], "position": [1.75, 2.2, 2.4]},
         {"shape": "box", "size": [0.3, 0.3, 1.0], "position": [0.9, 0.3, 0.5]},
         {"shape": "sphere", "size": [0.2], "position": [0.0, 0.9, 0.4],
          "velocity": [0.1, -0.05, 0.0]}]
"""The ball on the paper's end-effector path, a post by the platform's way, a moving ball."""


def _planned_stack(seed_buffer: float = 0.1) -> tuple[LimitedController, Limits]:
    """The planned run's stack (wmm.scenario.controller.planned_controller) over the APF law:
    speed, joint-range, centre-of-mass and distance barriers."""
    scenario = parse_scenario({"limits": {}, "obstacles": WORLD}, ROBOT)
    assert scenario.limits is not None
    limits = dataclasses.replace(scenario.limits, hold_com=True)
    barrier = distance_barrier(ObstacleDistances(ROBOT, scenario.world), limits)
    return LimitedController(scenario.apf(), ROBOT, limits, [barrier]), limits


def test_the_planned_stack_is_compiled_with_rows_bit_identical_to_limit_qps():
    controller, _ = _planned_stack()
    assert controller.stack is not None
    distances = controller.barriers[-1].measure  # type: ignore[attr-defined]
    rng = np.random.default_rng(7)
    for _ in range(150):
        q = ROBOT.random_configuration(rng)
        q[:2] = rng.uniform([0.0, -0.5], [2.0, 2.5])  # among the obstacles
        terms = ROBOT.terms(q, rng.uniform(-0.5, 0.5, ROBOT.n_reduced))
        terms.t = float(rng.uniform(0.0, 5.0))
        readable = limit_qp(ROBOT, terms, controller.barriers)
        compiled = controller.stack(ROBOT, terms)
        for mine, reference in ((compiled.W, readable.W), (compiled.A, readable.A),
                                (compiled.b, readable.b)):
            assert np.array_equal(mine, reference)
    assert distances.rows_computed > 0  # some pairs were within reach


def test_a_run_on_the_compiled_stack_equals_the_readable_one_bit_for_bit():
    runs, statistics = [], []
    scenario = parse_scenario({"limits": {}, "obstacles": WORLD}, ROBOT)
    for compiled in (True, False):
        controller, _ = _planned_stack()
        if not compiled:
            controller.stack = None
        options = SimulationOptions(t_final=3.0, method="rk4", rk4_step=0.01)
        runs.append(simulate(ROBOT, controller, scenario.start_configuration(ROBOT),
                             options=options).arrays)
        statistics.append(controller.statistics)
    fast, readable = runs
    assert fast.keys() == readable.keys()
    for name in fast:
        assert np.array_equal(fast[name], readable[name]), name
    assert statistics[0] == statistics[1]
    assert statistics[0].solves > 0  # the QP acted, not only τ_nom's check


def test_a_barrier_the_stack_does_not_know_falls_back_to_limit_qp():
    controller, limits = _planned_stack()
    assert controller.stack is not None

    class Custom:
        size = 2

        def rows(self, robot, terms):
            return np.ones((2, robot.n_reduced)), np.zeros(2)

    apf = parse_scenario({"limits": {}}, ROBOT).apf()
    assert LimitedController(apf, ROBOT, limits, [Custom()]).stack is None
    contact = dataclasses.replace(limits, hold_friction=True)  # the friction pyramid's rows
    assert LimitedController(apf, ROBOT, contact).stack is None
    index = np.array([3, 4])
    reordered = [PositionBarrier(joint_range_measure(index, -np.ones(2), np.ones(2)), 4,
                                 (1.0, 1.0)), SpeedBarrier(limits.speed, 1.0)]
    assert LimitedController(apf, ROBOT, limits, reordered).stack is None  # speed rows last
    fallback = LimitedController(apf, ROBOT, limits, [Custom()])
    terms = ROBOT.terms(parse_scenario({}, ROBOT).start_configuration(ROBOT),
                        np.zeros(ROBOT.n_reduced))
    assert np.isfinite(fallback.torque(ROBOT, terms)).all()


def test_the_distance_measures_obstacle_centres_are_obstacle_positions_bit_for_bit():
    """DistanceMeasure's moving obstacles at a call's t (p_0 + w t by its compiled screen for
    those that only drift, Obstacle.position for those with waypoints) against
    Obstacle.position, with np.array_equal."""
    from wmm.control.distance_barrier import DistanceMeasure
    from wmm.world.obstacles import parse_world

    world = parse_world([
        {"shape": "sphere", "size": 0.2, "position": [2.0, 1.0, 0.3], "velocity": [0.1, -0.07, 0]},
        {"shape": "box", "size": [0.3, 0.3, 0.6], "position": [-1.0, 2.0, 0.3]},
        {"shape": "cylinder", "size": [0.2, 0.8],
         "waypoints": [[0.0, 1.0, -2.0, 0.4], [2.0, 1.5, -1.0, 0.4], [5.0, 0.0, -1.0, 0.4]]},
        {"shape": "sphere", "size": 0.1, "position": [0.5, -3.0, 0.2], "velocity": [0, 0.3, 0]},
    ], "test")
    measure = DistanceMeasure(ObstacleDistances(ROBOT, world), 0.05)
    moving = [k for k, obstacle in enumerate(world.obstacles) if obstacle.moving]
    assert moving == [0, 2, 3]
    terms = ROBOT.terms(np.zeros(ROBOT.nq), np.zeros(ROBOT.n_reduced))
    for t in np.linspace(0.0, 7.0, 57):
        expected = np.array([world.obstacles[k].position(t) for k in moving])
        terms.t = float(t)
        measure(ROBOT, terms)
        assert np.array_equal(measure._positions, expected)
