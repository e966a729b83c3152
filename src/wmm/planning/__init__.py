"""Motion planning: where the whole body should end, and a collision-free way to get there.

- :mod:`wmm.planning.goal`: goal configurations — X_d fixes the end effector and the heading,
  not the base (a circle of base poses, and for redundant robots a family of postures); the one
  chosen is collision-free with a margin, within the joint limits, away from singularities;
- :mod:`wmm.planning.roadmap`: a whole-body global plan with OMPL (differential-drive base as
  Reeds–Shepp curves of the axle midpoint × the driven joints), shortcut and smoothed;
- :mod:`wmm.planning.base_motion`: what the search, shortcutting and timing need of the base
  (an axle's Reeds–Shepp paths and forward steps, or a holonomic base's straight SE(2) segments
  and body-frame steps);
- :mod:`wmm.planning.reference`: the plan as a time-parameterized reference within the speed
  limits (eq. 4 and the joint rates), in the reduced velocities v.

May import :mod:`wmm.world`, :mod:`wmm.dynamics`, :mod:`wmm.model` and :mod:`wmm.files`
(docs/architecture.md). OMPL is imported only by :mod:`wmm.planning.roadmap`.
"""
