"""Shared fixtures: the paper's robot, seeded random states, one full paper run."""

from __future__ import annotations

import numpy as np
import pytest

import wmm
from wmm.scenario.scenario import load_scenario
from wmm.simulation.simulate import SimulationResult, simulate


@pytest.fixture(scope="session")
def robot() -> wmm.Robot:
    return wmm.load_paper_robot()


@pytest.fixture(scope="session")
def states(robot: wmm.Robot) -> list[tuple[np.ndarray, np.ndarray]]:
    """100 seeded random (q, v) pairs within the joint limits, v ~ N(0, 1)."""
    rng = np.random.default_rng(20261213)
    return [(robot.random_configuration(rng), rng.normal(size=robot.n_reduced))
            for _ in range(100)]


@pytest.fixture(scope="session")
def paper_run(robot: wmm.Robot) -> SimulationResult:
    """The paper's §5 scenario, simulated once for the whole session (~2 s)."""
    scenario = load_scenario(None, robot)
    return simulate(robot, scenario.apf(), scenario.start_configuration(robot),
                    options=scenario.options)
