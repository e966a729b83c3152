"""Cost of the limit QP (wmm.control.limits), as ratios to one closed-loop RHS in this run.

The states are those of the paper's scenario with the default [limits] where the nominal APF
torque is infeasible (so the QP runs), in trajectory order, so each solve is warm-started from
the previous one as in a simulation. Prints ``name=value`` lines:

* ``rhs_us``: one closed-loop right-hand side, APF only (wmm.simulation.simulate.ClosedLoop);
  the baseline;
* ``limited_rhs_over_rhs``: one RHS with the LimitedController at those states;
* ``qp_over_rhs``: the QP step's extra cost (limited RHS − APF RHS) in APF RHS evaluations;
* ``solver_over_rhs``: the active-set solve alone (wmm.control.active_set), warm-started from
  the previous state's active set as in a simulation, in RHS evaluations;
* ``qp_us`` and ``qp_over_aba``: the QP step's extra cost in microseconds and in ``pin.aba``
  calls (``aba_us``, timed in this run);
* ``inactive_overhead_over_rhs``: the extra cost where τ_nom is feasible (build rows + check);
* ``rhs_evals_<method>_<rtol>_{plain,limited}`` and ``wall_s_...``: full 700 s runs, showing
  what the piecewise-smooth QP solution does to the adaptive integrator.

Usage: python benchmarks/bench_qp.py
"""

from __future__ import annotations

import argparse
import timeit
from dataclasses import replace

import numpy as np
import pinocchio as pin

import wmm
from wmm.control.limits import LimitedController, limit_qp
from wmm.scenario.scenario import parse_scenario
from wmm.simulation.simulate import ClosedLoop, simulate


def best_of(stmt, number: int, repeat: int = 5) -> float:
    """Best time per call (seconds) over ``repeat`` batches of ``number`` calls."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def per_state(function, states: list[np.ndarray], repeat: int = 5) -> float:
    """Best time per state of calling ``function`` on every state in order."""
    def sweep() -> None:
        for y in states:
            function(y)
    return best_of(sweep, 1, repeat) / len(states)


def main() -> None:
    argparse.ArgumentParser(description=__doc__).parse_args()
    robot = wmm.load_paper_robot()
    scenario = parse_scenario({"limits": {}}, robot)
    nominal, limits = scenario.apf(), scenario.limits
    q0 = scenario.start_configuration(robot)
    limited = LimitedController(nominal, robot, limits)
    probe = simulate(robot, limited, q0, options=replace(scenario.options, t_final=200.0),
                     recorders={"active": lambda r, terms, tau, t: float(
                         limited.solve(r, terms).active)})
    y_all = np.hstack((probe.arrays["q"], probe.arrays["v"]))
    mask = probe.arrays["active"] > 0
    active, inactive = list(y_all[mask]), list(y_all[~mask])

    plain_loop = ClosedLoop(robot, nominal)
    limited_loop = ClosedLoop(robot, LimitedController(nominal, robot, limits))
    rhs, limited_rhs, inactive_plain, inactive_limited = np.inf, np.inf, np.inf, np.inf
    for _ in range(5):  # alternating, so that a change of the machine's load hits both
        rhs = min(rhs, per_state(lambda y: plain_loop(0.0, y), active, 1))
        limited_rhs = min(limited_rhs, per_state(lambda y: limited_loop(0.0, y), active, 1))
        inactive_plain = min(inactive_plain, per_state(lambda y: plain_loop(0.0, y), inactive, 1))
        inactive_limited = min(inactive_limited,
                               per_state(lambda y: limited_loop(0.0, y), inactive, 1))

    solver = LimitedController(nominal, robot, limits)
    problems = []
    for y in active:
        terms = plain_loop.state_terms(0.0, y)
        problems.append((limit_qp(robot, terms, solver.barriers), nominal.torque(robot, terms)))
    solve = per_state(lambda pair: solver._solve_qp(*pair), problems)
    q, qdot = y_all[0, :robot.nq], robot.null_space(y_all[0, :robot.nq]) @ y_all[0, robot.nq:]
    model, data = robot.model, robot.model.createData()
    aba = best_of(lambda: pin.aba(model, data, q, qdot, qdot), 20000, 7)

    print(f"active_states={len(active)}")
    print(f"inactive_states={len(inactive)}")
    print(f"aba_us={aba * 1e6:.3f}")
    print(f"rhs_us={rhs * 1e6:.2f}")
    print(f"limited_rhs_over_rhs={limited_rhs / rhs:.3f}")
    print(f"qp_over_rhs={(limited_rhs - rhs) / rhs:.3f}")
    print(f"qp_us={(limited_rhs - rhs) * 1e6:.2f}")
    print(f"qp_over_aba={(limited_rhs - rhs) / aba:.2f}")
    print(f"solver_over_rhs={solve / rhs:.3f}")
    print(f"inactive_overhead_over_rhs={(inactive_limited - inactive_plain) / inactive_plain:.3f}")

    for method, rtol in (("DOP853", 1e-9), ("RK45", 1e-6)):
        options = replace(scenario.options, method=method, rtol=rtol, atol=rtol * 1e-2)
        for name, controller in (("plain", nominal),
                                 ("limited", LimitedController(nominal, robot, limits))):
            run = simulate(robot, controller, q0, options=options)
            print(f"rhs_evals_{method}_{rtol:g}_{name}={run.rhs_evaluations}")
            print(f"wall_s_{method}_{rtol:g}_{name}={run.wall_time:.2f}")


if __name__ == "__main__":
    main()
