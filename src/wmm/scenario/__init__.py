"""Scenario files: what to simulate (start, goal, gains, integration, limits, obstacles, planner).

- :mod:`wmm.scenario.scenario`: the TOML file, its sections and their defaults (the paper's §5);
- :mod:`wmm.scenario.limits`: the ``[limits]`` section, its defaults from the paper or the URDF.

May import :mod:`wmm.simulation` and everything below it (docs/architecture.md).
"""

from wmm.scenario.scenario import Scenario, load_scenario, parse_scenario

__all__ = ["Scenario", "load_scenario", "parse_scenario"]
