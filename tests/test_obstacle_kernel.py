"""The compiled obstacle force (wmm.simulation.obstacle_kernel) against the readable paths.

Truth: ObstacleAPFController.obstacle_force and obstacle_potential, read through
wmm.world.proximity.ObstacleDistances — on its compiled-GJK path (the same arithmetic in the
same order: equal bit for bit, in worlds of boxes, cylinders and spheres) and on coal's path
(``compiled=False``: another distance algorithm). Against coal the obstacles are spheres: a
pair with a sphere has unique witnesses, so n, p_b and the force follow from ρ (box and
cylinder pairs have parallel features where either GJK picks some valid witness pair: their ρ
are compared in tests/test_convex_distance.py). Sphere pairs are exact on both paths (the
core distance of a point and a convex shape), so the forces agree to 1e-12 relative to their
size (measured 1e-14 at random states, 0 for a pair 5 mm apart). The worlds hold a static, a
drifting and a waypoint-walking obstacle, so the obstacles' motion at t is checked too.
"""

from __future__ import annotations

import numpy as np
import pytest

import wmm
from wmm.control.apf import APFController
from wmm.control.obstacle_apf import ObstacleAPFController, Planner
from wmm.simulation.compiled import CompiledLoop
from wmm.simulation.obstacle_kernel import PLACEMENTS
from wmm.world.obstacles import parse_world
from wmm.world.proximity import EE_RADIUS, ObstacleDistances, block

START = np.array([1.0, 0.0, 0.0, 0.3, -0.4])
GOAL = np.array([3.0, 0.5, 3.0, 0.0])


def _world(ee: np.ndarray, gap: float, spheres: bool) -> list[dict]:
    """A body by the base, a sphere drifting past the arm, a body walking waypoints (a box and
    a cylinder, or spheres), and a small ball ``gap`` m from the end-effector sphere at
    q = START (static)."""
    ball = 0.05
    post = {"shape": "sphere", "size": 0.3} if spheres else \
        {"shape": "cylinder", "size": [0.2, 1.6]}
    base = {"shape": "sphere", "size": 0.4} if spheres else \
        {"shape": "box", "size": [0.4, 0.6, 0.5], "yaw": 30.0}
    return [{**base, "position": [1.9, 0.6, 0.5]},
            {"shape": "sphere", "size": 0.25, "position": [1.5, -1.2, 2.5],
             "velocity": [0.05, 0.3, 0.0]},
            {**post,
             "waypoints": [[0.0, 0.2, 1.3, 0.8], [2.0, 0.6, 0.9, 0.8], [4.0, 1.2, 1.0, 0.8]]},
            {"shape": "sphere", "size": ball,
             "position": (ee + np.array([EE_RADIUS + ball + gap, 0.0, 0.0])).tolist()}]


def _controllers(robot: wmm.Robot, world_rows: list[dict], method: str
                 ) -> tuple[ObstacleAPFController, ObstacleAPFController]:
    """The obstacle controller on the compiled-GJK distances and on coal's."""
    world = parse_world(world_rows, "t")
    planner = Planner(method=method, eta=1.0, rho0=0.8, vortex=1.5)
    apf = APFController.create(GOAL, np.diag([20.0, 20.0, 20.0, 2.0]),
                               np.diag([80.0, 80.0, 40.0, 5.0]))
    compiled = ObstacleAPFController.create(robot, world, planner, apf)
    coal_path = ObstacleAPFController.create(robot, world, planner, apf)
    coal_path.distances = ObstacleDistances(robot, world, compiled=False)
    return compiled, coal_path


def _ee(robot: wmm.Robot, q: np.ndarray) -> np.ndarray:
    return robot.task(q)[:3]


def _kernel_terms(loop: CompiledLoop, t: float, y: np.ndarray) -> tuple[np.ndarray, float]:
    """u_ext as the RHS at (t, y) sets it, and φ_ext as the sample's record at (t, y) does."""
    loop(t, y)
    force = loop._extra_force.copy()
    table = np.zeros((1, loop.record_width))
    loop.record(np.array([t]), np.ascontiguousarray(y[None]), table, 0)
    return force, float(loop._extra_potential[0])


@pytest.mark.parametrize("spheres", [False, True])
@pytest.mark.parametrize("method", ["apf", "vortex"])
def test_kernel_force_is_the_readable_paths(robot: wmm.Robot, method: str, spheres: bool,
                                            monkeypatch) -> None:
    """40 random states (seed 21) near START, the first three at the waypoints' times, the others
    at times in [0, 5] s (the last waypoint at 4 s): u_ext and Σ φ_rep from the
    kernel equal the readable compiled-GJK path's bit for bit, and with sphere obstacles coal's
    path's to 1e-12 relative; at least 3 pairs within ρ0 on average, the near ball within 2 cm
    at one state at least, the moving obstacles within ρ0 at some, every obstacle placed as
    Obstacle.placement(t) bit for bit; the readable path is never asked."""
    compiled, coal_path = _controllers(robot, _world(_ee(robot, START), 0.004, spheres),
                                       method)
    loop = CompiledLoop(robot, compiled.apf, compiled)
    terms = loop._obstacle_terms
    assert terms is not None
    asked = []
    original = compiled.obstacle_force
    monkeypatch.setattr(compiled, "obstacle_force",
                        lambda *args: asked.append(args) or original(*args))
    rng = np.random.default_rng(21)
    nr, near, moving_near, close = robot.n_reduced, 0, 0, 0
    for state in range(40):
        q = START + rng.normal(scale=[0.15, 0.15, 0.2, 0.1, 0.1])
        y, t = np.concatenate((q, rng.normal(size=nr))), float(rng.uniform(0.0, 5.0))
        t = [0.0, 2.0, 4.0, t][min(state, 3)]  # on the waypoints, then between and after them
        force, potential = _kernel_terms(loop, t, y)
        placed = block(terms.work, terms.ints, PLACEMENTS)
        for k, obstacle in enumerate(compiled.distances.world.obstacles):  # Obstacle.placement
            np.testing.assert_array_equal(placed[compiled.distances.obstacle_ids[k]],
                                          obstacle.placement(t).homogeneous)
        pairs = compiled.distances.proximities(q, t, within=0.8)
        near += len(pairs)
        moving_near += any(p.obstacle in (1, 2) for p in pairs)
        close += any(p.obstacle == 3 and p.distance < 0.02 for p in pairs)
        asked.clear()
        np.testing.assert_array_equal(force, original(q, t, nr))
        assert potential == compiled.obstacle_potential(q, t)
        if spheres:
            reference = coal_path.obstacle_force(q, t, nr)
            scale = max(1.0, float(np.abs(reference).max()))
            np.testing.assert_allclose(force, reference, rtol=0, atol=1e-12 * scale)
            assert potential == pytest.approx(coal_path.obstacle_potential(q, t), rel=1e-12)
    assert near >= 3 * 40 and moving_near >= 5 and close >= 1
    assert not asked


def test_a_pair_near_contact(robot: wmm.Robot) -> None:
    """The ball 5 mm from the end effector at START (at rest, t = 1 s): the kernel's force is
    dominated by that pair (f ≈ 8e6 N) and equals the readable path's bit for bit, coal's to
    1e-12 relative."""
    for method in ("apf", "vortex"):
        compiled, coal_path = _controllers(robot, _world(_ee(robot, START), 0.005, True),
                                           method)
        loop = CompiledLoop(robot, compiled.apf, compiled)
        y = np.concatenate((START, np.zeros(robot.n_reduced)))
        rho = compiled.distances.distances(START, 1.0)
        assert rho.min() == pytest.approx(0.005, abs=1e-12)
        force, potential = _kernel_terms(loop, 1.0, y)
        assert np.abs(force).max() > 1e4
        np.testing.assert_array_equal(force, compiled.obstacle_force(START, 1.0, len(force)))
        assert potential == compiled.obstacle_potential(START, 1.0)
        reference = coal_path.obstacle_force(START, 1.0, len(force))
        np.testing.assert_allclose(force, reference, rtol=0,
                                   atol=1e-12 * np.abs(reference).max())


def test_penetration_is_coals(robot: wmm.Robot, monkeypatch) -> None:
    """The ball overlapping the end-effector sphere by 1 cm: the kernel leaves the pair to
    coal, the loop asks the readable path (once for the RHS, once for the sample) and u_ext is
    its force, bit for bit; that pair's ρ is coal's path's, exactly."""
    compiled, coal_path = _controllers(robot, _world(_ee(robot, START), -0.01, False),
                                       "vortex")
    loop = CompiledLoop(robot, compiled.apf, compiled)
    asked = []
    original = compiled.obstacle_force
    monkeypatch.setattr(compiled, "obstacle_force",
                        lambda *args: asked.append(args) or original(*args))
    y = np.concatenate((START, np.zeros(robot.n_reduced)))
    force, potential = _kernel_terms(loop, 0.5, y)
    assert len(asked) == 2
    np.testing.assert_array_equal(force, original(START, 0.5, len(force)))
    assert potential == compiled.obstacle_potential(START, 0.5)
    rho, coals = compiled.distances.distances(START, 0.5), coal_path.distances.distances(START, 0.5)
    pair = int(np.argmin(rho))
    assert rho[pair] == coals[pair] == pytest.approx(-0.01, abs=1e-9)


def test_coals_distances_keep_the_readable_force(robot: wmm.Robot) -> None:
    """An obstacle controller on coal's distances (as a robot with a mesh body has): the loop
    leaves the kernel out and u_ext is the controller's own obstacle_force, bit for bit."""
    _, coal_path = _controllers(robot, _world(_ee(robot, START), 0.004, False), "vortex")
    loop = CompiledLoop(robot, coal_path.apf, coal_path)
    assert loop._obstacle_terms is None
    y = np.concatenate((START, np.zeros(robot.n_reduced)))
    force, potential = _kernel_terms(loop, 0.5, y)
    assert np.abs(force).max() > 1.0
    np.testing.assert_array_equal(force, coal_path.obstacle_force(START, 0.5, len(force)))
    assert potential == coal_path.obstacle_potential(START, 0.5)
