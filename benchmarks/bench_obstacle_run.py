"""Wall time of one obstacle run of bench_obstacles.py, in pin.aba calls.

One world (default benchmarks/scenarios/random_03.toml) with one planner (default "apf"), run as
bench_obstacles.run runs it (the clearance recorded at every sample, the outcome and extremes) but
on past a tip-over, to T_FINAL = 150 s (the suite's apf and vortex runs end at their first tipped
sample, t = 0 in every classic world: this times the compiled loop over a whole run), once to load
the compiled code, then ``--repeats`` times, each between two timings of one pin.aba call on the
paper's robot (baseline.aba_call, best of batches).

Prints ``outcome``, ``aba_us`` (the least of the baselines), ``run_wall_s`` (the least of the
runs), ``run_wall_over_aba``, and ``run_cpu_s`` and ``run_cpu_over_aba``: the least of the runs'
process CPU times, which a machine shared with other work (load above its cores) stretches far
less than their wall times.

Usage: python benchmarks/bench_obstacle_run.py [--world random_03] [--planner apf] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time
import timeit

import numpy as np
from baseline import aba_call
from bench_obstacles import SCENARIOS, run

import wmm


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="random_03")
    parser.add_argument("--planner", default="apf")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    job = (str(SCENARIOS / f"{args.world}.toml"), args.planner)
    aba, _ = aba_call(wmm.load_paper_robot(), np.random.default_rng(0))

    def baseline() -> float:
        return min(timeit.repeat(aba, number=2000, repeat=5)) / 2000

    row = run(job, stop_on_tip=False)  # compiles or loads the kernels
    bases, walls, cpus = [baseline()], [], []
    for _ in range(args.repeats):
        started = time.process_time()
        row = run(job, stop_on_tip=False)
        cpus.append(time.process_time() - started)
        walls.append(row["wall"])
        bases.append(baseline())
    print(f"outcome={row['outcome']}")
    print(f"aba_us={min(bases) * 1e6:.3f}")
    print(f"run_wall_s={min(walls):.3f}")
    print(f"run_wall_over_aba={min(walls) / min(bases):.3g}")
    print(f"run_cpu_s={min(cpus):.3f}")
    print(f"run_cpu_over_aba={min(cpus) / min(bases):.3g}")


if __name__ == "__main__":
    main()
