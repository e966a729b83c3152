"""Write the seeded obstacle worlds: random_00 ... random_19.toml next to this file, and the 200
room worlds rooms/room_000 ... room_199.toml, from wmm.sweep.worlds (what each world holds is
described there). Seeded: reruns write the same files.

Usage: python benchmarks/scenarios/generate.py
"""

from __future__ import annotations

from pathlib import Path

import wmm
from wmm.sweep.worlds import ROOMS, random_world, room_world

HERE = Path(__file__).parent
RANDOM = 20


def main() -> None:
    robot = wmm.load_paper_robot()
    for seed in range(RANDOM):
        (HERE / f"random_{seed:02d}.toml").write_text(random_world(robot, seed))
    rooms = HERE / "rooms"
    rooms.mkdir(exist_ok=True)
    for seed in range(ROOMS):
        (rooms / f"room_{seed:03d}.toml").write_text(room_world(robot, seed))


if __name__ == "__main__":
    main()
