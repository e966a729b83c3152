"""Optimal control on the S(q)-reduced dynamics (crocoddyl), the MPC controller, ``wmm optimize``.

- :mod:`wmm.optimal.dynamics`: ẋ = f(x, τ) on x = (q, v), with analytic Jacobians from
  Pinocchio's RNEA derivatives composed with S and Ṡ;
- :mod:`wmm.optimal.costs`: task error, torque, reduced velocity, terminal weights;
- :mod:`wmm.optimal.action`: one node for crocoddyl, an RK4 step and its cost, the torque box;
- :mod:`wmm.optimal.problem`: the reach over a horizon, solved by box-FDDP, and its report;
- :mod:`wmm.optimal.open_loop`: the optimal torques replayed in wmm's simulator;
- :mod:`wmm.optimal.mpc`: the receding-horizon controller (a wmm.control Controller).

crocoddyl is imported by the modules that need it (action, problem, mpc), never by this file,
so ``wmm simulate`` does not load it. May import any lower layer (docs/architecture.md): model,
dynamics, control, simulation, scenario.
"""
