"""What a run leaves behind: results.npz / results.csv / summary.json, and the figures.

- :mod:`wmm.output.results`: the arrays, the summary (status, outcome, peaks, passages), written
  atomically;
- :mod:`wmm.output.plots`: the wheel and joint torques, task error, Lyapunov function, top view,
  tyre force, ground contact;
- :mod:`wmm.output.contact`: the ground contact's entry of summary.json.

May import :mod:`wmm.simulation` and everything below it (docs/architecture.md).
"""
